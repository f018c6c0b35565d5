// Evaluation counting rules (thesis 4.6 and ../shared/tools/score_terrain.py) on hand-made
// cases, label maps and model files.
#include <gtest/gtest.h>

#include <algorithm>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "terraind/config/config.hpp"
#include "terraind/config/label_map.hpp"
#include "terraind/config/model_file.hpp"
#include "terraind/pipeline/mrf/random.hpp"
#include "terraind/pipeline/terrain/labels.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "test_data.hpp"

namespace {

using terraind::LabelGrid;
using terraind::Point;
using terraind::Terrain;
namespace tt = terraind::terrain;

// ids: 1 street, 2 rough, 3 obstacle, 4 obstacle (vegetation: not scored point-wise), 0 ignored
tt::LabelMap tiny_map() {
  tt::LabelMap m;
  std::fill(m.terrain.begin(), m.terrain.end(), static_cast<std::int8_t>(3));
  m.terrain[0] = tt::LabelMap::kIgnored;
  m.terrain[1] = 1;
  m.terrain[2] = 2;
  m.pointwise_ignored[4] = true;
  return m;
}

// 4x4 grid of 1 m cells centred on the sensor: cell (ix, iy) spans [ix - 2, ix - 1) in x.
Point at_cell(int ix, int iy, float z = -1.5F) {
  Point p;
  p.x_m = static_cast<float>(ix - 2) + 0.5F;
  p.y_m = static_cast<float>(iy - 2) + 0.5F;
  p.z_m = z;
  return p;
}

struct Case {
  std::vector<Point> pts;
  std::vector<std::uint16_t> cls;
  std::vector<std::uint8_t> out;
  void add(int ix, int iy, std::uint16_t c, std::uint8_t pred) {
    pts.push_back(at_cell(ix, iy));
    cls.push_back(c);
    out.push_back(pred);
  }
};

TEST(TerrainEval, ObstacleRuleAndMajority) {
  LabelGrid g(terraind::GridGeometry{1.0, 4});
  Case k;
  // cell (0,0): predicted Obstacle, 2 street + 1 obstacle point: TP Obstacle (any Obstacle point)
  g.at(0, 0) = Terrain::Obstacle;
  k.add(0, 0, 1, 1);
  k.add(0, 0, 1, 1);
  k.add(0, 0, 3, 3);
  // cell (1,0): predicted Street, 2 rough 1 street: FP Street, FN Rough
  g.at(1, 0) = Terrain::Street;
  k.add(1, 0, 2, 1);
  k.add(1, 0, 2, 1);
  k.add(1, 0, 1, 1);
  // cell (2,0): predicted Obstacle, only street points: FP Obstacle, FN Street
  g.at(2, 0) = Terrain::Obstacle;
  k.add(2, 0, 1, 1);
  // cell (3,0): predicted Unknown, obstacle majority: FN Obstacle, no FP
  k.add(3, 0, 3, 0);
  // cell (0,1): predicted Rough, tie street / rough -> truth Street (lower code): FP Rough, FN Street
  g.at(0, 1) = Terrain::Rough;
  k.add(0, 1, 1, 2);
  k.add(0, 1, 2, 2);
  // cell (1,1): only ignored points: not scored
  g.at(1, 1) = Terrain::Street;
  k.add(1, 1, 0, 1);
  // cell (2,1): predicted Street, street points: TP Street
  g.at(2, 1) = Terrain::Street;
  k.add(2, 1, 1, 1);
  tt::Evaluator ev;
  ev.add_frame(k.pts, k.cls, k.out, g, tiny_map());
  EXPECT_EQ(ev.cells_scored, 6);
  EXPECT_EQ(ev.cells_agree, 2);
  const auto& o = ev.cellwise[3];
  EXPECT_EQ(o.tp, 1);
  EXPECT_EQ(o.fp, 1);
  EXPECT_EQ(o.fn, 1);
  const auto& s = ev.cellwise[1];
  EXPECT_EQ(s.tp, 1);
  EXPECT_EQ(s.fp, 1);
  EXPECT_EQ(s.fn, 2);
  const auto& r = ev.cellwise[2];
  EXPECT_EQ(r.tp, 0);
  EXPECT_EQ(r.fp, 1);
  EXPECT_EQ(r.fn, 1);
  // TN: scored cells not counted for that label
  EXPECT_EQ(o.tn, 6 - 3);
  EXPECT_EQ(s.tn, 6 - 4);
  EXPECT_NEAR(s.fpr(), 1.0 / 3.0, 1e-12);
  // thesis point-wise: cell (0,0)'s street points count for nothing, its obstacle point is a TP;
  // (1,0): 2 rough points FP Street / FN Rough, street point TP; (2,0): FP Obstacle, FN Street;
  // (3,0): FN Obstacle; (0,1): street FP Rough + FN Street, rough TP; (2,1): TP Street
  EXPECT_EQ(ev.pointwise[3].tp, 1);
  EXPECT_EQ(ev.pointwise[3].fp, 1);
  EXPECT_EQ(ev.pointwise[3].fn, 1);
  EXPECT_EQ(ev.pointwise[1].tp, 2);
  EXPECT_EQ(ev.pointwise[1].fp, 2);
  EXPECT_EQ(ev.pointwise[1].fn, 2);
  EXPECT_EQ(ev.pointwise[2].tp, 1);
  EXPECT_EQ(ev.pointwise[2].fp, 1);
  EXPECT_EQ(ev.pointwise[2].fn, 2);
}

TEST(TerrainEval, PointwiseGroundVersusObstacle) {
  LabelGrid g(terraind::GridGeometry{1.0, 4});
  Case k;
  k.add(0, 0, 1, 1);  // ground as ground: TP
  k.add(0, 0, 2, 3);  // ground as obstacle: FN
  k.add(0, 0, 1, 0);  // ground as unknown: FN (unknown is not ground)
  k.add(0, 0, 3, 2);  // obstacle as ground: FP
  k.add(0, 0, 3, 3);  // obstacle as obstacle: TN
  k.add(0, 0, 4, 1);  // vegetation: not scored point-wise
  k.add(0, 0, 0, 1);  // ignored
  Point far = at_cell(0, 0);
  far.x_m = 25.0F;  // outside the 40x40 m square
  k.pts.push_back(far);
  k.cls.push_back(1);
  k.out.push_back(3);
  k.pts.push_back(Point{});  // no return: never scored
  k.cls.push_back(1);
  k.out.push_back(3);
  tt::Evaluator ev;
  ev.add_frame(k.pts, k.cls, k.out, g, tiny_map());
  EXPECT_EQ(ev.ground_pointwise.tp, 1);
  EXPECT_EQ(ev.ground_pointwise.fn, 2);
  EXPECT_EQ(ev.ground_pointwise.fp, 1);
  EXPECT_NEAR(ev.ground_pointwise.f1(), 2.0 * 0.5 * (1.0 / 3.0) / (0.5 + 1.0 / 3.0), 1e-12);
}

TEST(TerrainEval, CellsOutsideTheGridCountAsUnknown) {
  LabelGrid g(terraind::GridGeometry{1.0, 4});  // 4 m: a point at x = 10 m is outside
  Case k;
  Point p = at_cell(0, 0);
  p.x_m = 10.0F;
  k.pts.push_back(p);
  k.cls.push_back(1);
  k.out.push_back(0);
  tt::Evaluator ev;
  ev.add_frame(k.pts, k.cls, k.out, g, tiny_map());
  EXPECT_EQ(ev.cells_scored, 1);
  EXPECT_EQ(ev.cellwise[1].fn, 1);
  EXPECT_EQ(ev.cellwise[1].fp + ev.cellwise[2].fp + ev.cellwise[3].fp, 0);
}

TEST(TerrainLabelMap, ShippedMapsMatchTheScorersSets) {
  const auto k = terraind::config::load_label_map(terraind::test::source_dir() / "config/labels/semantickitti.yaml");
  for (int id : {40, 44, 48, 49, 60}) EXPECT_EQ(k.of(static_cast<std::uint16_t>(id)), 1) << id;
  EXPECT_EQ(k.of(72), 2);
  for (int id : {0, 1}) EXPECT_EQ(k.of(static_cast<std::uint16_t>(id)), tt::LabelMap::kIgnored);
  for (int id : {10, 50, 70, 71, 80, 252, 259, 999}) EXPECT_EQ(k.of(static_cast<std::uint16_t>(id)), 3) << id;
  EXPECT_TRUE(k.pointwise_ignored[70]);
  EXPECT_FALSE(k.pointwise_ignored[71]);
  const auto r = terraind::config::load_label_map(terraind::test::source_dir() / "config/labels/rellis3d.yaml");
  for (int id : {10, 23}) EXPECT_EQ(r.of(static_cast<std::uint16_t>(id)), 1);
  for (int id : {1, 3, 6, 31, 33}) EXPECT_EQ(r.of(static_cast<std::uint16_t>(id)), 2);
  for (int id : {4, 5, 8, 9, 12, 15, 17, 18, 19, 27, 34}) EXPECT_EQ(r.of(static_cast<std::uint16_t>(id)), 3);
  EXPECT_EQ(r.of(0), tt::LabelMap::kIgnored);
  EXPECT_TRUE(r.pointwise_ignored[19]);
}

TEST(TerrainLabelMap, ErrorsNameKeyAndLine) {
  try {
    terraind::config::load_label_map_string("name: x\nstreet: [1, 2]\nrough: [2]\n", "m.yaml");
    FAIL() << "an id under two labels must be rejected";
  } catch (const terraind::config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("m.yaml:3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'rough'"), std::string::npos) << e.what();
  }
  try {
    terraind::config::load_label_map_string("name: x\nstreets: [1]\n", "m.yaml");
    FAIL();
  } catch (const terraind::config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown key 'streets'"), std::string::npos) << e.what();
  }
  // A map without one of the three label lists would score that label as never present.
  try {
    terraind::config::load_label_map_string("name: x\nrough: [72]\nobstacle: [50]\n", "m.yaml");
    FAIL() << "a label map without street must be rejected";
  } catch (const terraind::config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("key 'street': missing"), std::string::npos) << e.what();
  }
  // A class list given twice: the second would be dropped unseen.
  try {
    terraind::config::load_label_map_string("street: [40]\nrough: [72]\nobstacle: [50]\nstreet: [72]\n", "m.yaml");
    FAIL() << "a key given twice must be rejected";
  } catch (const terraind::config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("m.yaml:4: key 'street' given twice"), std::string::npos) << e.what();
  }
  // Empty lists are allowed, and ignore may be left out.
  const auto ok = terraind::config::load_label_map_string("street: []\nrough: [72]\nobstacle: [50]\n", "m.yaml");
  EXPECT_EQ(ok.terrain[72], 2);
}

TEST(TerrainModelFile, RoundTripAndValidation) {
  tt::Model m;
  m.num_features = 3;
  m.features = {tt::Feature::Roughness, tt::Feature::HeightDifference, tt::Feature::AreaIntensity};
  m.gaussians.num_features = 3;
  for (int l = 1; l <= 3; ++l) {
    for (int k = 0; k < 3; ++k) {
      m.gaussians.mean[static_cast<std::size_t>(l)][static_cast<std::size_t>(k)] = 0.1F * static_cast<float>(l) - 0.37F * static_cast<float>(k);
      m.gaussians.stddev[static_cast<std::size_t>(l)][static_cast<std::size_t>(k)] = 0.123456789F * static_cast<float>(l + k);
    }
  }
  terraind::config::ModelInfo info;
  info.scans = 7;
  info.cells = {0, 10, 20, 30};
  const std::string y = terraind::config::model_to_yaml(m, info);
  terraind::config::ModelInfo back_info;
  const tt::Model back = terraind::config::load_model_string(y, "model.yaml", &back_info);
  EXPECT_EQ(back.num_features, 3);
  EXPECT_EQ(back.features[2], tt::Feature::AreaIntensity);
  EXPECT_EQ(back.gaussians.mean, m.gaussians.mean);
  EXPECT_EQ(back.gaussians.stddev, m.gaussians.stddev);
  EXPECT_EQ(back.gaussians.unmeasured, m.gaussians.unmeasured);  // none written, none read
  EXPECT_EQ(y.find("    unmeasured:"), std::string::npos);
  m.gaussians.unmeasured[1] = {0.25F, 0.0F, 0.123456789F};
  m.gaussians.unmeasured[3] = {0.5F, 0.5F, 0.0F};
  const std::string with_rates = terraind::config::model_to_yaml(m, info);
  EXPECT_EQ(terraind::config::load_model_string(with_rates, "model.yaml").gaussians.unmeasured,
            m.gaussians.unmeasured);
  const std::string bad_rates =
      "features: [roughness]\nlabels:\n  street: {mean: [0], stddev: [1], unmeasured: [1.0]}\n";
  try {
    terraind::config::load_model_string(bad_rates, "rates.yaml");
    FAIL();
  } catch (const terraind::config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("labels.street.unmeasured"), std::string::npos) << e.what();
  }
  // A label block left out: its keys are missing from the file, not from an override.
  const std::string no_rough =
      "features: [roughness]\nlabels:\n  street: {mean: [0], stddev: [1]}\n  obstacle: {mean: [1], stddev: [1]}\n";
  try {
    terraind::config::load_model_string(no_rough, "norough.yaml");
    FAIL();
  } catch (const terraind::config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("labels.rough"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find("(--set)"), std::string::npos) << e.what();
  }
  EXPECT_EQ(back_info.cells[3], 30);
  EXPECT_EQ(back_info.scans, 7);
  // The training scans' mean intensity: absent (NaN) unless known, then written and read back.
  EXPECT_TRUE(std::isnan(back.intensity_scan_mean));
  EXPECT_EQ(y.find("intensity_scan_mean"), std::string::npos);
  m.intensity_scan_mean = 0.293789178F;
  EXPECT_EQ(terraind::config::load_model_string(terraind::config::model_to_yaml(m, info), "model.yaml")
                .intensity_scan_mean,
            m.intensity_scan_mean);
  try {
    terraind::config::load_model_string(y + "intensity_scan_mean: -1\n", "mean.yaml");
    FAIL();
  } catch (const terraind::config::ConfigError& e) {
    const auto line = std::count(y.begin(), y.end(), '\n') + 1;
    EXPECT_NE(std::string(e.what()).find("mean.yaml:" + std::to_string(line)), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("intensity_scan_mean"), std::string::npos) << e.what();
  }
  try {
    terraind::config::load_model_string(
        "features: [roughness]\nlabels:\n  street: {mean: [0], stddev: [0]}\n", "bad.yaml");
    FAIL();
  } catch (const terraind::config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.yaml:3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("labels.street.stddev"), std::string::npos) << e.what();
  }
  EXPECT_THROW(terraind::config::load_model_string("features: [colour]\n", "bad.yaml"),
               terraind::config::ConfigError);
}

TEST(TerrainModelFile, MixturesRoundTripAndBadOnesAreRefused) {
  tt::Model m;
  m.num_features = 2;
  m.gaussians.num_features = 2;
  for (std::size_t l = 1; l <= 3; ++l) m.gaussians.stddev[l] = {1.0F, 1.0F};
  m.gaussians.components[2] = 3;
  for (std::size_t c = 0; c < 3; ++c) {
    auto& mc = m.gaussians.mixture[2][c];
    mc.weight = c == 0 ? 0.5F : 0.25F;
    mc.mean = {0.3F * static_cast<float>(c), -1.0F / 3.0F};
    mc.stddev = {0.123456789F + static_cast<float>(c), 2.0F};
  }
  const std::string y = terraind::config::model_to_yaml(m, {});
  const tt::Model back = terraind::config::load_model_string(y, "model.yaml");
  EXPECT_EQ(back.gaussians.components, m.gaussians.components);
  for (std::size_t c = 0; c < 3; ++c) {
    EXPECT_EQ(back.gaussians.mixture[2][c].weight, m.gaussians.mixture[2][c].weight);
    EXPECT_EQ(back.gaussians.mixture[2][c].mean, m.gaussians.mixture[2][c].mean);
    EXPECT_EQ(back.gaussians.mixture[2][c].stddev, m.gaussians.mixture[2][c].stddev);
  }
  const std::string head =
      "features: [roughness]\nlabels:\n  street: {mean: [0], stddev: [1]}\n  obstacle: {mean: [0], stddev: [1]}\n"
      "  rough:\n    mean: [0]\n    stddev: [1]\n    mixture:\n";
  auto error_of = [](const std::string& yaml) {
    try {
      terraind::config::load_model_string(yaml, "mix.yaml");
    } catch (const terraind::config::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of(head + "      - {weight: 0.5, mean: [0], stddev: [1]}\n      - {weight: 0.4, mean: [1], stddev: [1]}\n")
                .find("weights sum to"), std::string::npos);
  EXPECT_NE(error_of(head + "      - {weight: 1.0, mean: [0], stddev: [1]}\n").find("expected 2 to"),
            std::string::npos);
  EXPECT_NE(error_of(head + "      - {weight: 0.5, mean: [0], stddev: [0]}\n      - {weight: 0.5, mean: [1], stddev: [1]}\n")
                .find("labels.rough.mixture[0].stddev"), std::string::npos);
  EXPECT_NE(error_of(head + "      - {weight: 0.5, mean: [0, 1], stddev: [1]}\n      - {weight: 0.5, mean: [1], stddev: [1]}\n")
                .find("one value per feature"), std::string::npos);
  EXPECT_NE(error_of(head + "      - {weight: 0.5, mean: [0], stddev: [1], colour: 1}\n      - {weight: 0.5, mean: [1], stddev: [1]}\n")
                .find("unknown key 'labels.rough.mixture[0].colour'"), std::string::npos);
}

// Samples of two well-apart diagonal Gaussians (weights 0.3 / 0.7), a third of them missing
// their second feature: EM finds both components, and the missing values do not bias them.
TEST(TerrainTraining, MixtureFitRecoversTwoClusters) {
  std::vector<float> samples;
  std::uint64_t state = 99;
  auto normal = [&state]() {  // Box-Muller on SplitMix64 draws
    const double u1 = (static_cast<double>(terraind::mrf::mix64(++state) >> 11) + 0.5) * 0x1.0p-53;
    const double u2 = (static_cast<double>(terraind::mrf::mix64(++state) >> 11) + 0.5) * 0x1.0p-53;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
  };
  const int n = 6000;
  for (int i = 0; i < n; ++i) {
    const bool first = i % 10 < 3;
    samples.push_back(static_cast<float>(first ? -2.0 + 0.5 * normal() : 3.0 + 1.0 * normal()));
    const float second = static_cast<float>(first ? 10.0 + 0.2 * normal() : -4.0 + 2.0 * normal());
    samples.push_back(i % 3 == 0 ? std::numeric_limits<float>::quiet_NaN() : second);
  }
  const auto fit = tt::fit_mixture(samples, 2, 2, 1e-3F);
  const int a = fit[0].mean[0] < fit[1].mean[0] ? 0 : 1;
  const auto& lo = fit[static_cast<std::size_t>(a)];
  const auto& hi = fit[static_cast<std::size_t>(1 - a)];
  EXPECT_NEAR(lo.weight, 0.3F, 0.02F);
  EXPECT_NEAR(hi.weight, 0.7F, 0.02F);
  EXPECT_NEAR(lo.mean[0], -2.0F, 0.05F);
  EXPECT_NEAR(lo.stddev[0], 0.5F, 0.05F);
  EXPECT_NEAR(lo.mean[1], 10.0F, 0.05F);
  EXPECT_NEAR(lo.stddev[1], 0.2F, 0.03F);
  EXPECT_NEAR(hi.mean[0], 3.0F, 0.1F);
  EXPECT_NEAR(hi.stddev[0], 1.0F, 0.05F);
  EXPECT_NEAR(hi.mean[1], -4.0F, 0.15F);
  EXPECT_NEAR(hi.stddev[1], 2.0F, 0.1F);
  EXPECT_THROW(tt::fit_mixture(std::span<const float>(samples.data(), 6), 2, 2, 1e-3F), std::invalid_argument);
}

TEST(TerrainModelFile, ShippedModelsLoad) {
  for (const char* f : {"config/models/hdl64e-semantickitti.yaml", "config/models/os1-rellis.yaml",
                        "config/models/hdl32e-semantickitti-thinned.yaml",
                        "config/models/vlp16-semantickitti-thinned.yaml",
                        "config/models/hdl64e-semantickitti-geometry.yaml"}) {
    const tt::Model m = terraind::config::load_model_file(terraind::test::source_dir() / f);
    EXPECT_GE(m.num_features, 2) << f;
    // Obstacle cells are higher than street cells in every shipped model
    EXPECT_GT(m.gaussians.mean[3][1], m.gaussians.mean[1][1]) << f;
    // A model with an intensity feature knows its training scans' mean intensity, which lies
    // among its labels' intensity means (features.intensity_mismatch: rescale).
    const bool uses_intensity = std::any_of(m.features.begin(), m.features.begin() + m.num_features,
                                            [](tt::Feature x) { return tt::TerrainClassifier::is_intensity_feature(x); });
    EXPECT_EQ(std::isfinite(m.intensity_scan_mean), uses_intensity) << f;
  }
}

// Every example configuration names the model its features were trained for: the model's
// features are the configuration's `features.set`, in order. Where a model uses the scan-line
// roughness, its Street cells are smoother along the lasers than its Rough ones (Street's
// mean well below Rough's): roads and paving against grass and gravel.
TEST(TerrainModelFile, ExampleConfigurationsMatchTheirModels) {
  const auto dir = terraind::test::source_dir() / "config" / "examples";
  int with_scan_lines = 0;
  for (const char* f : {"hdl64e-kitti.yaml", "hdl32e.yaml", "rellis-os1.yaml", "loopback.yaml", "vlp16.yaml"}) {
    const terraind::config::Config c = terraind::config::load_file(dir / f);
    const tt::Model m = terraind::config::load_model_file(c.model.path);
    ASSERT_EQ(static_cast<std::size_t>(m.num_features), c.features.set.size()) << f;
    for (int k = 0; k < m.num_features; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      EXPECT_EQ(tt::feature_name(m.features[kk]), c.features.set[kk]) << f << " feature " << k;
      if (m.features[kk] == tt::Feature::ScanlineRoughness) {
        ++with_scan_lines;
        EXPECT_LT(m.gaussians.mean[1][kk], m.gaussians.mean[2][kk] - 0.5) << f;
      }
    }
  }
  // the HDL-64E, RELLIS-3D, both HDL-32E and the VLP-16 configurations
  EXPECT_EQ(with_scan_lines, 5);
}

}  // namespace
