// Classification carried over time with egomotion (thesis 4.5, Figure 4.9): the label memory
// moves with the vehicle, the classifier samples remembered cells that the new scan does not
// see, and on the real SemanticKITTI sequences the carried cells (the blind zone round the
// car, gaps behind obstacles) agree with the labelled points seen there before, when the
// memory is moved by the ICP egomotion as well as by the ground-truth poses, and clearly
// better than a memory left where it was.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "terrain_test_util.hpp"
#include "terraind/config/config.hpp"
#include "terraind/config/label_map.hpp"
#include "terraind/config/model_file.hpp"
#include "terraind/daemon/grid_files.hpp"
#include "terraind/daemon/stage_factory.hpp"
#include "terraind/daemon/stages.hpp"
#include "terraind/daemon/terrain_setup.hpp"
#include "terraind/pipeline/egomotion/label_memory.hpp"
#include "terraind/pipeline/egomotion/scan_matcher.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "test_data.hpp"
#include "tools/road_follow.hpp"

namespace ego = terraind::egomotion;
namespace tt = terraind::terrain;
using terraind::GridGeometry;
using terraind::Terrain;
using terraind::mrf::CellState;

namespace {

int cell_at(const GridGeometry& g, double x, double y) {
  int ix = 0, iy = 0;
  if (!g.cell_of(x, y, ix, iy)) return -1;
  return iy * g.cells + ix;
}

}  // namespace

TEST(LabelMemory, MovesWithTheVehicleAgesAndForgets) {
  const GridGeometry g = GridGeometry::from_size(20.0, 0.5);  // 40 x 40 cells
  ego::LabelMemory mem(g, {.max_age_scans = 3});
  std::vector<Terrain> labels(static_cast<std::size_t>(g.num_cells()), Terrain::Street);
  std::vector<CellState> state(labels.size(), CellState::Fixed);
  const int wall = cell_at(g, 5.1, 2.1);
  labels[static_cast<std::size_t>(wall)] = Terrain::Obstacle;
  state[static_cast<std::size_t>(wall)] = CellState::Data;
  mem.record(labels, state);
  EXPECT_EQ(mem.carried_cells(), 1);  // only what the scan saw

  // The vehicle drives 1 m forward: the wall is 1 m closer.
  mem.advance({1.0, 0.0, 0.0});
  EXPECT_EQ(mem.carried()[static_cast<std::size_t>(cell_at(g, 4.1, 2.1))], Terrain::Obstacle);
  EXPECT_EQ(mem.age()[static_cast<std::size_t>(cell_at(g, 4.1, 2.1))], 1);
  EXPECT_EQ(mem.carried()[static_cast<std::size_t>(wall)], Terrain::Unknown);
  EXPECT_EQ(mem.carried_cells(), 1);

  // It turns left by 90 deg on the spot: what was ahead-left is now behind-left... the point
  // (4.1, 2.1) of the old frame lies at R(-90) (4.1, 2.1) = (2.1, -4.1) in the new one.
  mem.advance({0.0, 0.0, M_PI / 2});
  EXPECT_EQ(mem.carried()[static_cast<std::size_t>(cell_at(g, 2.1, -4.1))], Terrain::Obstacle);
  EXPECT_EQ(mem.carried_cells(), 1);

  // Seen again as Street: the observation wins. Unseen cells keep what they carry.
  std::fill(state.begin(), state.end(), CellState::Fixed);
  std::fill(labels.begin(), labels.end(), Terrain::Street);
  const int road = cell_at(g, -3.0, -3.0);
  state[static_cast<std::size_t>(road)] = CellState::Data;
  mem.record(labels, state);
  EXPECT_EQ(mem.carried_cells(), 2);
  EXPECT_EQ(mem.carried()[static_cast<std::size_t>(road)], Terrain::Street);
  EXPECT_EQ(mem.age()[static_cast<std::size_t>(road)], 0);

  // Aged past max_age_scans (3): the wall (age 2) survives one more scan, then goes.
  mem.advance({});
  EXPECT_EQ(mem.carried()[static_cast<std::size_t>(cell_at(g, 2.1, -4.1))], Terrain::Obstacle);
  mem.advance({});
  EXPECT_EQ(mem.carried()[static_cast<std::size_t>(cell_at(g, 2.1, -4.1))], Terrain::Unknown);
  EXPECT_EQ(mem.carried()[static_cast<std::size_t>(road)], Terrain::Street);  // age 2
  mem.advance({});
  mem.advance({});
  EXPECT_EQ(mem.carried_cells(), 0);

  // Moved out of the grid: gone. So after a jump too far for an int cell index (a wild
  // position fix), and after a motion that is not a number.
  mem.record(labels, state);
  mem.advance({30.0, 0.0, 0.0});
  EXPECT_EQ(mem.carried_cells(), 0);
  for (const ego::Pose2d jump : {ego::Pose2d{1e10, 0.0, 0.0}, ego::Pose2d{0.0, -1e300, 0.0},
                                 ego::Pose2d{std::nan(""), 0.0, 0.0}}) {
    mem.record(labels, state);
    mem.advance(jump);
    EXPECT_EQ(mem.carried_cells(), 0);
  }
  int ix = 0, iy = 0;
  EXPECT_FALSE(g.cell_of(3e9, 0.0, ix, iy));
  EXPECT_FALSE(g.cell_of(0.0, 1e300, ix, iy));
  EXPECT_FALSE(g.cell_of(std::numeric_limits<double>::infinity(), 0.0, ix, iy));
  EXPECT_FALSE(g.cell_of(10.0, 0.0, ix, iy));  // the grid's far edge belongs to no cell
  EXPECT_TRUE(g.cell_of(9.99, -10.0, ix, iy));
  EXPECT_EQ(ix, 39);
  EXPECT_EQ(iy, 0);
  mem.record(labels, state);
  mem.reset();
  EXPECT_EQ(mem.carried_cells(), 0);
  EXPECT_THROW(ego::LabelMemory(g, {.max_age_scans = 0}), std::invalid_argument);
}

// A flat road in a ring 4-9 m round the sensor, nothing nearer (the blind zone) and nothing
// beyond: a carried Obstacle in the blind zone stays, carried Street far out is sampled
// there, and without carried labels both stay Unknown. set_carried() holds for one scan.
TEST(LabelMemory, ClassifierSamplesCarriedCellsWithoutData) {
  std::vector<terraind::Point> pts;
  for (double r = 4.0; r <= 9.0; r += 0.1) {
    for (double a = 0.0; a < 2 * M_PI; a += 0.01) terraind::test::add_point(pts, r * std::cos(a), r * std::sin(a), -1.7);
  }
  tt::ClassifierConfig cfg;
  cfg.geometry = GridGeometry::from_size(30.0, 0.5);
  cfg.blind_radius_m = 3.5;
  cfg.fill_radius_m = 1.0;
  cfg.threads = 1;
  const tt::Model model =
      terraind::test::one_feature_model(tt::Feature::HeightDifference, -3.9F, 0.3F, -2.0F, 0.5F, 0.0F, 0.6F);
  tt::TerrainClassifier c(cfg, model);
  std::vector<std::uint8_t> out(pts.size());
  const GridGeometry& g = cfg.geometry;
  const auto near = static_cast<std::size_t>(cell_at(g, 1.2, 0.3));   // blind zone
  const auto far = static_cast<std::size_t>(cell_at(g, 13.0, 0.3));   // beyond the fill radius
  c.classify(pts, out);
  EXPECT_EQ(c.grid().labels[near], Terrain::Unknown);
  EXPECT_EQ(c.grid().labels[far], Terrain::Unknown);
  EXPECT_EQ(c.grid().labels[static_cast<std::size_t>(cell_at(g, 6.0, 0.3))], Terrain::Street);

  std::vector<Terrain> carried(static_cast<std::size_t>(g.num_cells()), Terrain::Unknown);
  carried[near] = Terrain::Obstacle;
  carried[far] = Terrain::Street;
  const auto seen = static_cast<std::size_t>(cell_at(g, 6.0, 0.3));
  carried[seen] = Terrain::Obstacle;  // a cell this scan sees: its data decide
  c.set_carried(carried, 2.0F);
  c.classify(pts, out);
  EXPECT_EQ(c.grid().labels[near], Terrain::Obstacle);
  EXPECT_EQ(c.grid().labels[far], Terrain::Street);
  EXPECT_EQ(c.grid().labels[seen], Terrain::Street);
  EXPECT_EQ(c.problem().state[near], CellState::NoData);

  c.classify(pts, out);  // no set_carried: nothing carried
  EXPECT_EQ(c.grid().labels[near], Terrain::Unknown);
  EXPECT_EQ(c.grid().labels[far], Terrain::Unknown);

  EXPECT_THROW(c.set_carried(std::vector<Terrain>(5, Terrain::Street), 1.0F), std::invalid_argument);
  EXPECT_THROW(c.set_carried(carried, -1.0F), std::invalid_argument);
}

namespace {

// Icp / Truth / Standstill: the memory moved by the ICP egomotion, by the ground-truth poses,
// or not at all; NotCarried: moved by the poses (to pick the same cells) but not given to the
// classifier, which then fills those cells from their neighbours or leaves them Unknown.
enum class Motion { Icp, Truth, Standstill, NotCarried };

struct Agreement {
  long carried = 0;   // cells without data this scan that carry a label and hold old labelled points
  long agree = 0;     // ... whose output label is their truth (scorer's rule)
  long obstacle_truth = 0, obstacle_found = 0;  // ... of them with Obstacle truth
  long blind = 0;     // output cells in the blind zone with a sampled label
  long data = 0, data_agree = 0;  // cells with data, truth from this scan's own points (the scorer's cells)
  long icp_lost = 0;
  [[nodiscard]] double rate() const { return carried > 0 ? static_cast<double>(agree) / static_cast<double>(carried) : 0.0; }
};

// Classifies the ten scans of a sequence in order with the label memory moved by `motion`;
// for each scan from the second on, the truth of every cell is the majority class of the
// labelled points of the up to five scans before it (moved into this scan's frame by the
// ground-truth poses), as in the scorer (an Obstacle output is right where any Obstacle point
// lies).
Agreement run_sequence(const std::string& seq, Motion motion) {
  namespace t = terraind::test;
  const auto cfg = terraind::config::load_file(t::source_dir() / "config/examples/hdl64e-kitti.yaml", {});
  tt::TerrainClassifier c(terraind::setup::classifier_config(cfg),
                          terraind::config::load_model_file(t::source_dir() / "config/models/hdl64e-semantickitti.yaml"));
  const tt::LabelMap map = terraind::config::load_label_map(t::source_dir() / "config/labels/semantickitti.yaml");
  const GridGeometry g = c.config().geometry;
  const auto dir = t::data("semantickitti/sequences/" + seq);
  const auto poses = t::lidar_poses(dir);
  ego::ScanMatcher matcher({}, 200000);
  ego::LabelMemory mem(g, {.max_age_scans = 5});
  std::vector<std::vector<terraind::Point>> scans;
  std::vector<std::vector<std::uint16_t>> classes;
  Agreement a;
  for (std::size_t k = 0; k < 10; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "%06zu", k);
    scans.push_back(terraind::files::read_kitti_scan(dir / "velodyne" / (std::string(name) + ".bin")));
    classes.push_back(terraind::files::read_label_classes(dir / "labels" / (std::string(name) + ".label")));
    const ego::MotionEstimate& m = matcher.match(scans.back());
    if (k > 0) {
      ego::Pose2d step{};
      if (motion == Motion::Icp) {
        if (m.status != ego::MotionStatus::Ok) ++a.icp_lost;
        step = m.previous_from_current;
      } else if (motion == Motion::Truth || motion == Motion::NotCarried) {
        const Eigen::Matrix4d rel = poses[k - 1].inverse() * poses[k];
        step = {rel(0, 3), rel(1, 3), std::atan2(rel(1, 0), rel(0, 0))};
      }
      if (motion == Motion::Icp && m.status != ego::MotionStatus::Ok) {
        mem.reset();
      } else {
        mem.advance(step);
      }
    }
    if (motion != Motion::NotCarried) c.set_carried(mem.carried(), 2.0F);
    std::vector<std::uint8_t> out(scans.back().size());
    c.classify(scans.back(), out);
    if (k > 0) {
      // the cells the scorer scores: this scan's own labelled points
      std::vector<std::array<int, 4>> own(static_cast<std::size_t>(g.num_cells()), {0, 0, 0, 0});
      for (std::size_t i = 0; i < scans[k].size(); ++i) {
        const int code = map.of(classes[k][i]);
        const int cell = c.point_cells()[i];
        if (code > 0 && cell >= 0) ++own[static_cast<std::size_t>(cell)][static_cast<std::size_t>(code)];
      }
      for (std::size_t cell = 0; cell < own.size(); ++cell) {
        const auto& v = own[cell];
        if (v[1] + v[2] + v[3] == 0) continue;
        int maj = 1;
        for (int l = 2; l <= 3; ++l) if (v[static_cast<std::size_t>(l)] > v[static_cast<std::size_t>(maj)]) maj = l;
        const Terrain got = c.grid().labels[cell];
        ++a.data;
        a.data_agree += ((got == Terrain::Obstacle && v[3] > 0) || static_cast<int>(got) == maj) ? 1 : 0;
      }
      // truth votes per cell from the earlier scans' labelled points
      std::vector<std::array<int, 4>> votes(static_cast<std::size_t>(g.num_cells()), {0, 0, 0, 0});
      const Eigen::Matrix4d inv = poses[k].inverse();
      for (std::size_t j = (k >= 5 ? k - 5 : 0); j < k; ++j) {
        const Eigen::Matrix4d to_k = inv * poses[j];
        for (std::size_t i = 0; i < scans[j].size(); ++i) {
          const int code = map.of(classes[j][i]);
          if (code <= 0) continue;
          const auto& p = scans[j][i];
          const Eigen::Vector4d q = to_k * Eigen::Vector4d(p.x_m, p.y_m, p.z_m, 1.0);
          const int cell = cell_at(g, q.x(), q.y());
          if (cell >= 0) ++votes[static_cast<std::size_t>(cell)][static_cast<std::size_t>(code)];
        }
      }
      for (std::size_t cell = 0; cell < votes.size(); ++cell) {
        const double x = g.center_m(static_cast<int>(cell) % g.cells), y = g.center_m(static_cast<int>(cell) / g.cells);
        const Terrain got = c.grid().labels[cell];
        if (std::hypot(x, y) < 3.5 && got != Terrain::Unknown) ++a.blind;
        if (c.problem().state[cell] == CellState::Data || mem.carried()[cell] == Terrain::Unknown) continue;
        const auto& v = votes[cell];
        if (v[1] + v[2] + v[3] == 0) continue;
        int maj = 1;
        for (int l = 2; l <= 3; ++l) if (v[static_cast<std::size_t>(l)] > v[static_cast<std::size_t>(maj)]) maj = l;
        ++a.carried;
        const bool ok = (got == Terrain::Obstacle && v[3] > 0) || static_cast<int>(got) == maj;
        a.agree += ok ? 1 : 0;
        if (maj == 3) {
          ++a.obstacle_truth;
          a.obstacle_found += got == Terrain::Obstacle ? 1 : 0;
        }
      }
    }
    // what this scan saw (the memory keeps its own copy)
    mem.record(c.grid().labels, c.problem().state);
  }
  return a;
}

}  // namespace

TEST(LabelMemory, CarriedCellsAgreeWithWhatWasSeenThereOnFiveSequences) {
  Agreement icp, truth, still, none;
  for (const char* seq : {"00", "01", "03", "04", "10"}) {
    const Agreement i = run_sequence(seq, Motion::Icp);
    const Agreement t = run_sequence(seq, Motion::Truth);
    const Agreement s = run_sequence(seq, Motion::Standstill);
    const Agreement n = run_sequence(seq, Motion::NotCarried);
    std::printf("[ seq %s ] carried cells with old labels: ICP %ld agree %.3f (Obstacle %ld/%ld), "
                "poses %ld agree %.3f, standstill %ld agree %.3f, not carried %.3f; blind-zone cells "
                "labelled %ld (not carried %ld); ICP lost %ld\n",
                seq, i.carried, i.rate(), i.obstacle_found, i.obstacle_truth, t.carried, t.rate(),
                s.carried, s.rate(), n.rate(), i.blind, n.blind, i.icp_lost);
    for (const auto& [sum, one] : {std::pair{&icp, &i}, std::pair{&truth, &t}, std::pair{&still, &s},
                                   std::pair{&none, &n}}) {
      sum->carried += one->carried;
      sum->agree += one->agree;
      sum->obstacle_truth += one->obstacle_truth;
      sum->obstacle_found += one->obstacle_found;
      sum->blind += one->blind;
      sum->icp_lost += one->icp_lost;
      sum->data += one->data;
      sum->data_agree += one->data_agree;
    }
  }
  std::printf("[ all ] ICP %ld cells agree %.4f (Obstacle %ld/%ld), poses %ld agree %.4f, standstill %ld "
              "agree %.4f, not carried %ld agree %.4f (Obstacle %ld/%ld)\n",
              icp.carried, icp.rate(), icp.obstacle_found, icp.obstacle_truth, truth.carried, truth.rate(),
              still.carried, still.rate(), none.carried, none.rate(), none.obstacle_found, none.obstacle_truth);
  auto data_rate = [](const Agreement& x) { return static_cast<double>(x.data_agree) / static_cast<double>(x.data); };
  std::printf("[ all ] cells with data (the scorer's): agree %.4f carried by ICP, %.4f not carried (%ld cells)\n",
              data_rate(icp), data_rate(none), icp.data);
  // Measured: ICP 0.869 (Obstacle 0.858), poses 0.870, standstill 0.787, not carried 0.798
  // (Obstacle 0.650) over 87,348 carried cells.
  EXPECT_EQ(icp.icp_lost, 0);
  EXPECT_GT(icp.carried, 50000);
  EXPECT_GT(icp.rate(), 0.85);
  EXPECT_GT(icp.rate(), truth.rate() - 0.01);  // ICP moves the memory as well as the poses do
  EXPECT_GT(icp.rate(), still.rate() + 0.05);  // ... and far better than not moving it
  EXPECT_GT(icp.rate(), none.rate() + 0.05);   // carrying beats filling from the neighbours
  EXPECT_GT(static_cast<double>(icp.obstacle_found) / static_cast<double>(icp.obstacle_truth),
            static_cast<double>(none.obstacle_found) / static_cast<double>(none.obstacle_truth) + 0.1);
  // The cells the scan sees are hardly touched by the carried ones beside them.
  EXPECT_NEAR(data_rate(icp), data_rate(none), 0.005);
}

// The scan matcher on real scans: consecutive scans register (Ok, about the ground-truth
// motion); a jump to a scan 6 m back (what replaying a sequence from its start again looks
// like) is refused (Lost), and the scan after it registers again. A tilted mount is levelled
// first: the same scans turned by the mount's pitch and roll give the same motion.
TEST(ScanMatcher, RegistersConsecutiveScansAndRefusesAJump) {
  namespace t = terraind::test;
  const auto dir = t::data("semantickitti/sequences/00");
  const auto poses = t::lidar_poses(dir);
  auto scan = [&](int k) { return t::kitti_scan(dir, k); };
  ego::ScanMatcher m({}, 200000);
  EXPECT_EQ(m.match(scan(5)).status, ego::MotionStatus::First);
  const ego::MotionEstimate& a = m.match(scan(6));
  ASSERT_EQ(a.status, ego::MotionStatus::Ok) << ego::to_string(a.status);
  const Eigen::Matrix4d rel = poses[5].inverse() * poses[6];
  EXPECT_NEAR(a.previous_from_current.x_m, rel(0, 3), 0.05);
  EXPECT_NEAR(a.previous_from_current.y_m, rel(1, 3), 0.05);
  EXPECT_EQ(m.match(scan(7)).status, ego::MotionStatus::Ok);
  const ego::MotionEstimate& jump = m.match(scan(0));  // 7 scans, about 5 m, back
  EXPECT_EQ(jump.status, ego::MotionStatus::Lost)
      << jump.icp.matches << " matches of " << jump.scan_points << ", x " << jump.icp.pose.x_m;
  EXPECT_EQ(m.match(scan(1)).status, ego::MotionStatus::Ok);
  EXPECT_EQ(m.matched(), 3U);
  EXPECT_EQ(m.lost(), 1U);
  m.reset();
  EXPECT_EQ(m.match(scan(2)).status, ego::MotionStatus::First);

  // Mounted 4 deg pitched down and 2 deg rolled: points in the sensor's own axes.
  ego::ScanMatcherConfig tilted;
  tilted.mount_pitch_deg = 4.0;
  tilted.mount_roll_deg = 2.0;
  ego::ScanMatcher mt(tilted, 200000);
  const double p = 4.0 * M_PI / 180.0, r = 2.0 * M_PI / 180.0;
  // levelled = Ry(pitch) Rx(roll) * sensor, so sensor = (Ry Rx)^T * levelled
  const Eigen::Matrix3d level = (Eigen::AngleAxisd(p, Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(r, Eigen::Vector3d::UnitX())).toRotationMatrix();
  auto tilt = [&](std::vector<terraind::Point> pts) {
    for (auto& q : pts) {
      const Eigen::Vector3d v = level.transpose() * Eigen::Vector3d(q.x_m, q.y_m, q.z_m);
      q.x_m = static_cast<float>(v.x());
      q.y_m = static_cast<float>(v.y());
      q.z_m = static_cast<float>(v.z());
    }
    return pts;
  };
  (void)mt.match(tilt(scan(5)));
  const ego::MotionEstimate& b = mt.match(tilt(scan(6)));
  ASSERT_EQ(b.status, ego::MotionStatus::Ok);
  EXPECT_NEAR(b.previous_from_current.x_m, rel(0, 3), 0.05);
  EXPECT_NEAR(b.previous_from_current.y_m, rel(1, 3), 0.05);
  // Without levelling the tilted scans' ground is a slope: the virtual scan changes.
  ego::ScanMatcher untilted({}, 200000);
  (void)untilted.match(tilt(scan(5)));
  const ego::MotionEstimate& c = untilted.match(tilt(scan(6)));
  EXPECT_NE(c.scan_points, b.scan_points);
}

// The vehicle's own returns move with it: a bonnet in the virtual scan's height band (here
// 2.6-3.0 m ahead, 0.7 m above the road: past the virtual scan's 2.5 m minimum range) enters
// the virtual scan as entries that stand still while the world moves. lidar.self_filter
// leaves them out: the virtual scan is the one of the scan without them, and so the motion.
TEST(ScanMatcher, LeavesTheVehiclesOwnReturnsOut) {
  namespace t = terraind::test;
  const auto dir = t::data("semantickitti/sequences/00");
  auto scan = [&](int k, bool bonnet) {
    auto pts = t::kitti_scan(dir, k);
    if (bonnet) {
      for (int i = 0; i < 400; ++i) {
        terraind::Point p;
        p.x_m = 2.6F + 0.001F * static_cast<float>(i);
        p.y_m = -0.8F + 0.004F * static_cast<float>(i);
        p.z_m = -1.0F;
        pts.push_back(p);
      }
    }
    return pts;
  };
  ego::ScanMatcherConfig filtered;
  filtered.self_filter = {.enabled = true, .x_min_m = -1.8F, .x_max_m = 3.1F, .y_min_m = -1.7F,
                          .y_max_m = 1.6F, .z_min_m = -1.05F, .z_max_m = -0.35F};
  ego::ScanMatcher plain({}, 200000), with_bonnet({}, 200000), with_filter(filtered, 200000);
  (void)plain.match(scan(5, false));
  (void)with_bonnet.match(scan(5, true));
  (void)with_filter.match(scan(5, true));
  const ego::MotionEstimate a = plain.match(scan(6, false));
  const ego::MotionEstimate b = with_bonnet.match(scan(6, true));
  const ego::MotionEstimate& c = with_filter.match(scan(6, true));
  ASSERT_EQ(a.status, ego::MotionStatus::Ok);
  ASSERT_EQ(c.status, ego::MotionStatus::Ok);
  EXPECT_GT(b.scan_points, a.scan_points);  // the bonnet's rays
  EXPECT_EQ(c.scan_points, a.scan_points);
  EXPECT_NEAR(c.previous_from_current.x_m, a.previous_from_current.x_m, 0.01);
  EXPECT_NEAR(c.previous_from_current.y_m, a.previous_from_current.y_m, 0.01);
}

// The terrain stage as the daemon runs it (egomotion on its own thread): scans 0.1 s apart
// register; a gap of more than egomotion.max_gap_s, or a stamp that goes back, starts afresh
// (a First: nothing registered across it, the memory forgotten and rebuilt from that scan).
TEST(ScanMatcher, TheDaemonsTerrainStageStartsAfreshAfterAGap) {
  namespace t = terraind::test;
  auto cfg = terraind::config::load_file(t::source_dir() / "config/examples/hdl64e-kitti.yaml",
                                         {"can.backend=log"});
  terraind::daemon::StageOptions so;
  so.replay = true;
  so.command_log = std::filesystem::temp_directory_path() / ("terraind-gap-" + std::to_string(::getpid()) + ".log");
  terraind::daemon::Stages stages = terraind::daemon::make_stages(cfg, so);
  ASSERT_TRUE(stages.terrain);
  const auto dir = t::data("semantickitti/sequences/00");
  terraind::LabelGrid grid(stages.terrain->geometry());
  std::vector<std::uint8_t> labels(200000);
  std::vector<std::vector<terraind::Point>> scans;
  for (int k = 0; k < 6; ++k) scans.push_back(t::kitti_scan(dir, k));
  auto run = [&](int k, double t_s) {
    const auto& pts = scans[static_cast<std::size_t>(k)];
    terraind::daemon::ScanView v{pts.data(), pts.size(), static_cast<std::uint64_t>(k),
                                 static_cast<std::int64_t>(t_s * 1e9), false};
    stages.terrain->classify(v, grid, labels.data());
    return stages.terrain->last_counts();
  };
  EXPECT_EQ(run(0, 0.0).egomotion, ego::MotionStatus::First);   // first
  EXPECT_EQ(run(1, 0.1).egomotion, ego::MotionStatus::Ok);   // registered
  const int before = run(2, 0.2).carried_cells;  // seen in scans 0-2
  const auto gap = run(3, 1.2);                   // 1 s gap: afresh
  EXPECT_EQ(gap.egomotion, ego::MotionStatus::First);
  // only what scan 3 itself saw (measured: 4,348 cells against 6,078 for scans 0-2)
  std::printf("carried cells: %d after scans 0-2, %d after the gap\n", before, gap.carried_cells);
  EXPECT_LT(gap.carried_cells, before - 1000) << gap.carried_cells << " vs " << before;
  EXPECT_EQ(run(4, 1.3).egomotion, ego::MotionStatus::Ok);
  EXPECT_EQ(run(5, 0.5).egomotion, ego::MotionStatus::First);   // the clock went back
  std::filesystem::remove(so.command_log);
}

namespace {
// A 32-ring lidar 1.73 m above flat ground at x = sx, ray-cast against walls 3 m high at
// y = +4 (and y = -4), 120 m long: a road between walls or hedges. 2 cm range noise.
std::vector<terraind::Point> corridor_scan(double sx, bool two_walls, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, 0.02);
  std::vector<terraind::Point> pts;
  const double h = 1.73;
  for (int ring = 0; ring < 32; ++ring) {
    const double el = (-25.0 + ring * 27.0 / 31.0) * M_PI / 180.0;
    for (int a = 0; a < 1800; ++a) {
      const double az = a * 0.2 * M_PI / 180.0;
      const double dx = std::cos(el) * std::cos(az), dy = std::cos(el) * std::sin(az), dz = std::sin(el);
      double best = 1e9;
      if (dz < 0) best = h / -dz;
      for (const double wy : {4.0, -4.0}) {
        if ((!two_walls && wy < 0) || dy * wy <= 0) continue;
        const double t = wy / dy;
        if (t * dz > -h && t * dz < 1.3 && std::abs(sx + t * dx) < 60.0) best = std::min(best, t);
      }
      if (best > 70.0) continue;
      const double r = best + noise(rng);
      pts.push_back(terraind::Point{static_cast<float>(r * dx), static_cast<float>(r * dy), static_cast<float>(r * dz)});
    }
  }
  return pts;
}
}  // namespace

// A corridor (one wall, or two) looks the same from anywhere along it: the scans fix the
// rotation and the offset across it, not the motion along it. The registration says so
// (Unconstrained, its weak direction along the walls) instead of reporting the 1 m per scan
// it cannot see as 0 m; with a guess (the EKF's, or the last motion) the motion along the walls
// is the guess's and the rest the registration's; without one the motion is lost.
TEST(ScanMatcher, ACorridorTakesTheMotionAlongItFromTheGuess) {
  for (const bool two : {false, true}) {
    std::mt19937 rng(1);
    ego::ScanMatcher m({}, 200000);
    const auto first = corridor_scan(0.0, two, rng);
    ASSERT_EQ(m.match(first).status, ego::MotionStatus::First);
    // no guess: nothing to take the motion along the walls from
    const auto second = corridor_scan(1.0, two, rng);
    const ego::MotionEstimate& lost = m.match(second);
    EXPECT_EQ(lost.status, ego::MotionStatus::Lost) << two;
    EXPECT_EQ(lost.icp.status, ego::Icp2dStatus::Unconstrained) << two;
    EXPECT_LT(lost.icp.constraint_ratio, 0.15) << two;
    EXPECT_GT(std::abs(lost.icp.weak_x), 0.99) << two;  // along the walls
    // a guess 20 cm short and 10 cm to the side: along the walls the guess, across them the scans
    for (int k = 2; k < 5; ++k) {
      const auto pts = corridor_scan(static_cast<double>(k), two, rng);
      const ego::Pose2d guess{0.8, 0.1, 0.0};
      const ego::MotionEstimate& e = m.match(pts, &guess);
      ASSERT_EQ(e.status, ego::MotionStatus::Ok) << two << " " << k;
      EXPECT_TRUE(e.unconstrained);
      EXPECT_NEAR(e.previous_from_current.x_m, 0.8, 0.01) << two << " " << k;
      EXPECT_NEAR(e.previous_from_current.y_m, 0.0, 0.02) << two << " " << k;
      EXPECT_NEAR(e.previous_from_current.yaw_rad, 0.0, 0.003) << two << " " << k;
    }
    EXPECT_EQ(m.unconstrained(), 3U);
  }
  // The 45 consecutive real pairs of Egomotion.IcpOnVirtualScansFollowsTheCarThroughFiveSequences
  // (and every registration of the HDL-32E captures) have ratios of 0.32 and more.
}
