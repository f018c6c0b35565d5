// A feature model knows the intensity units it was trained in (KITTI's files: 0-1; the Velodyne
// decoder: 0-255). A scan whose mean intensity lies outside every label's intensity Gaussian
// (mean +- 4 sd) is flagged, so that a model fed the wrong sensor's units is seen at once, and
// features.intensity_scale brings the input to the model's units. Real scans, shipped models.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "mrf_test_problems.hpp"
#include "terraind/config/config.hpp"
#include "terraind/config/model_file.hpp"
#include "terraind/daemon/terrain_setup.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "test_data.hpp"

namespace {

namespace tt = terraind::terrain;
namespace t = terraind::test;

tt::ScanStats classify(const std::string& config, const std::string& model,
                       const std::vector<terraind::Point>& pts, double scale) {
  auto cfg = terraind::config::load_file(t::source_dir() / config, {});
  cfg.features.intensity_scale = scale;
  tt::TerrainClassifier c(terraind::setup::classifier_config(cfg),
                          terraind::config::load_model_file(t::source_dir() / model));
  std::vector<std::uint8_t> out(pts.size());
  return c.classify(pts, out);
}

}  // namespace

TEST(TerrainIntensityRange, ScansInAnotherSensorsUnitsAreFlagged) {
  const auto kitti = t::read_scan_points(t::data("semantickitti/sequences/00/velodyne/000000.bin"));
  const auto rellis = t::read_scan_points(t::data("rellis3d-00000/000104.bin"));
  const std::string kcfg = "config/examples/hdl64e-kitti.yaml";
  const std::string kmodel = "config/models/hdl64e-semantickitti.yaml";

  const auto own = classify(kcfg, kmodel, kitti, 1.0);
  EXPECT_FALSE(own.intensity_out_of_model_range) << own.mean_intensity;
  EXPECT_GT(own.mean_intensity, 0.1F);
  EXPECT_LT(own.mean_intensity, 0.6F);
  // The same scan in the Velodyne decoder's 0-255 units.
  const auto wide = classify(kcfg, kmodel, kitti, 255.0);
  EXPECT_TRUE(wide.intensity_out_of_model_range);
  EXPECT_NEAR(wide.mean_intensity, 255.0F * own.mean_intensity, 0.01F * wide.mean_intensity);
  // The RELLIS-3D model on its own scan.
  EXPECT_FALSE(classify("config/examples/rellis-os1.yaml", "config/models/os1-rellis.yaml", rellis, 1.0)
                   .intensity_out_of_model_range);
  // A model without intensity features never flags.
  EXPECT_FALSE(classify(kcfg, "config/models/hdl64e-semantickitti-geometry.yaml", kitti, 255.0)
                   .intensity_out_of_model_range);
}

TEST(TerrainIntensityRange, ScaleIsValidated) {
  tt::ClassifierConfig k;
  k.intensity_scale = 0.0;
  EXPECT_THROW(tt::TerrainClassifier(k, terraind::config::load_model_file(
                                            t::source_dir() / "config/models/os1-rellis.yaml")),
               std::invalid_argument);
  try {
    (void)terraind::config::load_string("features:\n  intensity_scale: 0\n", "t.yaml", ".");
    FAIL() << "no error for intensity_scale 0";
  } catch (const terraind::config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("features.intensity_scale"), std::string::npos) << e.what();
  }
}
