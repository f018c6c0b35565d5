// Per-cell features (thesis 4.3.2) on hand-built cells, the ground surface and the MRF's
// single-obstacle rule.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <tuple>
#include <utility>
#include <vector>

#include "terraind/pipeline/terrain/classifier.hpp"
#include "terraind/pipeline/terrain/labels.hpp"
#include "terrain_test_util.hpp"

namespace {

using terraind::Point;
using terraind::Terrain;
namespace tt = terraind::terrain;
using terraind::test::add_point;

constexpr double kCell = 0.5;
constexpr int kCells = 21;  // 10.5 m; cell (10, 10) holds the sensor at its centre

double centre(int i) { return (i - kCells / 2) * kCell; }  // cell centre coordinate

// Points on a regular n x n lattice inside cell (ix, iy), z from `height(dx, dy)`.
void fill_cell(std::vector<Point>& pts, int ix, int iy, int n, auto height, float intensity = 0.3F) {
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) {
      const double dx = (a + 0.5) / n * kCell - kCell / 2;
      const double dy = (b + 0.5) / n * kCell - kCell / 2;
      Point p;
      p.x_m = static_cast<float>(centre(ix) + dx);
      p.y_m = static_cast<float>(centre(iy) + dy);
      p.z_m = static_cast<float>(height(dx, dy));
      p.intensity = intensity;
      pts.push_back(p);
    }
  }
}

tt::ClassifierConfig small_config() {
  tt::ClassifierConfig c;
  c.geometry = terraind::GridGeometry{kCell, kCells};
  c.min_points = 1;
  c.shape_min_points = 3;
  c.ground_radius_m = 2.0;
  c.sampler = "basic";
  c.threads = 1;
  return c;
}

// A model over all feature kinds, plausible street / rough / obstacle Gaussians.
tt::Model full_model() {
  tt::Model m;
  m.num_features = 2;
  m.features = {tt::Feature::Roughness, tt::Feature::HeightDifference};
  m.gaussians.num_features = 2;
  m.gaussians.mean[1] = {-6.0F, -3.5F};
  m.gaussians.stddev[1] = {0.6F, 0.5F};
  m.gaussians.mean[2] = {-5.0F, -2.6F};
  m.gaussians.stddev[2] = {0.9F, 0.8F};
  m.gaussians.mean[3] = {-2.0F, -0.2F};
  m.gaussians.stddev[3] = {1.4F, 1.2F};
  return m;
}

float feature(const tt::TerrainClassifier& c, int ix, int iy, tt::Feature f) {
  return c.all_features(iy * kCells + ix)[static_cast<std::size_t>(f)];
}

// Rough ground (log roughness about -2) against Street (-3) and Obstacle (0).
tt::Model roughness_model() {
  return terraind::test::one_feature_model(tt::Feature::Roughness, -3.0F, 1.0F, -2.0F, 0.3F, 0.0F,
                                           0.5F);
}

// Cells (2..18, 2..18) of flat ground 1.7 m below the sensor, 36 points each.
std::vector<Point> flat_road() {
  std::vector<Point> pts;
  for (int ix = 2; ix <= 18; ++ix) {
    for (int iy = 2; iy <= 18; ++iy) fill_cell(pts, ix, iy, 6, [](double, double) { return -1.7; });
  }
  return pts;
}

TEST(TerrainFeatures, FlatCellHasNoRoughnessNorHeightDifference) {
  std::vector<Point> pts;
  fill_cell(pts, 12, 10, 5, [](double, double) { return -1.7; });
  tt::TerrainClassifier c(small_config(), full_model());
  c.compute_features(pts);
  const int cell = 10 * kCells + 12;
  ASSERT_TRUE(c.has_features(cell));
  EXPECT_EQ(c.cell_count(cell), 25);
  EXPECT_NEAR(feature(c, 12, 10, tt::Feature::Roughness), std::log(0.001F), 1e-3);
  EXPECT_NEAR(feature(c, 12, 10, tt::Feature::HeightDifference), std::log(0.02F), 1e-3);
  EXPECT_NEAR(feature(c, 12, 10, tt::Feature::Intensity), 0.3F, 1e-6);
}

TEST(TerrainFeatures, TiltedPlaneIsSmoothButHasHeightDifference) {
  std::vector<Point> pts;
  // 20 % slope along x: height difference 0.2 * (0.4 m between the outer lattice points)
  fill_cell(pts, 12, 10, 5, [](double dx, double) { return -1.7 + 0.2 * dx; });
  tt::TerrainClassifier c(small_config(), full_model());
  c.compute_features(pts);
  // the plane takes the slope (up to the small ridge on the slopes): well under a millimetre
  EXPECT_LT(std::exp(feature(c, 12, 10, tt::Feature::Roughness)) - 0.001F, 5e-4F);
  EXPECT_NEAR(std::exp(feature(c, 12, 10, tt::Feature::HeightDifference)) - 0.02F, 0.08F, 1e-4);
}

TEST(TerrainFeatures, RoughnessIsMeanAbsoluteDeviationFromThePlane) {
  std::vector<Point> pts;
  // a checkerboard of +-3 cm around a plane: every point deviates 3 cm from the fitted plane
  fill_cell(pts, 12, 10, 4, [](double dx, double dy) {
    const int a = static_cast<int>(std::floor((dx + 0.25) / 0.125));
    const int b = static_cast<int>(std::floor((dy + 0.25) / 0.125));
    return -1.7 + 0.1 * dy + (((a + b) % 2 == 0) ? 0.03 : -0.03);
  });
  tt::TerrainClassifier c(small_config(), full_model());
  c.compute_features(pts);
  EXPECT_NEAR(std::exp(feature(c, 12, 10, tt::Feature::Roughness)) - 0.001F, 0.03F, 2e-3);
}

TEST(TerrainFeatures, FewerThanMinPointsHasNoFeatures) {
  std::vector<Point> pts;
  fill_cell(pts, 12, 10, 1, [](double, double) { return -1.7; });  // one point
  auto cfg = small_config();
  cfg.min_points = 2;
  tt::TerrainClassifier c(cfg, full_model());
  c.compute_features(pts);
  EXPECT_EQ(c.cell_count(10 * kCells + 12), 1);
  EXPECT_FALSE(c.has_features(10 * kCells + 12));
}

TEST(TerrainFeatures, SparseCellKeepsHeightFeaturesButNotShape) {
  std::vector<Point> pts;
  fill_cell(pts, 12, 10, 1, [](double, double) { return -1.7; });
  auto cfg = small_config();
  cfg.shape_min_points = 5;
  tt::TerrainClassifier c(cfg, full_model());
  c.compute_features(pts);
  const int cell = 10 * kCells + 12;
  ASSERT_TRUE(c.has_features(cell));
  EXPECT_FALSE(c.feature_measured(cell, tt::Feature::Roughness));
  EXPECT_FALSE(c.feature_measured(cell, tt::Feature::HeightDifference));
  EXPECT_TRUE(c.feature_measured(cell, tt::Feature::TopHeight));
  // the imputed value tells the labels apart least: between the street and obstacle means
  EXPECT_GT(c.neutral_value(1), -3.5F);
  EXPECT_LT(c.neutral_value(1), -0.2F);

  // In the MRF problem the unmeasured shape features take the neutral value by default, or
  // are left out (NaN: marginalised) with marginalise_unmeasured.
  std::vector<std::uint8_t> labels(pts.size());
  cfg.marginalise_unmeasured = true;
  tt::TerrainClassifier marginal(cfg, full_model());
  marginal.classify(pts, labels);
  ASSERT_EQ(marginal.problem().state[static_cast<std::size_t>(cell)], terraind::mrf::CellState::Data);
  const float* f = marginal.problem().features.data() + cell * 2;
  EXPECT_TRUE(std::isnan(f[0]));
  EXPECT_TRUE(std::isnan(f[1]));
  cfg.marginalise_unmeasured = false;
  tt::TerrainClassifier imputed(cfg, full_model());
  imputed.classify(pts, labels);
  const float* g = imputed.problem().features.data() + cell * 2;
  EXPECT_EQ(g[0], imputed.neutral_value(0));
  EXPECT_EQ(g[1], imputed.neutral_value(1));
}

// Training records, per label and feature, the share of its cells that do not measure the
// feature (FeatureModel::unmeasured): here 2 of the 5 Street cells are sparse (no shape), no
// Rough cell is; with the rates, a sparse cell's missing shape is evidence for Street.
TEST(TerrainFeatures, TrainingCountsTheCellsWithoutAFeature) {
  std::vector<Point> pts;
  std::vector<std::uint16_t> classes;
  auto cell = [&](int ix, int iy, int n, double z, std::uint16_t cls) {
    fill_cell(pts, ix, iy, n, [z](double, double) { return z; });
    classes.resize(pts.size(), cls);
  };
  for (int ix = 2; ix <= 4; ++ix) cell(ix, 3, 3, -1.7, 1);  // Street, 9 points each
  for (int ix = 5; ix <= 6; ++ix) cell(ix, 3, 1, -1.7, 1);  // Street, 1 point: no shape
  for (int ix = 2; ix <= 6; ++ix) cell(ix, 15, 3, -1.6 + 0.01 * ix, 2);  // Rough
  for (int ix = 2; ix <= 4; ++ix) cell(ix, 17, 3, -0.5 - 0.1 * ix, 3);   // Obstacle
  tt::LabelMap map;
  map.terrain[1] = 1;
  map.terrain[2] = 2;
  map.terrain[3] = 3;
  tt::TerrainClassifier c(small_config(), full_model());
  c.compute_features(pts);
  tt::Trainer trainer(full_model(), 0.0);
  trainer.add_scan(c, classes, map);
  const tt::Model m = trainer.finish(0.01F);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_FLOAT_EQ(m.gaussians.unmeasured[1][k], 2.0F / 5.0F) << k;
    EXPECT_EQ(m.gaussians.unmeasured[2][k], 0.0F) << k;
    EXPECT_EQ(m.gaussians.unmeasured[3][k], 0.0F) << k;
  }
  EXPECT_EQ(trainer.cells(terraind::Terrain::Street), 5);
  // Mixtures of 4 need 8 cells a label: the 3 Obstacle cells are named, with the key.
  tt::Trainer mixtures(full_model(), 0.0, 4);
  mixtures.add_scan(c, classes, map);
  try {
    (void)mixtures.finish(0.01F);
    ADD_FAILURE() << "4 components fitted to 5 cells";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("street has 5 training cells; features.train_components 4 needs at least 8"),
              std::string::npos) << e.what();
  }
  // A label the map gives no cell at all is named too.
  map.terrain[3] = 2;
  tt::Trainer none(full_model(), 0.0);
  none.add_scan(c, classes, map);
  try {
    (void)none.finish(0.01F);
    ADD_FAILURE() << "a model without Obstacle cells";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("obstacle has 0 training cells"), std::string::npos) << e.what();
  }
}

// Marginalised, a scan without scan lines (here a lattice, no laser order: stride 0) lacks
// the scan-line features for a reason of the scan: their unmeasured-rate terms are dropped
// for it, while the shape features keep theirs.
TEST(TerrainFeatures, AScanWithoutScanLinesDropsTheirUnmeasuredRates) {
  std::vector<Point> pts;
  for (int ix = 8; ix <= 12; ++ix) fill_cell(pts, ix, 12, 3, [](double, double) { return -1.7; });
  tt::Model m = full_model();
  m.num_features = 3;
  m.gaussians.num_features = 3;
  m.features[2] = tt::Feature::ScanlineRoughness;
  for (std::size_t l = 1; l <= 3; ++l) {
    m.gaussians.mean[l][2] = -5.0F + static_cast<float>(l);
    m.gaussians.stddev[l][2] = 1.0F;
    m.gaussians.unmeasured[l] = {0.1F * static_cast<float>(l), 0.1F * static_cast<float>(l), 0.2F};
  }
  auto cfg = small_config();
  cfg.marginalise_unmeasured = true;
  tt::TerrainClassifier c(cfg, m);
  std::vector<std::uint8_t> labels(pts.size());
  c.classify(pts, labels);
  ASSERT_EQ(c.scanline_stride(), 0);
  for (std::size_t l = 1; l <= 3; ++l) {
    EXPECT_EQ(c.problem().model.unmeasured[l][0], m.gaussians.unmeasured[l][0]) << l;
    EXPECT_EQ(c.problem().model.unmeasured[l][2], 0.0F) << l;
  }
  cfg.marginalise_unmeasured = false;  // neutral values: no rate terms at all
  tt::TerrainClassifier imputed(cfg, m);
  imputed.classify(pts, labels);
  for (std::size_t l = 1; l <= 3; ++l) EXPECT_EQ(imputed.problem().model.unmeasured[l][0], 0.0F) << l;
}

TEST(TerrainFeatures, CellsSeenOnlyHighAboveTheGroundStandOut) {
  std::vector<Point> pts;
  for (int ix = 5; ix <= 15; ++ix) {
    for (int iy = 5; iy <= 15; ++iy) {
      if (ix == 12 && iy == 10) continue;
      fill_cell(pts, ix, iy, 3, [](double, double) { return -1.7; });
    }
  }
  // a tree crown seen at 3 m above the ground, no ground points under it
  fill_cell(pts, 12, 10, 3, [](double, double) { return 1.3; });
  tt::TerrainClassifier c(small_config(), full_model());
  c.compute_features(pts);
  EXPECT_NEAR(std::exp(feature(c, 12, 10, tt::Feature::GroundHeight)) - 0.05F, 3.0F, 1e-3);
  EXPECT_NEAR(std::exp(feature(c, 11, 10, tt::Feature::GroundHeight)) - 0.05F, 0.0F, 1e-3);
  EXPECT_NEAR(std::exp(feature(c, 12, 10, tt::Feature::HeightDifference)) - 0.02F, 0.0F, 1e-4);
}

TEST(TerrainFeatures, GridIsLevelledWithTheMountingPitch) {
  // A flat floor seen by a sensor pitched 10 degrees down: in the sensor frame the floor
  // rises with x. Levelled, the cell must be flat again.
  const double pitch = 10.0 * std::numbers::pi / 180.0;
  std::vector<Point> pts;
  for (int a = 0; a < 5; ++a) {
    for (int b = 0; b < 5; ++b) {
      // level-frame point (x, y, -1.7) expressed in the sensor frame: R^T * p
      const double x = centre(12) - 0.2 + 0.1 * a, y = centre(10) - 0.2 + 0.1 * b, z = -1.7;
      Point p;
      p.x_m = static_cast<float>(std::cos(pitch) * x - std::sin(pitch) * z);
      p.y_m = static_cast<float>(y);
      p.z_m = static_cast<float>(std::sin(pitch) * x + std::cos(pitch) * z);
      pts.push_back(p);
    }
  }
  auto cfg = small_config();
  cfg.mount_pitch_deg = 10.0;
  tt::TerrainClassifier c(cfg, full_model());
  c.compute_features(pts);
  ASSERT_EQ(c.cell_count(10 * kCells + 12), 25);
  EXPECT_LT(std::exp(feature(c, 12, 10, tt::Feature::HeightDifference)) - 0.02F, 1e-3F);
  auto unlevelled = small_config();
  tt::TerrainClassifier u(unlevelled, full_model());
  u.compute_features(pts);
  float hd_max = 0.0F;
  for (int cell = 0; cell < kCells * kCells; ++cell) {
    if (u.cell_count(cell) >= 3) hd_max = std::max(hd_max, u.all_features(cell)[1]);
  }
  EXPECT_GT(std::exp(hd_max) - 0.02F, 0.03F);
}

TEST(TerrainFeatures, NoReturnPointsAreSkipped) {
  std::vector<Point> pts(3);  // (0, 0, 0): no return
  pts[1].x_m = NAN;
  tt::TerrainClassifier c(small_config(), full_model());
  std::vector<std::uint8_t> out(pts.size(), 9);
  const auto& st = c.classify(pts, out);
  EXPECT_EQ(st.no_return, 3U);
  EXPECT_EQ(st.in_grid, 0U);
  for (auto v : out) EXPECT_EQ(v, 0);
}

// A finite return farther out than any lidar measures (a corrupt scan file, a wild
// calibration) is counted and left out, labelled Unknown: 1e10 m or 3e38 m out, its cell
// coordinate has no int (cast, INT_MIN on x86 passed the upper bound and indexed before the
// cell arrays: a segmentation fault), and 1e38 m below a cell of the road, its height sums
// overflow to infinity. Within kMaxReturnRangeM a return outside the grid is simply outside it.
TEST(TerrainFeatures, ReturnsBeyondAnyLidarsRangeAreCountedAndLeftOut) {
  std::vector<Point> pts = flat_road();
  const std::size_t road = pts.size();
  auto add = [&](float x, float y, float z) {
    Point p;
    p.x_m = x;
    p.y_m = y;
    p.z_m = z;
    p.intensity = 0.3F;
    pts.push_back(p);
  };
  for (const float far : {1e10F, 3e38F, -3e38F, 4.0e9F, 2.2e9F, 1000.5F}) {
    add(far, 0.0F, -1.7F);
    add(0.0F, far, -1.7F);
    add(far, far, -1.7F);
    add(static_cast<float>(centre(12)), static_cast<float>(centre(9)), -far);  // under a road cell
  }
  const std::size_t beyond = pts.size() - road;
  add(999.0F, 0.0F, -1.7F);  // far, but a lidar's range: outside the grid, not counted
  add(0.0F, -640.0F, -1.7F);
  tt::TerrainClassifier c(small_config(), full_model());
  std::vector<std::uint8_t> out(pts.size(), 9);
  const auto& st = c.classify(pts, out);
  EXPECT_EQ(st.no_return, 0U);
  EXPECT_EQ(st.beyond_range, beyond);
  EXPECT_EQ(st.in_grid, road);
  for (std::size_t i = road; i < pts.size(); ++i) EXPECT_EQ(out[i], 0) << i;
  // the road is classified as without the far returns, its features finite
  tt::TerrainClassifier clean(small_config(), full_model());
  std::vector<Point> road_only(pts.begin(), pts.begin() + static_cast<std::ptrdiff_t>(road));
  std::vector<std::uint8_t> clean_out(road);
  EXPECT_EQ(clean.classify(road_only, clean_out).beyond_range, 0U);
  EXPECT_EQ(clean.grid().labels, c.grid().labels);
  EXPECT_TRUE(std::isfinite(feature(c, 12, 9, tt::Feature::HeightDifference)));
  EXPECT_FLOAT_EQ(feature(c, 12, 9, tt::Feature::HeightDifference), feature(clean, 12, 9, tt::Feature::HeightDifference));
  // levelled with a pitch and a roll, a far x becomes a far z too: still left out
  tt::ClassifierConfig pitched = small_config();
  pitched.mount_pitch_deg = 3.0;
  pitched.mount_roll_deg = -2.0;
  tt::TerrainClassifier p(pitched, full_model());
  const auto& sp = p.classify(pts, out);
  EXPECT_EQ(sp.in_grid, road);
  EXPECT_EQ(sp.beyond_range, beyond);
}

// A street plane with one pole cell in the middle: the pole cell must stay Obstacle after the
// annealing although all 8 neighbours are Street (thesis 4.4.1: single trees, poles).
TEST(TerrainMrf, SingleObstacleCellSurvivesAmongStreet) {
  for (const char* sampler : {"basic", "production"}) {
    std::vector<Point> pts;
    for (int ix = 2; ix <= 18; ++ix) {
      for (int iy = 2; iy <= 18; ++iy) fill_cell(pts, ix, iy, 4, [](double, double) { return -1.7; });
    }
    // the pole: a thin vertical line of points up to 2 m in cell (13, 9)
    for (int k = 0; k < 20; ++k) {
      Point p;
      p.x_m = static_cast<float>(centre(13) + 0.05);
      p.y_m = static_cast<float>(centre(9) - 0.05);
      p.z_m = static_cast<float>(-1.6 + 0.1 * k);
      pts.push_back(p);
    }
    auto cfg = small_config();
    cfg.sampler = sampler;
    cfg.beta = 0.8F;  // the thesis' weights
    cfg.alpha = 0.4F;
    cfg.fill_radius_m = 0.6;  // 1.2 cells: the grid corner (0, 20) is 2.8 cells from data
    tt::TerrainClassifier c(cfg, full_model());
    std::vector<std::uint8_t> out(pts.size());
    c.classify(pts, out);
    EXPECT_EQ(c.grid().at(13, 9), Terrain::Obstacle) << sampler;
    int street = 0;
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        if (dx != 0 || dy != 0) street += c.grid().at(13 + dx, 9 + dy) == Terrain::Street ? 1 : 0;
      }
    }
    EXPECT_EQ(street, 8) << sampler;
    // per-point rule: the pole cell's ground points take the area's ground label, the pole
    // points stay Obstacle
    const std::size_t pole0 = pts.size() - 20;
    EXPECT_EQ(out[pole0 + 15], static_cast<std::uint8_t>(Terrain::Obstacle));
    int ground_in_pole_cell = 0;
    for (std::size_t i = 0; i < pole0; ++i) {
      if (c.point_cells()[i] == 9 * kCells + 13) {
        EXPECT_EQ(out[i], static_cast<std::uint8_t>(Terrain::Street));
        ++ground_in_pole_cell;
      }
    }
    EXPECT_EQ(ground_in_pole_cell, 16);
    // far from any data the grid stays Unknown (fill radius)
    EXPECT_EQ(c.grid().at(0, 20), Terrain::Unknown) << sampler;
  }
}

// Street cells carry a trunk-like return 0.6 m and a grass-like return 0.2 m above their
// ground; the roughness-only model keeps the cell Street (the single high return moves the
// cell's mean deviation little).
TEST(TerrainMrf, HighPointsOfGroundCellsAreObstaclePoints) {
  std::vector<Point> pts = flat_road();
  const std::size_t high = pts.size();
  for (double z : {-1.1, -1.5}) add_point(pts, centre(12) + 0.02, centre(8) + 0.02, z);
  const tt::Model m = roughness_model();
  for (double thr : {0.0, 0.3}) {
    auto cfg = small_config();
    cfg.point_ground_m = 0.15;
    cfg.point_obstacle_m = thr;
    tt::TerrainClassifier c(cfg, m);
    std::vector<std::uint8_t> out(pts.size());
    c.classify(pts, out);
    ASSERT_EQ(c.grid().at(12, 8), Terrain::Street) << thr;
    const auto street = static_cast<std::uint8_t>(Terrain::Street);
    const auto obstacle = static_cast<std::uint8_t>(Terrain::Obstacle);
    EXPECT_EQ(out[high], thr > 0.0 ? obstacle : street) << thr;  // 0.6 m above the ground
    EXPECT_EQ(out[high + 1], street) << thr;                     // 0.2 m: below the threshold
    EXPECT_EQ(out[0], street) << thr;
  }
}

// A Street cell holding two returns 0.8 m above its ground becomes Obstacle by the cell rule
// (it takes one with the default features.cell_obstacle_min_points 1; test_terrain_blind_zone.cpp
// shows a lone return left out with 2);
// a cell whose highest return is 0.3 m up stays Street; the first cell's ground returns keep
// the area's ground label (per-point rule).
TEST(TerrainMrf, CellWithAPointHighAboveItsGroundIsObstacle) {
  std::vector<Point> pts = flat_road();
  const std::size_t high = pts.size();
  for (const auto& [ix, iy, z] : {std::tuple{12, 8, -0.9}, std::tuple{12, 8, -0.85}, std::tuple{6, 6, -1.4}}) {
    add_point(pts, centre(ix) + 0.02, centre(iy) + 0.02, z);
  }
  const tt::Model m = roughness_model();
  for (double lim : {0.0, 0.6}) {
    auto cfg = small_config();
    cfg.point_ground_m = 0.15;
    cfg.cell_obstacle_m = lim;
    tt::TerrainClassifier c(cfg, m);
    std::vector<std::uint8_t> out(pts.size());
    c.classify(pts, out);
    EXPECT_EQ(c.grid().at(12, 8), lim > 0.0 ? Terrain::Obstacle : Terrain::Street) << lim;
    EXPECT_EQ(c.grid().at(6, 6), Terrain::Street) << lim;
    EXPECT_EQ(c.grid().at(11, 8), Terrain::Street) << lim;
    EXPECT_EQ(out[high], static_cast<std::uint8_t>(lim > 0.0 ? Terrain::Obstacle : Terrain::Street)) << lim;
    EXPECT_EQ(out[high + 1], out[high]) << lim;
    for (std::size_t i = 0; i < high; ++i) {
      if (c.point_cells()[i] == 8 * kCells + 12) {
        EXPECT_EQ(out[i], static_cast<std::uint8_t>(Terrain::Street));
      }
    }
  }
}

}  // namespace

// LocalRelief: the cell's lowest point above the lowest point within ground_radius_m (2 m
// here). A verge 0.2 m above the road stands out by 0.2 m; the road beside a pit 0.8 m deep
// stands 0.8 m above it; a road cell 3.5 m from the pit, beyond the radius, not at all.
TEST(TerrainFeatures, LocalReliefIsTheHeightAboveTheLowestPointNearby) {
  std::vector<Point> pts;
  for (int ix = 4; ix <= 16; ++ix) {
    for (int iy = 4; iy <= 16; ++iy) {
      const double z = (ix == 12 && iy == 10) ? -1.5 : (ix == 5 && iy == 5) ? -2.5 : -1.7;
      // the verge has a kerb: its points 0.2 m apart, the lowest is what counts
      const double top = (ix == 12 && iy == 10) ? -1.3 : z;
      fill_cell(pts, ix, iy, 3, [z, top](double dx, double) { return dx < 0.0 ? z : top; });
    }
  }
  tt::TerrainClassifier c(small_config(), full_model());
  c.compute_features(pts);
  auto relief = [&](int ix, int iy) { return std::exp(feature(c, ix, iy, tt::Feature::LocalRelief)) - 0.05F; };
  EXPECT_NEAR(relief(12, 10), 0.2F, 1e-4);  // the verge
  EXPECT_NEAR(relief(14, 10), 0.0F, 1e-4);  // road, nothing lower nearby
  EXPECT_NEAR(relief(6, 6), 0.8F, 1e-4);    // road beside the pit
  EXPECT_NEAR(relief(12, 5), 0.0F, 1e-4);   // road 3.5 m from the pit
  EXPECT_NEAR(relief(5, 5), 0.0F, 1e-4);    // the pit itself
}
