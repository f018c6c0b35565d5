// A feature model knows the intensity units it was trained in (KITTI's files: 0-1; the Velodyne
// decoder: 0-255). A scan whose mean intensity lies outside every label's intensity Gaussian
// (mean +- 4 sd), or below a quarter of the lowest label mean, is flagged, so that a model fed
// the wrong sensor's units is seen at once, and features.intensity_scale brings the input to
// the model's units. Real scans, shipped models.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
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
  // ... and in units a hundred times smaller (0-0.01), under a quarter of every label's mean
  const auto narrow = classify(kcfg, kmodel, kitti, 0.01);
  EXPECT_TRUE(narrow.intensity_out_of_model_range) << narrow.mean_intensity;
  // The RELLIS-3D model on its own scan, and on it in units a thousand times smaller or larger:
  // its Gaussians (means 0.001-0.004, sd 0.001-0.002) reach below zero, so only the ratio to
  // the lowest label mean flags the smaller units.
  const std::string rcfg = "config/examples/rellis-os1.yaml", rmodel = "config/models/os1-rellis.yaml";
  EXPECT_FALSE(classify(rcfg, rmodel, rellis, 1.0).intensity_out_of_model_range);
  EXPECT_FALSE(classify(rcfg, rmodel, rellis, 0.5).intensity_out_of_model_range);
  EXPECT_TRUE(classify(rcfg, rmodel, rellis, 0.001).intensity_out_of_model_range);
  EXPECT_TRUE(classify(rcfg, rmodel, rellis, 1000.0).intensity_out_of_model_range);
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

namespace {

/// The model without its intensity features: every other feature, Gaussian and mixture
/// component as it was.
tt::Model without_intensity(const tt::Model& m) {
  tt::Model r = m;
  int to = 0;
  for (int k = 0; k < m.num_features; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    if (tt::TerrainClassifier::is_intensity_feature(m.features[kk])) continue;
    const auto tt_ = static_cast<std::size_t>(to++);
    r.features[tt_] = m.features[kk];
    for (std::size_t l = 0; l < terraind::kNumTerrain; ++l) {
      r.gaussians.mean[l][tt_] = m.gaussians.mean[l][kk];
      r.gaussians.stddev[l][tt_] = m.gaussians.stddev[l][kk];
      r.gaussians.unmeasured[l][tt_] = m.gaussians.unmeasured[l][kk];
      for (std::size_t c = 0; c < r.gaussians.mixture[l].size(); ++c) {
        r.gaussians.mixture[l][c].mean[tt_] = m.gaussians.mixture[l][c].mean[kk];
        r.gaussians.mixture[l][c].stddev[tt_] = m.gaussians.mixture[l][c].stddev[kk];
      }
    }
  }
  r.num_features = to;
  r.gaussians.num_features = to;
  return r;
}

std::vector<terraind::Terrain> labels_of(const std::string& mismatch, const tt::Model& model,
                                         const std::vector<terraind::Point>& pts, double scale, tt::ScanStats& st) {
  auto cfg = terraind::config::load_file(t::source_dir() / "config/examples/hdl64e-kitti.yaml", {});
  cfg.features.intensity_scale = scale;
  cfg.features.intensity_mismatch = mismatch;
  tt::TerrainClassifier c(terraind::setup::classifier_config(cfg), model);
  std::vector<std::uint8_t> out(pts.size());
  st = c.classify(pts, out);
  return c.grid().labels;
}

/// Two scans of SemanticKITTI sequence 10 (read once).
const std::vector<std::vector<terraind::Point>>& sequence10_scans() {
  static const std::vector<std::vector<terraind::Point>> scans = [] {
    std::vector<std::vector<terraind::Point>> v;
    for (const char* stem : {"000000", "000005"}) {
      v.push_back(t::read_scan_points(t::data(std::string("semantickitti/sequences/10/velodyne/") + stem + ".bin")));
    }
    return v;
  }();
  return scans;
}

}  // namespace

// The KITTI model fed a scan in the decoder's 0-255 units: kept, its intensity features read
// every cell as far from every label's, and the ground becomes one label; dropped (the
// default), the scan is classified as the model without them would classify it.
TEST(TerrainIntensityRange, AMismatchedScanIsClassifiedWithoutItsIntensityFeatures) {
  const tt::Model full = terraind::config::load_model_file(t::source_dir() / "config/models/hdl64e-semantickitti.yaml");
  const tt::Model geometry = without_intensity(full);
  ASSERT_EQ(geometry.num_features, full.num_features - 2);
  int rough_own = 0, rough_kept = 0, rough_dropped = 0;
  long same = 0, cells = 0;
  for (const auto& kitti : sequence10_scans()) {
    tt::ScanStats own, kept, dropped, reduced;
    const auto a = labels_of("drop", full, kitti, 1.0, own);
    const auto k = labels_of("keep", full, kitti, 255.0, kept);
    const auto d = labels_of("drop", full, kitti, 255.0, dropped);
    const auto g = labels_of("drop", geometry, kitti, 255.0, reduced);
    EXPECT_FALSE(own.intensity_features_dropped);
    EXPECT_TRUE(kept.intensity_out_of_model_range);
    EXPECT_FALSE(kept.intensity_features_dropped);
    EXPECT_TRUE(dropped.intensity_features_dropped);
    EXPECT_FALSE(reduced.intensity_out_of_model_range);  // no intensity feature to mismatch
    for (std::size_t i = 0; i < a.size(); ++i) {
      rough_own += a[i] == terraind::Terrain::Rough ? 1 : 0;
      rough_kept += k[i] == terraind::Terrain::Rough ? 1 : 0;
      rough_dropped += d[i] == terraind::Terrain::Rough ? 1 : 0;
      if (g[i] != terraind::Terrain::Unknown) {
        ++cells;
        same += d[i] == g[i] ? 1 : 0;
      }
    }
  }
  std::printf("Rough cells: own units %d, 0-255 kept %d, 0-255 dropped %d; dropped = the model without them in "
              "%ld of %ld cells\n", rough_own, rough_kept, rough_dropped, same, cells);
  EXPECT_LT(rough_kept, rough_own / 10);
  EXPECT_GT(rough_dropped, rough_own / 2);
  EXPECT_GE(static_cast<double>(same), 0.99 * static_cast<double>(cells));
}

// features.intensity_mismatch: rescale (the default): a scan in other units is multiplied by
// the model's training mean over its own mean. KITTI scans in the decoder's 0-255 units are
// then classified almost exactly as in their own units, where dropping the intensity features
// loses a third of the Rough cells; a model that does not know its training mean drops them.
TEST(TerrainIntensityRange, AScanInOtherUnitsIsRescaledToTheModelsTrainingMean) {
  const tt::Model full = terraind::config::load_model_file(t::source_dir() / "config/models/hdl64e-semantickitti.yaml");
  ASSERT_TRUE(std::isfinite(full.intensity_scan_mean));
  tt::Model unknown_mean = full;
  unknown_mean.intensity_scan_mean = std::numeric_limits<float>::quiet_NaN();
  long cells = 0, same_rescaled = 0, same_dropped = 0;
  for (const auto& kitti : sequence10_scans()) {
    tt::ScanStats own, rescaled, dropped, fallback;
    const auto a = labels_of("rescale", full, kitti, 1.0, own);
    const auto r = labels_of("rescale", full, kitti, 255.0, rescaled);
    const auto d = labels_of("drop", full, kitti, 255.0, dropped);
    const auto f = labels_of("rescale", unknown_mean, kitti, 255.0, fallback);
    EXPECT_FALSE(own.intensity_out_of_model_range);
    EXPECT_EQ(own.intensity_rescale, 1.0F);
    EXPECT_TRUE(rescaled.intensity_out_of_model_range);
    EXPECT_FALSE(rescaled.intensity_features_dropped);
    EXPECT_NEAR(rescaled.intensity_rescale, full.intensity_scan_mean / (255.0F * own.mean_intensity),
                1e-4F * rescaled.intensity_rescale);
    EXPECT_TRUE(dropped.intensity_features_dropped);
    EXPECT_EQ(dropped.intensity_rescale, 1.0F);
    EXPECT_TRUE(fallback.intensity_features_dropped);
    EXPECT_EQ(fallback.intensity_rescale, 1.0F);
    EXPECT_EQ(f, d);  // without a training mean, rescale is drop
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (a[i] == terraind::Terrain::Unknown) continue;
      ++cells;
      same_rescaled += r[i] == a[i] ? 1 : 0;
      same_dropped += d[i] == a[i] ? 1 : 0;
    }
  }
  // A sensor that reports no intensity (every return 0) has nothing to rescale: dropped.
  auto dark = sequence10_scans().front();
  for (auto& p : dark) p.intensity = 0.0F;
  tt::ScanStats none;
  (void)labels_of("rescale", full, dark, 1.0, none);
  EXPECT_TRUE(none.intensity_out_of_model_range);
  EXPECT_TRUE(none.intensity_features_dropped);
  EXPECT_EQ(none.intensity_rescale, 1.0F);
  // Nor one whose every return is a denormal 1e-40: its factor, 3e39, has no float (it made
  // every intensity feature infinite). Dropped, like the scan without intensities, and kept out
  // of the window: the next scan in the same units is rescaled by its own mean alone.
  auto faint = sequence10_scans().front();
  for (auto& p : faint) p.intensity = 1e-40F;
  auto cfg255 = terraind::config::load_file(t::source_dir() / "config/examples/hdl64e-kitti.yaml", {});
  cfg255.features.intensity_scale = 255.0;
  cfg255.features.intensity_rescale_scans = 10;
  tt::TerrainClassifier windowed(terraind::setup::classifier_config(cfg255), full);
  std::vector<std::uint8_t> faint_out(faint.size());
  const tt::ScanStats f = windowed.classify(faint, faint_out);
  EXPECT_TRUE(f.intensity_out_of_model_range);
  EXPECT_TRUE(f.intensity_features_dropped);
  EXPECT_EQ(f.intensity_rescale, 1.0F);
  EXPECT_EQ(f.intensity_rescale_scans, 0);
  for (int c = 0; c < windowed.config().geometry.num_cells(); ++c) {
    if (!windowed.has_features(c)) continue;
    for (const float v : windowed.all_features(c)) ASSERT_FALSE(std::isinf(v)) << c;
  }
  const auto bright = sequence10_scans().front();
  std::vector<std::uint8_t> bright_out(bright.size());
  const tt::ScanStats b = windowed.classify(bright, bright_out);
  EXPECT_EQ(b.intensity_rescale_scans, 1);
  EXPECT_NEAR(b.intensity_rescale, full.intensity_scan_mean / b.mean_intensity, 1e-6 * b.intensity_rescale);
  std::printf("cells as in the scan's own units: rescaled %ld, dropped %ld of %ld\n", same_rescaled, same_dropped, cells);
  // the scan's own mean is not the training mean (0.27-0.31 against 0.294): close, not equal
  EXPECT_GE(static_cast<double>(same_rescaled), 0.97 * static_cast<double>(cells));
  EXPECT_GT(cells - same_dropped, 3 * (cells - same_rescaled));
}

// A return whose intensity is NaN or infinite, negative or over 1e6 (a corrupt point of a scan
// file) is counted and left out, labelled Unknown: kept, it would make its cell's and its
// area's intensity sums, and the scan's mean intensity, NaN or infinite (or bend them), and
// the whole scan would lose its intensity features.
TEST(TerrainIntensityRange, ReturnsWithANonFiniteIntensityAreCountedAndLeftOut) {
  auto rellis = t::read_scan_points(t::data("rellis3d-00000/000104.bin"));
  const std::string rcfg = "config/examples/rellis-os1.yaml";
  auto cfg = terraind::config::load_file(t::source_dir() / rcfg, {});
  const tt::Model model = terraind::config::load_model_file(t::source_dir() / "config/models/os1-rellis.yaml");
  tt::TerrainClassifier c(terraind::setup::classifier_config(cfg), model);
  std::vector<std::uint8_t> before(rellis.size()), after(rellis.size());
  const tt::ScanStats clean = c.classify(rellis, before);
  const std::vector<terraind::Terrain> clean_grid = c.grid().labels;
  EXPECT_EQ(clean.bad_intensity, 0U);
  std::vector<std::size_t> corrupt;
  for (std::size_t i = 0; i < rellis.size(); i += 50) {
    auto& p = rellis[i];
    if (p.x_m == 0.0F && p.y_m == 0.0F && p.z_m == 0.0F) continue;  // no return
    const std::array<float, 4> bad{std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                                   -0.5F, 2e6F};
    p.intensity = bad[corrupt.size() % bad.size()];
    corrupt.push_back(i);
  }
  ASSERT_GT(corrupt.size(), 1000U);
  const tt::ScanStats st = c.classify(rellis, after);
  EXPECT_EQ(st.bad_intensity, corrupt.size());
  EXPECT_EQ(st.no_return, clean.no_return);
  EXPECT_TRUE(std::isfinite(st.mean_intensity));
  EXPECT_NEAR(st.mean_intensity, clean.mean_intensity, 0.05F * clean.mean_intensity);
  EXPECT_FALSE(st.intensity_out_of_model_range);
  for (std::size_t i : corrupt) ASSERT_EQ(after[i], static_cast<std::uint8_t>(terraind::Terrain::Unknown)) << i;
  // one return in fifty fewer: the grid hardly moves
  long same = 0;
  for (std::size_t i = 0; i < clean_grid.size(); ++i) same += clean_grid[i] == c.grid().labels[i] ? 1 : 0;
  EXPECT_GT(static_cast<double>(same) / static_cast<double>(clean_grid.size()), 0.95);
}

// features.intensity_rescale_scans: the factor is the model's training mean over the mean of
// all points of the last N rescaled scans. Units do not change from scan to scan, scenes do:
// over several scans the units are undone and a scene darker than the others stays darker,
// where each scan's own mean (N = 1) brings every scene to the training mean. Scans in the
// model's units are not rescaled and do not enter the window.
TEST(TerrainIntensityRange, TheRescaleFactorIsTakenOverTheLastRescaledScans) {
  const tt::Model model = terraind::config::load_model_file(t::source_dir() / "config/models/hdl64e-semantickitti.yaml");
  const double target = model.intensity_scan_mean;
  // three scenes: sequence 10 twice, then sequence 00
  std::vector<std::vector<terraind::Point>> scans = sequence10_scans();
  scans.push_back(t::read_scan_points(t::data("semantickitti/sequences/00/velodyne/000000.bin")));
  auto classifier = [&](int window, double scale = 255.0) {
    auto cfg = terraind::config::load_file(t::source_dir() / "config/examples/hdl64e-kitti.yaml", {});
    cfg.features.intensity_scale = scale;
    cfg.features.intensity_rescale_scans = window;
    return std::make_unique<tt::TerrainClassifier>(terraind::setup::classifier_config(cfg), model);
  };
  auto one = classifier(1), two = classifier(2);
  std::vector<std::uint8_t> out;
  std::vector<double> sum, points;  // each scan's intensity sum and binned points (0-255 units)
  for (std::size_t s = 0; s < scans.size(); ++s) {
    out.assign(scans[s].size(), 0);
    const tt::ScanStats a = one->classify(scans[s], out);
    const tt::ScanStats b = two->classify(scans[s], out);
    ASSERT_TRUE(a.intensity_out_of_model_range && b.intensity_out_of_model_range);
    ASSERT_EQ(a.in_grid, b.in_grid);
    sum.push_back(static_cast<double>(a.mean_intensity) * static_cast<double>(a.in_grid));
    points.push_back(static_cast<double>(a.in_grid));
    // N = 1: the scan's own mean
    EXPECT_EQ(a.intensity_rescale_scans, 1);
    EXPECT_NEAR(a.intensity_rescale, target / a.mean_intensity, 1e-5 * a.intensity_rescale);
    // N = 2: this scan and the one before it, weighted by their points
    const std::size_t from = s == 0 ? 0 : s - 1;
    double ws = 0.0, wp = 0.0;
    for (std::size_t k = from; k <= s; ++k) {
      ws += sum[k];
      wp += points[k];
    }
    EXPECT_EQ(b.intensity_rescale_scans, static_cast<int>(s - from + 1));
    EXPECT_NEAR(b.intensity_rescale, target * wp / ws, 1e-5 * b.intensity_rescale) << "scan " << s;
    if (s == 2) {
      // the two scenes differ in brightness; over both, the darker stays under the training
      // mean and the brighter over it, as in the sensor's own units
      const double before = sum[1] / points[1], now = sum[2] / points[2];
      ASSERT_GT(std::abs(now - before), 0.02 * before);
      const double lo = std::min(before, now) * b.intensity_rescale, hi = std::max(before, now) * b.intensity_rescale;
      EXPECT_LT(lo, target);
      EXPECT_GT(hi, target);
    }
  }
  // a scan in the model's units is not rescaled and leaves the window as it was
  const auto mixed = classifier(2, 1.0);
  auto wide = scans[0];
  for (auto& p : wide) p.intensity *= 255.0F;
  out.assign(wide.size(), 0);
  const float first = mixed->classify(wide, out).intensity_rescale;
  out.assign(scans[2].size(), 0);
  const tt::ScanStats own = mixed->classify(scans[2], out);
  EXPECT_FALSE(own.intensity_out_of_model_range);
  EXPECT_EQ(own.intensity_rescale, 1.0F);
  EXPECT_EQ(own.intensity_rescale_scans, 0);
  out.assign(wide.size(), 0);
  const tt::ScanStats again = mixed->classify(wide, out);
  EXPECT_EQ(again.intensity_rescale_scans, 2);
  EXPECT_NEAR(again.intensity_rescale, first, 1e-5F * first);  // the same scan twice
}

TEST(TerrainIntensityRange, RescaleScansIsValidated) {
  tt::ClassifierConfig k;
  k.intensity_rescale_scans = 0;
  const tt::Model model = terraind::config::load_model_file(t::source_dir() / "config/models/os1-rellis.yaml");
  EXPECT_THROW(tt::TerrainClassifier(k, model), std::invalid_argument);
  k.intensity_rescale_scans = tt::kMaxRescaleScans + 1;
  EXPECT_THROW(tt::TerrainClassifier(k, model), std::invalid_argument);
  for (const char* bad : {"0", "10001", "1.5", "many"}) {
    try {
      (void)terraind::config::load_string(std::string("features:\n  intensity_rescale_scans: ") + bad + "\n", "t.yaml", ".");
      FAIL() << "no error for intensity_rescale_scans " << bad;
    } catch (const terraind::config::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("features.intensity_rescale_scans"), std::string::npos) << e.what();
    }
  }
}
