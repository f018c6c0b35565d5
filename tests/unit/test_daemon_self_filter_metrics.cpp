// Points the daemon leaves out are counted in its metrics, not lost silently (`terraind replay`
// of the real HDL-32E capture, metrics.json):
// - the vehicle's own returns (lidar.self_filter): the capture holds 200-275 returns of the
//   vehicle per revolution (docs/terrain.md), and moving the box away leaves the count at zero;
// - returns beyond a revolution's capacity (lidar.max_scan_points) and points beyond the
//   classifier's buffers (features.max_points): points_truncated, exactly the difference;
// - scans fed to a model trained in other intensity units (the KITTI model, 0-1, on the
//   decoder's 0-255): scans_intensity_mismatch, every scan, and a warning in the log.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <regex>
#include <string>
#include <vector>

#include "daemon_test_util.hpp"

namespace t = terraind::test;

namespace {

long counter_after_replay(const std::filesystem::path& out, const std::string& extra,
                          const std::string& counter) {
  const std::string cmd = std::string(TERRAIND_BINARY) + " replay --config " +
                          (t::source_dir() / "config/examples/hdl32e.yaml").string() + " --pcap " +
                          t::data("velodyne/pcap/hdl32e-monterey.pcap").string() + " --out " +
                          out.string() + extra + " > " + (out.string() + ".log") + " 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const std::string json = t::slurp(out / "metrics.json");
  std::smatch m;
  if (!std::regex_search(json, m, std::regex("\"" + counter + "\": ([0-9]+)"))) {
    ADD_FAILURE() << "no " << counter << " in metrics.json:\n" << json;
    return -1;
  }
  return std::stol(m[1].str());
}

long self_filtered_after_replay(const std::filesystem::path& out, const std::string& extra) {
  return counter_after_replay(out, extra, "points_self_filtered");
}

// Points per scan as replay wrote them (points/NNNNNN.u8: one label per point of the scan).
std::vector<long> points_per_scan(const std::filesystem::path& out) {
  std::vector<long> n;
  for (int i = 0;; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%06d.u8", i);
    const auto f = out / "points" / name;
    if (!std::filesystem::exists(f)) break;
    n.push_back(static_cast<long>(std::filesystem::file_size(f)));
  }
  return n;
}

}  // namespace

TEST(DaemonMetrics, SelfFilteredPointsAreCounted) {
  const auto dir = t::temp_dir("self-filter-metrics");
  const long with_box = self_filtered_after_replay(dir / "box", "");
  EXPECT_GE(with_box, 19L * 150) << "19 revolutions, about 200 vehicle returns each";
  EXPECT_LE(with_box, 19L * 400);
  const long away = self_filtered_after_replay(
      dir / "away", " --set lidar.self_filter.z_min_m=40 --set lidar.self_filter.z_max_m=41");
  EXPECT_EQ(away, 0);
  std::filesystem::remove_all(dir);
}

TEST(DaemonMetrics, PointsBeyondTheBuffersAreCounted) {
  const auto dir = t::temp_dir("truncated-metrics");
  EXPECT_EQ(counter_after_replay(dir / "all", "", "points_truncated"), 0);
  const std::vector<long> all = points_per_scan(dir / "all");
  ASSERT_EQ(all.size(), 19U);
  const long total = std::accumulate(all.begin(), all.end(), 0L);

  // A revolution of this capture holds about 49,000 returns: 20,000 fit.
  const long cut = counter_after_replay(dir / "scan", " --set lidar.max_scan_points=20000",
                                        "points_truncated");
  const std::vector<long> kept = points_per_scan(dir / "scan");
  ASSERT_EQ(kept.size(), all.size());
  for (const long k : kept) EXPECT_LE(k, 20000);
  EXPECT_GT(cut, 19L * 20000);
  EXPECT_EQ(std::accumulate(kept.begin(), kept.end(), 0L) + cut, total);

  // The classifier's buffers: the scan is whole, points past 30,000 stay Unknown, counted.
  const long dropped = counter_after_replay(dir / "classifier", " --set features.max_points=30000",
                                            "points_truncated");
  long expected = 0;
  for (const long n : all) expected += std::max(0L, n - 30000);
  EXPECT_GT(expected, 0);
  EXPECT_EQ(dropped, expected);
  EXPECT_EQ(points_per_scan(dir / "classifier"), all);
  std::filesystem::remove_all(dir);
}

TEST(DaemonMetrics, ScansInTheWrongIntensityUnitsAreCounted) {
  const auto dir = t::temp_dir("intensity-metrics");
  // hdl32e.yaml ships a model without intensity features: nothing to flag.
  EXPECT_EQ(counter_after_replay(dir / "geometry", "", "scans_intensity_mismatch"), 0);
  const std::string kitti =
      " --set model.path=" + (t::source_dir() / "config/models/hdl64e-semantickitti.yaml").string();
  EXPECT_EQ(counter_after_replay(dir / "kitti", kitti, "scans_intensity_mismatch"), 19);
  EXPECT_NE(t::slurp(dir / "kitti.log").find("outside the feature model's intensity range"),
            std::string::npos);
  // ... and classified with their intensities rescaled to the model's training mean
  // (features.intensity_mismatch: rescale, the default), each counted
  EXPECT_NE(t::slurp(dir / "kitti.log").find("classified with its intensities times 0.02"), std::string::npos);
  // the gauge holds the last scan's factor (the mean over all 19 scans), the geometry-only
  // model's replay 1 (nothing rescaled)
  auto factor = [](const std::filesystem::path& out) {
    std::smatch m;
    const std::string json = t::slurp(out / "metrics.json");
    EXPECT_TRUE(std::regex_search(json, m, std::regex(R"("intensity_rescale_factor": ([0-9.eE+-]+))"))) << json;
    return m.empty() ? -1.0 : std::stod(m[1].str());
  };
  EXPECT_EQ(factor(dir / "geometry"), 1.0);
  EXPECT_GT(factor(dir / "kitti"), 0.015);
  EXPECT_LT(factor(dir / "kitti"), 0.035);
  // the first scan's factor (the one logged) is from its own mean, and the line is whole
  EXPECT_NE(t::slurp(dir / "kitti.log").find("(mean of 1 scan)\n"), std::string::npos) << t::slurp(dir / "kitti.log");
  EXPECT_EQ(counter_after_replay(dir / "kitti-rescaled", kitti, "scans_intensity_rescaled"), 19);
  // ... or without the intensity features (drop)
  EXPECT_EQ(counter_after_replay(dir / "dropped", kitti + " --set features.intensity_mismatch=drop",
                                 "scans_intensity_rescaled"),
            0);
  EXPECT_NE(t::slurp(dir / "dropped.log").find("classified without its intensity features"), std::string::npos);
  EXPECT_EQ(counter_after_replay(dir / "kept", kitti + " --set features.intensity_mismatch=keep",
                                 "scans_intensity_mismatch"),
            19);
  EXPECT_EQ(t::slurp(dir / "kept.log").find("classified without its intensity features"), std::string::npos);
  EXPECT_EQ(t::slurp(dir / "kept.log").find("classified with its intensities times"), std::string::npos);
  // Brought to the model's units, the capture's mean intensity (about 11.5) fits.
  EXPECT_EQ(counter_after_replay(dir / "scaled", kitti + " --set features.intensity_scale=0.0235",
                                 "scans_intensity_mismatch"),
            0);
  std::filesystem::remove_all(dir);
}

// mrf.pool_choose_scans in the daemon: the trial ends within the capture's 19 scans, the log
// says (at info, the record's own level: replay once wrote every real-time record as a
// warning) what was measured and which path was kept, and the gauge shows the threads the
// last scan's sampler ran on (hdl32e.yaml: a 60 m grid, a pool of 2).
TEST(DaemonMetrics, TheSamplerPathChosenAtStartIsLoggedAndShown) {
  const auto dir = t::temp_dir("pool-choice");
  const long kept = counter_after_replay(dir / "chosen", " --set mrf.pool_choose_scans=4", "mrf_sampler_threads");
  const std::string log = t::slurp(dir / "chosen.log");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(log, m, std::regex(R"( info sampler: MRF stage p90 [0-9.]+ ms on one thread, [0-9.]+ ms on 2 )"
                                                   R"(\(medians [0-9.]+, [0-9.]+; 4 scans each\): ([12]) threads? from now on)")))
      << log;
  EXPECT_EQ(std::stol(m[1].str()), kept);
  // without the trial, the 60 m grid is on the pool (mrf.pool_min_cells 4096) and nothing is said
  EXPECT_EQ(counter_after_replay(dir / "default", "", "mrf_sampler_threads"), 2);
  EXPECT_EQ(t::slurp(dir / "default.log").find("sampler: MRF stage"), std::string::npos);
  std::filesystem::remove_all(dir);
}
