// Scan-line roughness (ring stride found per scan), per-label energy offsets and the
// canopy-floor condition of the ground-level rule (docs/terrain.md) on hand-built scans.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "terraind/config/config.hpp"
#include "terraind/pipeline/mrf/energy.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "terrain_test_util.hpp"

namespace {

using terraind::Point;
using terraind::Terrain;
namespace tt = terraind::terrain;

constexpr double kCell = 0.5;
constexpr int kCells = 21;  // 10.5 m; cell (10, 10) holds the sensor at its centre

double centre(int i) { return (i - kCells / 2) * kCell; }
int cell_of(double x) { return static_cast<int>(std::floor(x / kCell + kCells / 2.0)); }

tt::ClassifierConfig small_config() {
  tt::ClassifierConfig c;
  c.geometry = terraind::GridGeometry{kCell, kCells};
  c.shape_min_points = 3;
  c.ground_radius_m = 2.0;
  c.sampler = "basic";
  c.threads = 1;
  return c;
}

// Equal standard deviations for the three labels.
tt::Model one_feature_model(tt::Feature f, float street, float rough, float obstacle, float sd) {
  return terraind::test::one_feature_model(f, street, sd, rough, sd, obstacle, sd);
}

// Eight "rings": lines along x at y = -1.5 .. 2.0 m, 2 cm between returns, x 2.0 .. 4.5 m.
// Returns with x < 3.25 lie flat at -1.7 m; beyond, they ripple +-1 cm along the line (grass).
// Ring-major order (ring after ring), as in KITTI's files.
std::vector<Point> rings() {
  std::vector<Point> pts;
  for (int r = 0; r < 8; ++r) {
    const double y = -1.5 + 0.5 * r + 0.1;
    for (int k = 0; k <= 125; ++k) {
      const double x = 2.0 + 0.02 * k;
      Point p;
      p.x_m = static_cast<float>(x);
      p.y_m = static_cast<float>(y);
      p.z_m = static_cast<float>(x < 3.25 ? -1.7 : -1.7 + ((k % 2 == 0) ? 0.01 : -0.01));
      p.intensity = 0.3F;
      pts.push_back(p);
    }
  }
  return pts;
}

float scanline(const tt::TerrainClassifier& c, int ix, int iy) {
  return std::exp(c.all_features(iy * kCells + ix)[static_cast<std::size_t>(tt::Feature::ScanlineRoughness)]) - 0.0005F;
}

TEST(TerrainScanline, SecondDifferenceAlongEachRingWhateverThePointOrder) {
  const auto ring_major = rings();
  // column-major (as the Ouster scans of RELLIS-3D): the 8 rings interleaved, padded to 16
  // entries per column with no-return points
  std::vector<Point> column_major;
  for (int k = 0; k <= 125; ++k) {
    for (int r = 0; r < 16; ++r) {
      column_major.push_back(r < 8 ? ring_major[static_cast<std::size_t>(r * 126 + k)] : Point{});
    }
  }
  const int flat_x = cell_of(2.6), ripple_x = cell_of(4.0), iy = cell_of(0.1);
  for (const std::vector<Point>* pts : {&ring_major, static_cast<const std::vector<Point>*>(&column_major)}) {
    tt::TerrainClassifier c(small_config(), one_feature_model(tt::Feature::ScanlineRoughness, -7, -4, -3, 1));
    c.compute_features(*pts);
    EXPECT_EQ(c.scanline_stride(), pts == &ring_major ? 1 : 16);
    ASSERT_TRUE(c.feature_measured(iy * kCells + ripple_x, tt::Feature::ScanlineRoughness));
    EXPECT_NEAR(scanline(c, ripple_x, iy), 0.02F, 1e-4F);  // |0.01 - (-0.01)|
    EXPECT_NEAR(scanline(c, flat_x, iy), 0.0F, 1e-5F);
    // the area version averages the 5x5 cells around
    const float area = std::exp(c.all_features(iy * kCells + ripple_x)[static_cast<std::size_t>(tt::Feature::AreaScanline)]);
    EXPECT_GT(area - 0.0005F, 0.01F);
  }
  // as decoded from packets: a column per firing, each point naming its laser, every 7th
  // return missing (no return), so no stride holds; the lasers give the scan lines
  std::vector<Point> decoded;
  for (int k = 0; k <= 125; ++k) {
    for (int r = 0; r < 8; ++r) {
      Point p = ring_major[static_cast<std::size_t>(r * 126 + k)];
      p.laser = static_cast<std::uint8_t>(r);
      if ((k * 8 + r) % 7 != 3) decoded.push_back(p);
    }
  }
  {
    tt::TerrainClassifier c(small_config(), one_feature_model(tt::Feature::ScanlineRoughness, -7, -4, -3, 1));
    c.compute_features(decoded);
    EXPECT_EQ(c.scanline_stride(), 0);
    EXPECT_TRUE(c.scanlines_by_laser());
    ASSERT_TRUE(c.feature_measured(iy * kCells + ripple_x, tt::Feature::ScanlineRoughness));
    EXPECT_NEAR(scanline(c, flat_x, iy), 0.0F, 1e-5F);
    // a missing return halves the ripple's second difference at its neighbours
    EXPECT_GT(scanline(c, ripple_x, iy), 0.012F);
    EXPECT_LT(scanline(c, ripple_x, iy), 0.0201F);
  }
  // shuffled: no stride gives neighbouring returns, the feature is not measured
  auto shuffled = ring_major;
  std::mt19937 rng(7);
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  tt::TerrainClassifier c(small_config(), one_feature_model(tt::Feature::ScanlineRoughness, -7, -4, -3, 1));
  c.compute_features(shuffled);
  EXPECT_EQ(c.scanline_stride(), 0);
  EXPECT_FALSE(c.feature_measured(iy * kCells + ripple_x, tt::Feature::ScanlineRoughness));
  EXPECT_TRUE(c.feature_measured(iy * kCells + ripple_x, tt::Feature::TopHeight));
}

// A 16-laser sensor 1.7 m above level ground (elevations -24 .. -9 deg, 0.25 deg azimuth
// steps), a wall 4.6 m ahead for |y| < 1.5 m. Rings stored in `ring_order` (ring-major), each
// from the back, turning counter-clockwise (or clockwise).
std::vector<Point> wall_scan(const std::vector<int>& ring_order, bool clockwise = false) {
  std::vector<Point> pts;
  for (const int r : ring_order) {
    const double el = (-24.0 + r) * M_PI / 180.0;
    for (int k = 0; k < 1440; ++k) {
      const double az = (clockwise ? M_PI - 1e-6 : -M_PI) + (clockwise ? -1 : 1) * k * 0.25 * M_PI / 180.0;
      double d = 1.7 / std::tan(-el);  // horizontal range to the ground
      double z = -1.7;
      const double wall = std::cos(az) > 0.0 ? 4.6 / std::cos(az) : 1e9;
      if (wall < d && std::abs(4.6 * std::tan(az)) < 1.5) {
        d = wall;
        z = d * std::tan(el);
      }
      Point p;
      p.x_m = static_cast<float>(d * std::cos(az));
      p.y_m = static_cast<float>(d * std::sin(az));
      p.z_m = static_cast<float>(z);
      p.intensity = 0.3F;
      pts.push_back(p);
    }
  }
  return pts;
}

TEST(TerrainRingSlope, LevelGroundIsFlatAWallIsVerticalWhateverThePointOrder) {
  std::vector<int> in_order(16), interleaved;
  for (int r = 0; r < 16; ++r) in_order[static_cast<std::size_t>(r)] = r;
  for (int r = 0; r < 8; ++r) {  // the HDL-32E's firing order interleaves low and high lasers
    interleaved.push_back(r);
    interleaved.push_back(r + 8);
  }
  const auto ring_major = wall_scan(in_order);
  std::vector<Point> column_major;  // as RELLIS-3D's Ouster scans: a column per azimuth
  for (int k = 0; k < 1440; ++k) {
    for (const int r : interleaved) column_major.push_back(ring_major[static_cast<std::size_t>(r * 1440 + k)]);
  }
  const int wall = cell_of(4.6) + kCells * cell_of(0.1);
  const int ground = cell_of(-4.0) + kCells * cell_of(0.1);
  const int side = cell_of(0.1) + kCells * cell_of(4.0);
  auto slope = [](const tt::TerrainClassifier& c, int cell) {
    return c.all_features(cell)[static_cast<std::size_t>(tt::Feature::RingSlope)];
  };
  for (const auto& pts : {ring_major, wall_scan(interleaved), wall_scan(in_order, true), column_major}) {
    tt::TerrainClassifier c(small_config(), one_feature_model(tt::Feature::RingSlope, 0, 0.5, 1, 1));
    c.compute_features(pts);
    ASSERT_NE(c.scanline_stride(), 0);
    EXPECT_EQ(c.ring_count(), 16);
    ASSERT_TRUE(c.feature_measured(wall, tt::Feature::RingSlope));
    ASSERT_TRUE(c.feature_measured(ground, tt::Feature::RingSlope));
    EXPECT_GT(slope(c, wall), 0.8F);  // 1: straight up; a ground ring at its foot lowers it
    EXPECT_NEAR(slope(c, ground), 0.0F, 1e-3F);
    EXPECT_NEAR(slope(c, side), 0.0F, 1e-3F);
  }
  // as decoded from packets: firing after firing, each point naming its laser and azimuth,
  // every 7th return missing
  std::vector<Point> decoded;
  for (int k = 0; k < 1440; ++k) {
    for (const int r : interleaved) {
      Point p = ring_major[static_cast<std::size_t>(r * 1440 + k)];
      p.laser = static_cast<std::uint8_t>(r);
      p.azimuth_cdeg = static_cast<std::uint16_t>((k * 25 + 18000) % 36000);  // from the back, as above
      if ((k * 16 + r) % 7 != 3) decoded.push_back(p);
    }
  }
  {
    tt::TerrainClassifier c(small_config(), one_feature_model(tt::Feature::RingSlope, 0, 0.5, 1, 1));
    c.compute_features(decoded);
    ASSERT_TRUE(c.scanlines_by_laser());
    EXPECT_EQ(c.ring_count(), 16);
    EXPECT_GT(slope(c, wall), 0.8F);
    EXPECT_NEAR(slope(c, ground), 0.0F, 1e-3F);
    EXPECT_NEAR(slope(c, side), 0.0F, 1e-3F);
  }
  // shuffled: no point order, no rings, not measured
  auto shuffled = ring_major;
  std::mt19937 rng(3);
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  tt::TerrainClassifier c(small_config(), one_feature_model(tt::Feature::RingSlope, 0, 0.5, 1, 1));
  c.compute_features(shuffled);
  EXPECT_EQ(c.scanline_stride(), 0);
  EXPECT_FALSE(c.feature_measured(wall, tt::Feature::RingSlope));
}

// A ripple along the rings reads Rough, a flat run Street, with a scan-line-only model; a
// Street offset of 10 (label_bias) turns the flat run Rough too, a Rough offset turns the
// ripple Street.
TEST(TerrainScanline, LabelBiasShiftsTheDecision) {
  const auto pts = rings();
  const tt::Model m = one_feature_model(tt::Feature::ScanlineRoughness, std::log(0.0005F), std::log(0.0205F), 2.0F, 1.0F);
  const int flat_x = cell_of(2.6), ripple_x = cell_of(4.0), iy = cell_of(0.1);
  struct Case {
    std::array<float, 3> bias;
    Terrain flat, ripple;
  };
  for (const Case& k : {Case{{0, 0, 0}, Terrain::Street, Terrain::Rough}, Case{{10, 0, 0}, Terrain::Rough, Terrain::Rough},
                        Case{{0, 10, 0}, Terrain::Street, Terrain::Street}}) {
    auto cfg = small_config();
    cfg.label_bias = k.bias;
    tt::TerrainClassifier c(cfg, m);
    std::vector<std::uint8_t> out(pts.size());
    c.classify(pts, out);
    EXPECT_EQ(c.grid().at(flat_x, iy), k.flat) << k.bias[0] << " " << k.bias[1];
    EXPECT_EQ(c.grid().at(ripple_x, iy), k.ripple) << k.bias[0] << " " << k.bias[1];
  }
}

void fill(std::vector<Point>& pts, int ix, int iy, double z) {
  for (int a = 0; a < 4; ++a) {
    for (int b = 0; b < 4; ++b) {
      Point p;
      p.x_m = static_cast<float>(centre(ix) - 0.18 + 0.12 * a);
      p.y_m = static_cast<float>(centre(iy) - 0.18 + 0.12 * b);
      p.z_m = static_cast<float>(z);
      pts.push_back(p);
    }
  }
}

// A wood (cells 4..9 x 4..16: floor returns and a canopy 2 m up in every cell) beside an open
// road. With point_ground_neighbours 3 the floor returns inside the wood stay Obstacle (the
// canopy's class, as RELLIS-3D labels them); at the wood's edge and with the condition off
// they take the area's ground label.
TEST(TerrainCanopyFloor, GroundLevelRuleNeedsOpenGroundAround) {
  std::vector<Point> pts;
  std::vector<int> cell;
  for (int ix = 2; ix <= 18; ++ix) {
    for (int iy = 2; iy <= 18; ++iy) {
      const bool wood = ix >= 4 && ix <= 9 && iy >= 4 && iy <= 16;
      fill(pts, ix, iy, -1.7);
      if (wood) fill(pts, ix, iy, 0.3);
    }
  }
  const auto m = one_feature_model(tt::Feature::HeightDifference, std::log(0.02F), std::log(0.05F), std::log(2.02F), 0.5F);
  const int inside = cell_of(centre(6)) + kCells * cell_of(centre(10));
  const int edge = cell_of(centre(9)) + kCells * cell_of(centre(10));
  for (int nb : {0, 3}) {
    auto cfg = small_config();
    cfg.point_ground_m = 0.15;
    cfg.point_ground_neighbours = nb;
    tt::TerrainClassifier c(cfg, m);
    std::vector<std::uint8_t> out(pts.size());
    c.classify(pts, out);
    ASSERT_EQ(c.grid().labels[static_cast<std::size_t>(inside)], Terrain::Obstacle);
    ASSERT_EQ(c.grid().labels[static_cast<std::size_t>(edge)], Terrain::Obstacle);
    int floor_inside = 0, floor_edge = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (pts[i].z_m > -1.0F) {
        EXPECT_EQ(out[i], static_cast<std::uint8_t>(Terrain::Obstacle));  // the canopy
        continue;
      }
      const int pc = c.point_cells()[i];
      if (pc == inside) {
        ++floor_inside;
        EXPECT_EQ(out[i], static_cast<std::uint8_t>(nb > 0 ? Terrain::Obstacle : Terrain::Street)) << nb;
      } else if (pc == edge) {
        ++floor_edge;
        EXPECT_EQ(out[i], static_cast<std::uint8_t>(Terrain::Street)) << nb;  // road on 3 sides
      }
    }
    EXPECT_EQ(floor_inside, 16);
    EXPECT_EQ(floor_edge, 16);
  }
}

// A wall (cells x 12, y 4..16: returns up to 1.5 m) on a flat road; the cells beside it hold
// one return 0.4 m up (the wall's foot spilling over), a cell two away one too. With
// edge_obstacle_m 0.3 the cells beside the wall become Obstacle, the cell two away does not
// (the rule looks at the labels after the sampler and the cell rule, it does not creep).
TEST(TerrainEdgeCells, CellsBesideAnObstacleHoldingAHighPointAreObstacle) {
  // the scene as described, then turned a quarter (the wall along x at row 12): the cells beside
  // it find their Obstacle neighbour in the row above or below, not in their own row
  for (const bool turned : {false, true}) {
    auto cx = [&](int a, int b) { return centre(turned ? b : a); };
    auto cy = [&](int a, int b) { return centre(turned ? a : b); };
    std::vector<Point> pts;
    for (int ix = 2; ix <= 18; ++ix) {
      for (int iy = 2; iy <= 18; ++iy) fill(pts, ix, iy, -1.7);
    }
    for (int iy = 4; iy <= 16; ++iy) {
      for (int k = 0; k < 16; ++k) {
        Point p;
        p.x_m = static_cast<float>(cx(12, iy));
        p.y_m = static_cast<float>(cy(12, iy));
        p.z_m = static_cast<float>(-1.6 + 0.1 * k);
        pts.push_back(p);
      }
    }
    for (int ix : {11, 13, 15}) {
      Point p;
      p.x_m = static_cast<float>(cx(ix, 10) + (turned ? 0.0 : 0.1));
      p.y_m = static_cast<float>(cy(ix, 10) + (turned ? 0.1 : 0.0));
      p.z_m = -1.3F;
      pts.push_back(p);
    }
    // roughness only (as TerrainMrf.HighPointsOfGroundCellsAreObstaclePoints): one high
    // return among 16 ground returns moves a cell's mean deviation from its plane little
    tt::Model m = one_feature_model(tt::Feature::Roughness, -3.0F, -2.0F, 0.0F, 1.0F);
    m.gaussians.stddev[2] = {0.3F};
    m.gaussians.stddev[3] = {0.5F};
    auto label = [&](const tt::TerrainClassifier& c, int a, int b) {
      return turned ? c.grid().at(b, a) : c.grid().at(a, b);
    };
    for (double lim : {0.0, 0.3}) {
      auto cfg = small_config();
      cfg.edge_obstacle_m = lim;
      cfg.cell_obstacle_m = 1.0;  // the wall (1.5 m) by the cell rule, the spilled returns (0.4 m) not
      tt::TerrainClassifier c(cfg, m);
      std::vector<std::uint8_t> out(pts.size());
      c.classify(pts, out);
      ASSERT_EQ(label(c, 12, 10), Terrain::Obstacle) << turned;
      EXPECT_EQ(label(c, 11, 10), lim > 0.0 ? Terrain::Obstacle : Terrain::Street) << lim << turned;
      EXPECT_EQ(label(c, 13, 10), lim > 0.0 ? Terrain::Obstacle : Terrain::Street) << lim << turned;
      EXPECT_EQ(label(c, 15, 10), Terrain::Street) << lim << turned;  // not beside an Obstacle cell
      EXPECT_EQ(label(c, 11, 8), Terrain::Street) << lim << turned;   // beside the wall, but flat
    }
  }
}

// The offset enters both ways the samplers compute the feature term: written plainly (Basic,
// mrf::feature_energy) and through the precomputed constants (Feature, Multicore, Production).
TEST(TerrainScanline, LabelBiasIsTheSameInEveryEnergyPath) {
  terraind::mrf::Problem p;
  p.width = 1;
  p.height = 1;
  p.alpha = 0.4F;
  p.model = one_feature_model(tt::Feature::Roughness, -3.0F, -2.0F, 0.0F, 0.7F).gaussians;
  p.model.bias = {0.0F, 0.45F, -0.2F, 1.5F};
  p.state = {terraind::mrf::CellState::Data};
  p.features = {-2.4F};
  const auto c = terraind::mrf::unary_coefficients(p);
  for (int li = 0; li < 3; ++li) {
    const Terrain l = terraind::mrf::kSampledLabels[static_cast<std::size_t>(li)];
    const double plain = p.alpha * terraind::mrf::feature_energy(p, 0, l);
    EXPECT_NEAR(terraind::mrf::unary_energy(c, p.features.data(), li), plain, 1e-5) << li;
    auto q = p;
    q.model.bias = {};
    EXPECT_NEAR(plain - p.alpha * terraind::mrf::feature_energy(q, 0, l),
                p.alpha * p.model.bias[static_cast<std::size_t>(l)], 1e-5) << li;
  }
}

TEST(TerrainConfig, LabelBiasAndNeighbourKeysAreValidated) {
  const auto ok = terraind::config::load_string(
      "mrf:\n  label_bias: [0.45, 0, -0.5]\nfeatures:\n  point_ground_neighbours: 3\n"
      "  set: [scanline_roughness, area_scanline, area_top]\n  edge_obstacle_m: 0.3\n"
      "  flat_ground_m: 0.05\n",
      "t.yaml", ".");
  EXPECT_DOUBLE_EQ(ok.mrf.label_bias[0], 0.45);
  EXPECT_DOUBLE_EQ(ok.mrf.label_bias[2], -0.5);
  EXPECT_EQ(ok.features.point_ground_neighbours, 3);
  EXPECT_DOUBLE_EQ(ok.features.edge_obstacle_m, 0.3);
  EXPECT_DOUBLE_EQ(ok.features.flat_ground_m, 0.05);
  auto error = [](const std::string& yaml) {
    try {
      (void)terraind::config::load_string(yaml, "t.yaml", ".");
    } catch (const terraind::config::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("<no error>");
  };
  EXPECT_NE(error("mrf:\n  label_bias: [1, 2]\n").find("expected 3 numbers"), std::string::npos);
  EXPECT_NE(error("features:\n  point_ground_neighbours: 9\n").find("features.point_ground_neighbours"),
            std::string::npos);
  EXPECT_NE(error("features:\n  flat_ground_m: -1\n").find("features.flat_ground_m"), std::string::npos);
  EXPECT_NE(error("features:\n  set: [scanline]\n").find("unknown feature 'scanline'"), std::string::npos);
}

}  // namespace

namespace {

float top_above_ground(const tt::TerrainClassifier& c, int ix, int iy) {
  return std::exp(c.all_features(iy * kCells + ix)[static_cast<std::size_t>(tt::Feature::TopHeight)]) - 0.05F;
}

// A flat road (x cells 2..10, z -1.7 m) and a verge rising 0.15 m per 0.5 m cell beyond it
// (cells 11..18: 30 %, low vegetation or a guardrail seen from the road): each step is under
// ground_step_m, so the plain growth climbs the verge and every verge cell's ground is its own
// lowest point (its top 0 m above it). With ground_rise_m 0.2 at slope 0.1 the ground stops
// 0.2 m up and the verge's top reads 0.6 m above the ground there (the cell rule's height);
// a road climbing 8 % (under the slope) is followed all the way.
TEST(TerrainGroundRise, GrownGroundDoesNotClimbAVergeButFollowsAGrade) {
  std::vector<Point> verge, grade;
  for (int ix = 2; ix <= 18; ++ix) {
    for (int iy = 2; iy <= 18; ++iy) {
      fill(verge, ix, iy, ix <= 10 ? -1.7 : -1.7 + 0.15 * (ix - 10));
      fill(grade, ix, iy, -1.7 + 0.04 * (ix - 2));
    }
  }
  const auto m = one_feature_model(tt::Feature::TopHeight, std::log(0.05F), std::log(0.1F), std::log(1.0F), 0.5F);
  const int iy = 10, high = 16;
  auto cfg = small_config();
  cfg.ground_step_m = 0.2;
  {
    tt::TerrainClassifier c(cfg, m);
    c.compute_features(verge);
    EXPECT_LT(top_above_ground(c, high, iy), 0.05F);  // the ground sits on the verge
  }
  cfg.ground_rise_m = 0.2;
  cfg.ground_rise_slope = 0.1;
  {
    tt::TerrainClassifier c(cfg, m);
    c.compute_features(verge);
    EXPECT_GT(top_above_ground(c, high, iy), 0.55F);
    EXPECT_LT(top_above_ground(c, 6, iy), 0.05F);   // the road keeps its own ground
    EXPECT_LT(top_above_ground(c, 11, iy), 0.05F);  // the verge's foot is still reached
  }
  {
    tt::TerrainClassifier c(cfg, m);
    c.compute_features(grade);
    for (int ix = 2; ix <= 18; ++ix) EXPECT_LT(top_above_ground(c, ix, iy), 0.05F) << ix;
  }
}

// A flat road (intensity 0.3: Street to the model) with a Rough patch (0.6) on it; three cells
// read 1.2, Obstacle to their features: A on the road and B in the Rough patch, both flat at
// road level, and C, which also holds a return 0.3 m up. With flat_ground_m 0.05 the flat ones
// are ground and take their neighbours' label (A Street, B Rough); C stays Obstacle. Off, all
// three are Obstacle.
TEST(TerrainFlatCells, FlatObstacleCellsAtGroundLevelAreGround) {
  auto add_cell = [](std::vector<Point>& pts, int ix, int iy, float intensity) {
    const std::size_t first = pts.size();
    fill(pts, ix, iy, -1.7);
    for (std::size_t i = first; i < pts.size(); ++i) pts[i].intensity = intensity;
  };
  constexpr int ax = 5, ay = 10, bx = 15, by = 10, cx = 10, cy = 15;
  std::vector<Point> pts;
  for (int ix = 2; ix <= 18; ++ix) {
    for (int iy = 2; iy <= 18; ++iy) {
      const bool rough = ix >= 13 && ix <= 17 && iy >= 8 && iy <= 12;
      const bool odd = (ix == ax && iy == ay) || (ix == bx && iy == by) || (ix == cx && iy == cy);
      add_cell(pts, ix, iy, odd ? 1.2F : (rough ? 0.6F : 0.3F));
    }
  }
  Point high;
  high.x_m = static_cast<float>(centre(cx));
  high.y_m = static_cast<float>(centre(cy));
  high.z_m = -1.4F;
  high.intensity = 1.2F;
  pts.push_back(high);
  const auto m = one_feature_model(tt::Feature::Intensity, 0.3F, 0.6F, 0.9F, 0.05F);
  for (const double lim : {0.0, 0.05}) {
    auto cfg = small_config();
    cfg.flat_ground_m = lim;
    tt::TerrainClassifier c(cfg, m);
    std::vector<std::uint8_t> out(pts.size());
    c.classify(pts, out);
    ASSERT_EQ(c.grid().at(ax + 1, ay), Terrain::Street);
    ASSERT_EQ(c.grid().at(bx + 1, by), Terrain::Rough);
    EXPECT_EQ(c.grid().at(ax, ay), lim > 0.0 ? Terrain::Street : Terrain::Obstacle) << lim;
    EXPECT_EQ(c.grid().at(bx, by), lim > 0.0 ? Terrain::Rough : Terrain::Obstacle) << lim;
    EXPECT_EQ(c.grid().at(cx, cy), Terrain::Obstacle) << lim;
  }
}

}  // namespace

// The neighbourhood term weighs a neighbour by its distance (issue: "neighbour weight by
// distance"): beta for the 4 axis neighbours, beta / sqrt(2) for the 4 diagonal ones, alpha
// on the feature term (eq. 4.5), as configured.
TEST(TerrainMrf, TheProblemWeighsDiagonalNeighboursByTheirDistance) {
  auto cfg = small_config();
  cfg.beta = 0.8F;
  cfg.alpha = 0.4F;
  tt::TerrainClassifier c(cfg, one_feature_model(tt::Feature::Roughness, -3.0F, -2.0F, 0.0F, 1.0F));
  EXPECT_FLOAT_EQ(c.problem().beta, 0.8F);
  EXPECT_FLOAT_EQ(c.problem().beta_diag, 0.8F / std::sqrt(2.0F));
  EXPECT_FLOAT_EQ(c.problem().alpha, 0.4F);
}

// Per-point output: in an Obstacle cell (a car on a road climbing 6 cm per 0.5 m cell) the
// points at the ground the grid grew there (the cell's own lowest points on the grade) take
// the area's ground label, the car's points stay Obstacle. The lowest point within
// ground_radius_m lies 4 cells down the grade, 0.24 m lower: measured from it, the road under
// the car would read as obstacle.
TEST(TerrainPointLabels, GroundLevelIsTheGroundGrownUnderTheCellNotTheLowestPointNearby) {
  std::vector<Point> pts;
  auto road_z = [](int ix) { return -1.7 + 0.06 * (ix - 2); };
  for (int ix = 2; ix <= 18; ++ix) {
    for (int iy = 2; iy <= 18; ++iy) fill(pts, ix, iy, road_z(ix));
  }
  const int car_x = 12, car_y = 10;
  const std::size_t car_first = pts.size();
  for (int k = 1; k <= 8; ++k) fill(pts, car_x, car_y, road_z(car_x) + 0.2 * k);  // up to 1.6 m
  // narrow enough that the one Obstacle cell among Street outweighs its neighbours (thesis 4.4.1)
  const auto m = one_feature_model(tt::Feature::TopHeight, std::log(0.05F), std::log(0.1F), std::log(1.5F), 0.3F);
  tt::TerrainClassifier c(small_config(), m);
  std::vector<std::uint8_t> out(pts.size());
  c.classify(pts, out);
  ASSERT_EQ(c.grid().at(car_x, car_y), Terrain::Obstacle);
  ASSERT_EQ(c.grid().at(car_x - 2, car_y), Terrain::Street);
  int ground = 0, car = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (c.point_cells()[i] != car_y * kCells + car_x) continue;
    if (i < car_first) {
      ++ground;
      EXPECT_EQ(out[i], static_cast<std::uint8_t>(Terrain::Street)) << i;  // the road under the car
    } else {
      ++car;
      EXPECT_EQ(out[i], static_cast<std::uint8_t>(Terrain::Obstacle)) << i;
    }
  }
  EXPECT_EQ(ground, 16);
  EXPECT_EQ(car, 8 * 16);
}
