// terraind replay with tracking.enabled on SemanticKITTI sequence 04 (a straight road with
// traffic both ways): tracks.csv names the labelled moving cars, the pictures show tracks blue
// and predictions yellow, the metrics count the tracks, the trail prior turns road cells to
// Street, and the label memory stops carrying the moving cars' cells (their shadows).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <numbers>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "daemon_test_util.hpp"
#include "terraind/daemon/grid_files.hpp"
#include "terraind/daemon/telemetry.hpp"
#include "terraind/hal/can_bus.hpp"
#include "terraind/pipeline/planner/planner.hpp"
#include "terraind/pipeline/vehicle/frames.hpp"
#include "tools/planner_scenes.hpp"
#include "tools/moving_objects.hpp"

namespace t = terraind::test;
namespace fs = std::filesystem;

namespace {

void replay(const fs::path& out, const std::string& sets) {
  const std::string cmd = std::string(TERRAIND_BINARY) + " replay --config " +
                          (t::source_dir() / "config/examples/hdl64e-kitti.yaml").string() + " --scans " +
                          t::data("semantickitti/sequences/04/velodyne").string() + " " + sets + " --out " +
                          out.string() + " > " + out.string() + ".log 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << t::slurp(out.string() + ".log");
}

std::size_t count_rgb(const std::string& png, std::array<std::uint8_t, 3> rgb) {
  // the PNG's deflate blocks are stored, so its pixels appear as they are
  const std::string needle(reinterpret_cast<const char*>(rgb.data()), 3);
  std::size_t n = 0;
  for (std::size_t at = png.find(needle); at != std::string::npos; at = png.find(needle, at + 3)) ++n;
  return n;
}

struct Row {
  int scan = 0;
  unsigned track = 0;
  std::string cls;
  double x = 0, y = 0, speed = 0, yaw_deg = 0, length = 0, width = 0;
};

std::vector<Row> read_tracks(const fs::path& file) {
  std::istringstream in(t::slurp(file));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "scan,track,class,x_m,y_m,yaw_deg,speed_mps,length_m,width_m,detections,scans_unseen");
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    Row r;
    char cls[32] = {0};
    int hits = 0, unseen = 0;
    EXPECT_EQ(std::sscanf(line.c_str(), "%d,%u,%31[a-z],%lf,%lf,%lf,%lf,%lf,%lf,%d,%d", &r.scan, &r.track, cls, &r.x,
                          &r.y, &r.yaw_deg, &r.speed, &r.length, &r.width, &hits, &unseen),
              11)
        << line;
    r.cls = cls;
    rows.push_back(r);
  }
  return rows;
}

/// The DriveCommands of a replay's commands.log, in order.
std::vector<terraind::vehicle::DriveCommand> read_commands(const fs::path& file) {
  std::vector<terraind::vehicle::DriveCommand> v;
  std::istringstream in(t::slurp(file));
  for (std::string line; std::getline(in, line);) {
    terraind::hal::CanFrame f;
    EXPECT_EQ(terraind::hal::parse_can_log_line(line.data(), line.size(), f), terraind::hal::CanLogParse::Ok) << line;
    if (f.id != terraind::vehicle::kDefaultDriveCommandId) continue;
    terraind::vehicle::DriveCommand c;
    EXPECT_EQ(terraind::vehicle::decode_drive_command(f.data.data(), f.dlc, 0x100, c), terraind::vehicle::FrameStatus::Ok);
    v.push_back(c);
  }
  return v;
}

/// The integer after `"key": ` in `json` (the first one), -1 if absent.
long json_int(const std::string& json, const std::string& key) {
  const std::string k = "\"" + key + "\": ";
  const auto at = json.find(k);
  return at == std::string::npos ? -1 : std::strtol(json.c_str() + at + k.size(), nullptr, 10);
}

}  // namespace

TEST(DaemonTracking, ThePlannerKeepsClearOfTheTrackedTraffic) {
  // The planner is handed the moving tracks (planner.avoid_moving, docs/tracking.md "The
  // planner"). On sequence 04 the traffic passes the slow robot by: nothing it would drive is
  // met, so the commands are those of a planner that ignores the tracks, and every commanded
  // template keeps the robot's box clear of every moving track's predicted box (the exact
  // geometry, not the planner's circles).
  const t::TempDir tmp("replay-plan-moving");
  const auto& dir = tmp.path();
  replay(dir / "on", "--set safety.resume_after_s=0");
  replay(dir / "ignore", "--set safety.resume_after_s=0 --set planner.avoid_moving=false");
  const std::vector<Row> rows = read_tracks(dir / "on" / "tracks.csv");
  const std::string on = t::slurp(dir / "on" / "metrics.json");
  const std::string ignore = t::slurp(dir / "ignore" / "metrics.json");
  const auto last_scan = std::count_if(rows.begin(), rows.end(), [](const Row& r) { return r.scan == 9; });
  ASSERT_GE(last_scan, 2);
  EXPECT_EQ(json_int(on, "objects"), last_scan) << on;  // the last plan saw the last scan's moving tracks
  EXPECT_EQ(json_int(on, "ignored"), 0);
  EXPECT_EQ(json_int(on, "refused"), 0);
  EXPECT_EQ(json_int(on, "stops"), 0);
  EXPECT_EQ(json_int(ignore, "objects"), 0) << ignore;
  // plan.csv: per scan, the planner kept clear of that scan's moving tracks
  {
    std::istringstream in(t::slurp(dir / "on" / "plan.csv"));
    std::string line;
    std::getline(in, line);
    EXPECT_EQ(line, "scan,plan,speed_mps,steering_deg,template,admissible,moving_objects,moving_refused,unseen_refused");
    int n = 0;
    while (std::getline(in, line)) {
      int scan = 0, tpl = 0, admissible = 0, objects = 0, refused = 0;
      char plan[8] = {0};
      double speed = 0, steering = 0;
      ASSERT_EQ(std::sscanf(line.c_str(), "%d,%7[a-z],%lf,%lf,%d,%d,%d,%d", &scan, plan, &speed, &steering, &tpl,
                            &admissible, &objects, &refused),
                8)
          << line;
      EXPECT_EQ(scan, n);
      EXPECT_STREQ(plan, "drive");
      EXPECT_GT(admissible, 0);
      EXPECT_EQ(objects, std::count_if(rows.begin(), rows.end(), [&](const Row& r) { return r.scan == scan; }));
      EXPECT_EQ(refused, 0);
      ++n;
    }
    EXPECT_EQ(n, 10);
  }

  const auto cmds = read_commands(dir / "on" / "commands.log");
  const auto same = read_commands(dir / "ignore" / "commands.log");
  ASSERT_EQ(cmds.size(), 11U);  // one per scan, then the last words
  ASSERT_EQ(same.size(), cmds.size());
  for (std::size_t i = 0; i < cmds.size(); ++i) {
    EXPECT_EQ(cmds[i].mode, same[i].mode) << i;
    EXPECT_EQ(cmds[i].speed_mps, same[i].speed_mps) << i;
    EXPECT_EQ(cmds[i].steering_deg, same[i].steering_deg) << i;
  }
  const terraind::GridGeometry geo = terraind::GridGeometry::from_size(60.0, 0.51282);
  const terraind::planner::Planner planner({}, geo);  // hdl64e-kitti.yaml keeps the planner's defaults
  const auto& ts = planner.templates();
  const auto& rb = planner.params().templates.robot;
  int checked = 0, followers = 0;
  for (int k = 0; k < 10; ++k) {
    const auto& c = cmds[static_cast<std::size_t>(k)];
    ASSERT_EQ(c.mode, terraind::vehicle::DriveMode::Drive) << k;
    // the commanded template: its band's speed, its steering
    int tpl = -1;
    for (int i = 0; i < ts.size(); ++i) {
      const auto& sp = ts.at(i);
      if (std::abs(planner.params().templates.bands[static_cast<std::size_t>(sp.band)].speed_mps - c.speed_mps) < 0.05 &&
          std::abs(sp.steering_deg - c.steering_deg) < 0.05) {
        tpl = i;
      }
    }
    ASSERT_GE(tpl, 0) << "scan " << k << ": no template drives " << c.speed_mps << " m/s at " << c.steering_deg << " deg";
    for (const Row& r : rows) {
      if (r.scan != k) continue;
      const double yaw = r.yaw_deg * std::numbers::pi / 180.0;
      terraind::planner::MovingObstacle o;
      o.x_m = r.x;
      o.y_m = r.y;
      o.vx_mps = r.speed * std::cos(yaw);
      o.vy_mps = r.speed * std::sin(yaw);
      o.yaw_rad = yaw;
      o.length_m = r.length;
      o.width_m = r.width;
      // a follower (behind the robot in its lane, faster: the car 23 m behind) is its own
      // driver's to avoid, by the planner's rule; it is counted apart
      if (t::is_follower(planner, tpl, o)) {
        ++followers;
        continue;
      }
      EXPECT_GT(t::closest_approach(planner, tpl, o), rb.safety_distance_m) << "scan " << k << " track " << r.track;
      ++checked;
    }
  }
  std::printf("%d track rows checked against the commanded templates, %d followers\n", checked, followers);
  EXPECT_GE(checked, 10);
  EXPECT_GE(followers, 5);
}

TEST(DaemonTracking, ReplayTracksTheMovingCarsAndDrawsThem) {
  const t::TempDir tmp("replay-tracking");
  const auto& dir = tmp.path();
  replay(dir / "prior", "--set tracking.enabled=true");
  replay(dir / "no-prior", "--set tracking.enabled=true --set tracking.prior=false");
  replay(dir / "off", "--set tracking.enabled=false");

  const std::vector<Row> rows = read_tracks(dir / "prior" / "tracks.csv");
  ASSERT_FALSE(rows.empty());
  EXPECT_FALSE(fs::exists(dir / "off" / "tracks.csv"));
  // every reported moving track is a labelled moving object of its scan (within 2.5 m)
  const auto seq = t::data("semantickitti/sequences/04");
  int matched = 0;
  for (const Row& r : rows) {
    char n[32];
    std::snprintf(n, sizeof n, "%06d", r.scan);
    const auto pts = terraind::files::read_kitti_scan(seq / "velodyne" / (std::string(n) + ".bin"));
    const auto truth = t::moving_truth(pts, t::read_raw_labels(seq / "labels" / (std::string(n) + ".label")), 5, 40.0);
    double best = 1e9;
    for (const auto& o : truth) best = std::min(best, std::hypot(o.x - r.x, o.y - r.y));
    if (best < 2.5) ++matched;
    EXPECT_EQ(r.cls, "vehicle");
    EXPECT_GT(r.speed, 5.0);  // traffic on a through road
  }
  std::printf("tracks.csv: %zu rows, %d on a labelled moving car\n", rows.size(), matched);
  EXPECT_GE(matched, static_cast<int>(rows.size()) * 9 / 10);

  // the pictures: blue tracks and yellow predictions only with tracking
  const std::string last = "grids/000009.png";
  const std::string with = t::slurp(dir / "prior" / last);
  const std::string without = t::slurp(dir / "off" / last);
  EXPECT_GT(count_rgb(with, terraind::terrain::overlay_rgb(terraind::terrain::Overlay::Track)), 20U);
  EXPECT_GT(count_rgb(with, terraind::terrain::overlay_rgb(terraind::terrain::Overlay::Prediction)), 50U);
  EXPECT_EQ(count_rgb(without, terraind::terrain::overlay_rgb(terraind::terrain::Overlay::Track)), 0U);

  // metrics
  const std::string mj = t::slurp(dir / "prior" / "metrics.json");
  EXPECT_NE(mj.find("\"tracks\": {\"started\": "), std::string::npos) << mj;
  EXPECT_EQ(mj.find("\"confirmed\": 0,"), std::string::npos) << mj;
  EXPECT_NE(mj.find("\"resets\": 0}"), std::string::npos) << mj;  // every scan registered: nothing forgotten

  // the prior changes the grids, towards Street; without it tracking leaves them as they are
  // ... and where the labels say what a changed cell is (the most frequent class of its
  // labelled points), the change is mostly right: the road the cars drive on
  int changed = 0, to_street = 0, labelled = 0, labelled_street = 0, unmasked = 0, shadow_to_ground = 0;
  for (int k = 0; k < 10; ++k) {
    char n[32];
    std::snprintf(n, sizeof n, "grids/%06d", k);
    const auto a = terraind::files::read_grid_files(dir / "prior" / n);
    const auto b = terraind::files::read_grid_files(dir / "no-prior" / n);
    const auto c = terraind::files::read_grid_files(dir / "off" / n);
    // tracking without the prior differs from no tracking only where the label memory did
    // not carry a moving car's cells (its shadow is then ground, not Obstacle)
    for (std::size_t i = 0; i < b.labels.size(); ++i) {
      if (b.labels[i] == c.labels[i]) continue;
      ++unmasked;
      shadow_to_ground += (c.labels[i] == terraind::Terrain::Obstacle && b.labels[i] != terraind::Terrain::Obstacle) ? 1 : 0;
    }
    std::snprintf(n, sizeof n, "%06d", k);
    const auto pts = terraind::files::read_kitti_scan(seq / "velodyne" / (std::string(n) + ".bin"));
    const auto labels = t::read_raw_labels(seq / "labels" / (std::string(n) + ".label"));
    std::vector<std::array<int, 3>> votes(a.labels.size(), {0, 0, 0});  // street, rough, other
    for (std::size_t i = 0; i < pts.size(); ++i) {
      int ix = 0, iy = 0;
      if (!a.geometry.cell_of(pts[i].x_m, pts[i].y_m, ix, iy)) continue;
      const std::uint32_t cls = labels[i] & 0xFFFFU;
      if (cls <= 1) continue;
      const int kind = (cls == 40 || cls == 44 || cls == 48 || cls == 49 || cls == 60) ? 0 : cls == 72 ? 1 : 2;
      ++votes[static_cast<std::size_t>(iy * a.geometry.cells + ix)][static_cast<std::size_t>(kind)];
    }
    for (std::size_t i = 0; i < a.labels.size(); ++i) {
      if (a.labels[i] == b.labels[i]) continue;
      ++changed;
      to_street += a.labels[i] == terraind::Terrain::Street ? 1 : 0;
      const auto& v = votes[i];
      if (v[0] + v[1] + v[2] == 0) continue;
      ++labelled;
      labelled_street += (v[0] >= v[1] && v[0] >= v[2]) ? 1 : 0;
    }
  }
  std::printf("trail prior: %d cells changed over 10 scans, %d of them to Street; of the %d holding labelled "
              "points, %d are road\n", changed, to_street, labelled, labelled_street);
  std::printf("moving cars not carried: %d cells differ from no tracking, %d of them Obstacle -> ground\n", unmasked,
              shadow_to_ground);
  EXPECT_GT(shadow_to_ground, unmasked * 3 / 4);
  EXPECT_GT(changed, 10);
  EXPECT_GT(to_street, changed * 3 / 4);
  EXPECT_GT(labelled_street, labelled * 3 / 4);
}

// The track datagram's layout (docs/monitoring.md "Track datagrams"), field by field.
TEST(DaemonTracking, TrackDatagramLayout) {
  terraind::daemon::GridSnapshot g;
  g.scan_index = 77;
  g.stamp_ns = 1'234'567'890'123;
  g.has_tracks = true;
  g.tracks.resize(4);
  g.tracks[0] = {11, terraind::tracking::ObjectClass::Vehicle, 12.5F, -3.25F, 1.5F, 9.75F, 4.5F, 1.75F};
  g.tracks[1] = {12, terraind::tracking::ObjectClass::Pedestrian, -4.0F, 2.0F, -0.5F, 1.25F, 0.6F, 0.4F};
  g.track_count = 2;
  std::vector<std::uint8_t> out(terraind::daemon::kTrackHeaderBytes + 4 * terraind::daemon::kTrackRecordBytes);
  const std::size_t n = terraind::daemon::encode_tracks(g, out.data());
  ASSERT_EQ(n, 32U + 2U * 32U);
  auto u32 = [&](std::size_t at) {
    return static_cast<std::uint32_t>(out[at]) | static_cast<std::uint32_t>(out[at + 1]) << 8 |
           static_cast<std::uint32_t>(out[at + 2]) << 16 | static_cast<std::uint32_t>(out[at + 3]) << 24;
  };
  auto f32 = [&](std::size_t at) {
    const std::uint32_t v = u32(at);
    float f = 0.0F;
    std::memcpy(&f, &v, 4);
    return f;
  };
  EXPECT_EQ(u32(0), 0x544B5254U);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(out.data()), 4), "TRKT");
  EXPECT_EQ(out[4] | out[5] << 8, 1);
  EXPECT_EQ(out[6] | out[7] << 8, 32);
  EXPECT_EQ(u32(8), 77U);
  EXPECT_EQ(static_cast<std::uint64_t>(u32(16)) | static_cast<std::uint64_t>(u32(20)) << 32, 1'234'567'890'123ULL);
  EXPECT_EQ(u32(24), 2U);
  EXPECT_EQ(u32(28), 32U);
  EXPECT_EQ(u32(32), 11U);
  EXPECT_EQ(out[36], 1);  // vehicle
  EXPECT_FLOAT_EQ(f32(40), 12.5F);
  EXPECT_FLOAT_EQ(f32(44), -3.25F);
  EXPECT_FLOAT_EQ(f32(48), 1.5F);
  EXPECT_FLOAT_EQ(f32(52), 9.75F);
  EXPECT_FLOAT_EQ(f32(56), 4.5F);
  EXPECT_FLOAT_EQ(f32(60), 1.75F);
  EXPECT_EQ(u32(64), 12U);
  EXPECT_EQ(out[68], 2);  // pedestrian
  EXPECT_FLOAT_EQ(f32(72), -4.0F);
}
