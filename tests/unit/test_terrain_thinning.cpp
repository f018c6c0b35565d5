// tests/eval/thin_rings.py, which makes the HDL-32E model's training scans: SemanticKITTI
// HDL-64E scans cut down to the rings nearest the HDL-32E's laser elevations. Checked with the
// classifier's own ring detection on the real scans it writes.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "terraind/daemon/grid_files.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "terrain_test_util.hpp"
#include "test_data.hpp"

namespace {

namespace fs = std::filesystem;
namespace tt = terraind::terrain;

std::string python() { return fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3"; }

int rings_of(const std::vector<terraind::Point>& pts) {
  tt::ClassifierConfig cfg;
  cfg.geometry = terraind::GridGeometry::from_size(60.0, 0.51282);
  tt::TerrainClassifier c(cfg, terraind::test::extraction_model({tt::Feature::RingSlope}));
  c.compute_features(pts);
  return c.ring_count();
}

TEST(TerrainThinning, KeepsTheRingsNearestTheHdl32eElevationsWithTheirLabels) {
  const fs::path out = fs::temp_directory_path() / "terraind_thin_rings";
  fs::remove_all(out);
  const fs::path seq = terraind::test::data("semantickitti/sequences/03");
  const std::string cmd = python() + " " + (terraind::test::source_dir() / "tests/eval/thin_rings.py").string() +
                          " " + out.string() + " " + seq.string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  for (const char* stem : {"000000", "000009"}) {
    const auto full = terraind::files::read_kitti_scan(seq / "velodyne" / (std::string(stem) + ".bin"));
    const fs::path thin_bin = out / "03" / "velodyne" / (std::string(stem) + ".bin");
    const auto thin = terraind::files::read_kitti_scan(thin_bin);
    // a label per point kept
    EXPECT_EQ(fs::file_size(out / "03" / "labels" / (std::string(stem) + ".label")), 4 * thin.size()) << stem;
    // 20 of the 64 rings: the HDL-32E's elevations -24.0 .. +1.33 deg, 1.33 deg apart
    EXPECT_EQ(rings_of(full), 64) << stem;
    EXPECT_GE(rings_of(thin), 19) << stem;
    EXPECT_LE(rings_of(thin), 20) << stem;
    const double share = static_cast<double>(thin.size()) / static_cast<double>(full.size());
    EXPECT_GT(share, 0.25) << stem;
    EXPECT_LT(share, 0.40) << stem;
  }
  fs::remove_all(out);
}

}  // namespace
