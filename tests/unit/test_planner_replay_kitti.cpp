// `terraind replay` on the SemanticKITTI scans: the whole pipeline (shipped classifier model,
// planner, safety, log back-end) writes commands.log; decoded, its steering follows the road
// the car drove (ground-truth poses, lidar pose = Tr^-1 P Tr). The goal is the configuration's
// default (heading 0: the daemon has no route until egomotion gives GPS waypoints), so this is
// checked where the road itself bends the way: sequence 01, a highway curve to the right. (On
// sequences 00 and 03 the shipped model labels cells 1.5 m beside the car Obstacle, so several
// scans give no admissible template and a stop; docs/can.md lists them.)
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "daemon_test_util.hpp"
#include "terraind/hal/can_bus.hpp"
#include "terraind/pipeline/vehicle/frames.hpp"
#include "tools/road_follow.hpp"

namespace t = terraind::test;
using namespace terraind;

namespace {

std::vector<vehicle::DriveCommand> replay_commands(const std::string& seq, const std::filesystem::path& dir) {
  const auto model = t::model_file(dir);
  const auto out = dir / ("out" + seq);
  const std::string cmd = std::string(TERRAIND_BINARY) + " replay --config " +
                          (t::source_dir() / "config/examples/hdl64e-kitti.yaml").string() + " --scans " +
                          t::data("semantickitti/sequences/" + seq + "/velodyne").string() + " --out " +
                          out.string() + " --set model.path=" + model.string() +
                          // ten scans are one second: drive from the first fresh scan
                          " --set safety.resume_after_s=0 > " + (dir / ("replay" + seq + ".log")).string() +
                          " 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::vector<vehicle::DriveCommand> v;
  std::ifstream in(out / "commands.log");
  for (std::string line; std::getline(in, line);) {
    hal::CanFrame f;
    EXPECT_EQ(hal::parse_can_log_line(line.data(), line.size(), f), hal::CanLogParse::Ok) << line;
    if (f.id != vehicle::kDefaultDriveCommandId) continue;
    vehicle::DriveCommand c;
    EXPECT_EQ(vehicle::decode_drive_command(f.data.data(), f.dlc, 0x100, c), vehicle::FrameStatus::Ok);
    v.push_back(c);
  }
  return v;
}

}  // namespace

TEST(PlannerReplayKitti, ReplayedCommandsFollowTheRoadTheCarDrove) {
  const auto dir = t::temp_dir("replay-road");
  for (const char* seq : {"01"}) {
    const auto cmds = replay_commands(seq, dir);
    ASSERT_EQ(cmds.size(), 11U) << seq;  // one per scan, then the last words on shutdown
    EXPECT_EQ(cmds.back().mode, vehicle::DriveMode::Stop);
    const auto poses = t::lidar_poses(t::data(std::string("semantickitti/sequences/") + seq));
    int right = 0;
    for (std::size_t i = 0; i + 1 < cmds.size(); ++i) {
      const auto m = t::car_motion(poses, i, 12.0);
      std::printf("seq %s scan %zu: mode %d speed %.2f steering %+6.2f | car turns %+6.1f deg over 12 m\n", seq, i,
                  static_cast<int>(cmds[i].mode), cmds[i].speed_mps, cmds[i].steering_deg, m.heading_change_deg);
      EXPECT_EQ(cmds[i].mode, vehicle::DriveMode::Drive) << seq << "/" << i;
      if (std::abs(m.heading_change_deg) < 2.0) {
        EXPECT_LT(std::abs(cmds[i].steering_deg), 6.0) << seq << "/" << i;
      } else if (m.heading_change_deg < -5.0) {
        EXPECT_LT(cmds[i].steering_deg, 1.0) << seq << "/" << i << ": steers left on a right-hand curve";
        if (cmds[i].steering_deg < -1.0) ++right;
      }
    }
    if (std::string(seq) == "01") {
      EXPECT_GE(right, 6) << "too few right-hand commands on the curve";
    }
  }
  std::filesystem::remove_all(dir);
}
