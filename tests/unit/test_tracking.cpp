// Moving-object detection and tracking (pipeline/tracking) on hand-built data: the box fit, the
// classes, clusters of a built scan, the tracker's motion rules, trails, predictions (eq.
// 6.3-6.4) and the prior raster (eq. 6.7).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "terrain_test_util.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "terraind/pipeline/tracking/objects.hpp"
#include "terraind/pipeline/tracking/tracker.hpp"

namespace {
namespace tk = terraind::tracking;
namespace ego = terraind::egomotion;
using terraind::GridGeometry;

// Points on the visible sides (two) of a length x width rectangle at (cx, cy), yaw.
std::vector<float> l_shape(double cx, double cy, double yaw, double length, double width, int per_side) {
  std::vector<float> xy;
  const double c = std::cos(yaw), s = std::sin(yaw);
  auto add = [&](double a, double b) {
    xy.push_back(static_cast<float>(cx + c * a - s * b));
    xy.push_back(static_cast<float>(cy + s * a + c * b));
  };
  for (int i = 0; i <= per_side; ++i) add(-0.5 * length + length * i / per_side, -0.5 * width);  // long side
  for (int i = 1; i <= per_side / 2; ++i) add(-0.5 * length, -0.5 * width + width * i / (per_side / 2));  // short side
  return xy;
}

TEST(TrackingObjects, BoxFitFindsTheRectangleOfAnLShape) {
  tk::ObjectExtractor ex(GridGeometry::from_size(40.0, 0.51282), {}, 1000);
  for (const double yaw_deg : {0.0, 17.0, 30.0, 61.0, -40.0}) {
    const double yaw = yaw_deg * std::numbers::pi / 180.0;
    const auto xy = l_shape(10.0, -4.0, yaw, 4.4, 1.8, 40);
    tk::Detection d;
    ex.fit_box(xy, d);
    SCOPED_TRACE(yaw_deg);
    EXPECT_NEAR(d.length_m, 4.4, 0.1);
    EXPECT_NEAR(d.width_m, 1.8, 0.1);
    EXPECT_NEAR(d.x_m, 10.0, 0.1);
    EXPECT_NEAR(d.y_m, -4.0, 0.1);
    // the length's direction modulo 180 degrees, within the 3-degree search step
    EXPECT_NEAR(std::remainder(d.yaw_rad - yaw, std::numbers::pi), 0.0, 0.03);
  }
}

TEST(TrackingObjects, ClassesBySizeAndHeight) {
  tk::ObjectExtractor ex(GridGeometry::from_size(40.0, 0.51282), {}, 1000);
  auto box = [](float l, float w, float top) {
    tk::Detection d;
    d.length_m = l;
    d.width_m = w;
    d.top_m = top;
    return d;
  };
  EXPECT_EQ(ex.classify_box(box(4.5F, 1.8F, 1.5F)), tk::ObjectClass::Vehicle);
  EXPECT_EQ(ex.classify_box(box(1.9F, 0.2F, 1.4F)), tk::ObjectClass::Vehicle);    // a car's back, a cyclist
  EXPECT_EQ(ex.classify_box(box(0.6F, 0.4F, 1.7F)), tk::ObjectClass::Pedestrian);
  EXPECT_EQ(ex.classify_box(box(0.6F, 0.4F, 0.5F)), tk::ObjectClass::Other);      // a bollard
  EXPECT_EQ(ex.classify_box(box(0.3F, 0.3F, 2.5F)), tk::ObjectClass::Other);      // a post above head height
  EXPECT_EQ(ex.classify_box(box(4.5F, 4.0F, 1.5F)), tk::ObjectClass::Other);      // wider than a truck: a bush
  EXPECT_EQ(ex.classify_box(box(14.0F, 1.0F, 1.5F)), tk::ObjectClass::Other);     // longer than a bus
  EXPECT_EQ(ex.classify_box(box(4.5F, 1.8F, 0.4F)), tk::ObjectClass::Other);      // low: a kerb, a log
  EXPECT_THROW(tk::ObjectExtractor(GridGeometry::from_size(40.0, 0.5), {.min_height_m = 2.0, .max_height_m = 1.0}, 10),
               std::invalid_argument);
}

// A built scan: level ground 1.7 m below the sensor, a car (its two visible sides, 1.5 m
// high), a person (a cylinder of returns, 1.75 m) and a 20 m wall.
TEST(TrackingObjects, ClustersOfABuiltScan) {
  std::vector<terraind::Point> pts;
  for (double x = -19.5; x <= 19.5; x += 0.25) {
    for (double y = -19.5; y <= 19.5; y += 0.25) terraind::test::add_point(pts, x, y, -1.7);
  }
  const auto car = l_shape(8.0, 3.0, 0.3, 4.2, 1.7, 30);
  for (std::size_t i = 0; i < car.size(); i += 2) {
    for (double z = -1.4; z <= -0.2; z += 0.2) terraind::test::add_point(pts, car[i], car[i + 1], z);
  }
  for (int k = 0; k < 16; ++k) {
    const double a = 2.0 * std::numbers::pi * k / 16.0;
    for (double z = -1.5; z <= 0.05; z += 0.15) {
      terraind::test::add_point(pts, -6.0 + 0.25 * std::cos(a), -5.0 + 0.25 * std::sin(a), z);
    }
  }
  for (double x = -10.0; x <= 10.0; x += 0.1) {
    for (double z = -1.5; z <= 1.0; z += 0.25) terraind::test::add_point(pts, x, 12.0, z);
  }
  terraind::terrain::ClassifierConfig cc;
  cc.geometry = GridGeometry::from_size(40.0, 0.51282);
  terraind::terrain::TerrainClassifier c(cc, terraind::test::extraction_model({terraind::terrain::Feature::HeightDifference}));
  c.compute_features(pts);
  tk::ObjectExtractor ex(cc.geometry, {}, pts.size());
  const auto dets = ex.extract(pts, c);
  ASSERT_EQ(dets.size(), 2U);
  const tk::Detection* v = nullptr;
  const tk::Detection* p = nullptr;
  for (const auto& d : dets) (d.cls == tk::ObjectClass::Vehicle ? v : p) = &d;
  ASSERT_NE(v, nullptr);
  ASSERT_NE(p, nullptr);
  EXPECT_NEAR(v->x_m, 8.0, 0.2);
  EXPECT_NEAR(v->y_m, 3.0, 0.2);
  EXPECT_NEAR(v->length_m, 4.2, 0.2);
  EXPECT_NEAR(v->top_m, 1.5, 0.11);
  EXPECT_EQ(p->cls, tk::ObjectClass::Pedestrian);
  EXPECT_NEAR(p->x_m, -6.0, 0.2);
  EXPECT_NEAR(p->y_m, -5.0, 0.2);
  EXPECT_EQ(ex.stats().too_large, 1);  // the wall
  EXPECT_EQ(ex.stats().detections, 2);
}

tk::Detection vehicle_at(double x, double y, double yaw = 0.0) {
  tk::Detection d;
  d.x_m = static_cast<float>(x);
  d.y_m = static_cast<float>(y);
  d.yaw_rad = static_cast<float>(yaw);
  d.length_m = 4.4F;
  d.width_m = 1.8F;
  d.top_m = 1.5F;
  d.points = 100;
  d.cls = tk::ObjectClass::Vehicle;
  return d;
}

constexpr std::int64_t kPeriod = 100'000'000;  // 10 Hz

// The ego vehicle drives at 8 m/s along x; a car crosses at 10 m/s along y; a parked car
// stands at a fixed place in the world (both seen in the sensor frame).
TEST(TrackingTracker, AMovingCarIsConfirmedAndAParkedOneNot) {
  tk::Tracker t({});
  const ego::Pose2d step{0.8, 0.0, 0.0};  // previous_from_current: the sensor moved 0.8 m forward
  for (int k = 0; k < 8; ++k) {
    const double ego_x = 0.8 * k;
    std::vector<tk::Detection> d = {vehicle_at(20.0 - ego_x, -10.0 + 1.0 * k, std::numbers::pi / 2),
                                    vehicle_at(15.0 - ego_x, 6.0)};
    t.update(d, k * kPeriod, k == 0 ? nullptr : &step);
    int moving = 0;
    for (const tk::Track& tr : t.tracks()) moving += tr.moving ? 1 : 0;
    if (k < 2) {
      EXPECT_EQ(moving, 0) << "scan " << k;  // three detections at least
    } else {
      ASSERT_EQ(moving, 1) << "scan " << k;
    }
  }
  ASSERT_EQ(t.tracks().size(), 2U);
  for (const tk::Track& tr : t.tracks()) {
    if (!tr.moving) {
      EXPECT_LT(tr.speed(), 0.3);  // the parked car: still in the odometry frame
      continue;
    }
    EXPECT_NEAR(tr.x(2), 0.0, 0.3);
    EXPECT_NEAR(tr.x(3), 10.0, 0.5);
    const ego::Pose2d p = t.current_pose(tr);
    EXPECT_NEAR(p.x_m, 20.0 - 0.8 * 7, 0.2);
    EXPECT_NEAR(p.y_m, -10.0 + 7.0, 0.2);
    EXPECT_NEAR(p.yaw_rad, std::numbers::pi / 2, 0.05);
  }
  EXPECT_EQ(t.stats().tracks_confirmed, 1U);
}

// The label memory is not to carry a moving car's cells: mask_moving clears them, and only
// them (the parked car's stay).
TEST(TrackingTracker, MaskMovingClearsTheMovingCarsCellsOnly) {
  tk::Tracker t({});
  const ego::Pose2d still{};
  for (int k = 0; k < 5; ++k) {
    std::vector<tk::Detection> d = {vehicle_at(-10.0 + 1.2 * k, 4.0), vehicle_at(8.0, -6.0)};
    t.update(d, k * kPeriod, k == 0 ? nullptr : &still);
  }
  const GridGeometry g = GridGeometry::from_size(40.0, 0.51282);
  std::vector<terraind::Terrain> labels(static_cast<std::size_t>(g.num_cells()), terraind::Terrain::Obstacle);
  t.mask_moving(g, labels);
  int cleared = 0;
  for (const auto l : labels) cleared += l == terraind::Terrain::Unknown ? 1 : 0;
  EXPECT_GT(cleared, 20);   // a 4.4 x 1.8 m box grown by half a cell: about 45 cells
  EXPECT_LT(cleared, 80);
  int ix = 0, iy = 0;
  ASSERT_TRUE(g.cell_of(-10.0 + 1.2 * 4, 4.0, ix, iy));
  EXPECT_EQ(labels[static_cast<std::size_t>(iy * g.cells + ix)], terraind::Terrain::Unknown);
  ASSERT_TRUE(g.cell_of(8.0, -6.0, ix, iy));
  EXPECT_EQ(labels[static_cast<std::size_t>(iy * g.cells + ix)], terraind::Terrain::Obstacle);
}

// The cells under a shape, for shapes however far or large: a track's state is finite but
// need not be sane (a detection 1e30 m out, a box 1e12 m long). Each cell once, none outside
// the grid, and a shape larger than the grid covers all of it (the bounds of the loop were ints
// cast from doubles beyond any int: it covered none).
TEST(TrackingObjects, ShapesFarOrHugeCoverTheRightCells) {
  const GridGeometry g = GridGeometry::from_size(20.0, 0.51282);
  auto count = [&](tk::ObjectClass cls, double x, double y, double length, double width) {
    std::vector<int> hits(static_cast<std::size_t>(g.num_cells()), 0);
    int n = 0;
    tk::for_each_covered_cell(g, cls, x, y, 0.3, length, width, [&](int c) {
      EXPECT_GE(c, 0);
      EXPECT_LT(c, g.num_cells());
      if (c >= 0 && c < g.num_cells()) {
        EXPECT_EQ(++hits[static_cast<std::size_t>(c)], 1);
      }
      ++n;
    });
    return n;
  };
  for (const auto cls : {tk::ObjectClass::Vehicle, tk::ObjectClass::Pedestrian}) {
    const int car = count(cls, 2.0, -3.0, 4.4, 1.8);
    EXPECT_GT(car, 10);
    EXPECT_LT(car, 80);
    for (const double far : {1e30, -1e30, 3e9, -3e9, std::nan("")}) {
      EXPECT_EQ(count(cls, far, 0.0, 4.4, 1.8), 0) << far;
      EXPECT_EQ(count(cls, 0.0, far, 4.4, 1.8), 0) << far;
    }
    EXPECT_EQ(count(cls, 0.0, 0.0, 1e12, 1e12), g.num_cells());
    EXPECT_EQ(count(cls, 1e9, -1e9, 1e12, 1e12), g.num_cells());
    EXPECT_EQ(count(cls, 0.0, 0.0, std::nan(""), 1.8), 0);
  }
  EXPECT_EQ(g.clamped_index(-1e300), -1);
  EXPECT_EQ(g.clamped_index(std::nan("")), -1);
  EXPECT_EQ(g.clamped_index(1e300), g.cells);
  EXPECT_EQ(g.clamped_index(g.origin_m()), 0);
  EXPECT_EQ(g.clamped_index(-g.origin_m() - 1e-9), g.cells - 1);
  EXPECT_EQ(g.clamped_index(-g.origin_m()), g.cells);
  EXPECT_EQ(g.clamped_index(g.origin_m() - 1e-9), -1);
}

// Vehicles drive along their length: a long box sliding sideways (the outline of a hedge that
// wanders with the segmentation) is not a moving car, unless the test is off.
TEST(TrackingTracker, AnElongatedBoxMovingSidewaysIsNotAVehicle) {
  for (const double tolerance : {20.0, 90.0}) {
    tk::TrackerConfig cfg;
    cfg.max_heading_offset_deg = tolerance;
    tk::Tracker t(cfg);
    const ego::Pose2d still{};
    for (int k = 0; k < 8; ++k) {
      std::vector<tk::Detection> d = {vehicle_at(10.0, -4.0 + 0.6 * k, 0.0)};  // length along x, moving along y
      t.update(d, k * kPeriod, k == 0 ? nullptr : &still);
    }
    ASSERT_EQ(t.tracks().size(), 1U);
    EXPECT_EQ(t.tracks()[0].moving, tolerance == 90.0) << tolerance;
  }
  EXPECT_THROW(tk::Tracker({.max_heading_offset_deg = 120.0}), std::invalid_argument);
}

TEST(TrackingTracker, JitterAloneNeverMoves) {
  tk::Tracker t({});
  std::uint64_t s = 1;
  auto noise = [&s]() {  // uniform in [-0.3, 0.3]
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    return (static_cast<double>(s >> 11) / 9007199254740992.0 - 0.5) * 0.6;
  };
  const ego::Pose2d still{};
  for (int k = 0; k < 50; ++k) {
    std::vector<tk::Detection> d = {vehicle_at(10.0 + noise(), 5.0 + noise())};
    t.update(d, k * kPeriod, k == 0 ? nullptr : &still);
  }
  ASSERT_EQ(t.tracks().size(), 1U);
  EXPECT_FALSE(t.tracks()[0].moving);
  EXPECT_EQ(t.stats().tracks_confirmed, 0U);
}

TEST(TrackingTracker, LostTrailsStayAndPredictionsFollowEq64) {
  tk::TrackerConfig cfg;
  cfg.max_misses = 2;
  tk::Tracker t(cfg);
  const ego::Pose2d still{};
  for (int k = 0; k < 6; ++k) {
    std::vector<tk::Detection> d = {vehicle_at(-10.0 + 1.5 * k, 2.0)};  // 15 m/s along x
    t.update(d, k * kPeriod, k == 0 ? nullptr : &still);
  }
  ASSERT_EQ(t.tracks().size(), 1U);
  const tk::Track tr = t.tracks()[0];
  ASSERT_TRUE(tr.moving);
  std::vector<tk::TrailEntry> pred(static_cast<std::size_t>(t.prediction_steps()));
  ASSERT_EQ(t.predict(tr, pred), 30);  // 3 s in 0.1 s steps
  for (int k = 0; k < 30; ++k) {
    const auto& e = pred[static_cast<std::size_t>(k)];
    EXPECT_NEAR(e.x_m, tr.x(0) + 0.1 * (k + 1) * tr.speed(), 0.05) << k;
    EXPECT_NEAR(e.y_m, tr.x(1), 0.05) << k;
    EXPECT_NEAR(e.u, 1.0 - 0.1 * (k + 1) / 3.0, 1e-5) << k;  // eq. 6.4
  }
  // the prior now: cells on the trail count 1, cells only predicted count u
  const GridGeometry g = GridGeometry::from_size(60.0, 0.51282);
  std::vector<float> prior(static_cast<std::size_t>(g.num_cells()));
  t.trail_prior(g, prior);
  int ix = 0, iy = 0;
  ASSERT_TRUE(g.cell_of(-6.0, 2.0, ix, iy));  // driven over: many entries, counted once
  EXPECT_FLOAT_EQ(prior[static_cast<std::size_t>(iy * g.cells + ix)], 1.0F);
  ASSERT_TRUE(g.cell_of(tr.x(0) + 0.2 * tr.speed() + 3.0, 2.0, ix, iy));  // ahead, about 0.4 s
  const float ahead = prior[static_cast<std::size_t>(iy * g.cells + ix)];
  EXPECT_GT(ahead, 0.75F);
  EXPECT_LT(ahead, 1.0F);
  ASSERT_TRUE(g.cell_of(-6.0, 10.0, ix, iy));  // off the path
  EXPECT_FLOAT_EQ(prior[static_cast<std::size_t>(iy * g.cells + ix)], 0.0F);
  // the car disappears: after max_misses its track goes, its trail stays
  for (int k = 6; k < 10; ++k) t.update({}, k * kPeriod, &still);
  EXPECT_TRUE(t.tracks().empty());
  EXPECT_EQ(t.stats().lost_trails, 1);
  EXPECT_EQ(t.stats().tracks_lost, 1U);
  t.trail_prior(g, prior);
  ASSERT_TRUE(g.cell_of(-6.0, 2.0, ix, iy));
  EXPECT_FLOAT_EQ(prior[static_cast<std::size_t>(iy * g.cells + ix)], 1.0F);
  ASSERT_TRUE(g.cell_of(tr.x(0) + 0.2 * tr.speed() + 3.0, 2.0, ix, iy));
  EXPECT_FLOAT_EQ(prior[static_cast<std::size_t>(iy * g.cells + ix)], 0.0F);  // no prediction without a track
  // a second car on a crossing path: its trail adds to the first where they cross
  for (int k = 10; k < 16; ++k) {
    std::vector<tk::Detection> d = {vehicle_at(-6.0, -4.0 + 1.5 * (k - 10), std::numbers::pi / 2)};
    t.update(d, k * kPeriod, &still);
  }
  t.trail_prior(g, prior);
  ASSERT_TRUE(g.cell_of(-6.0, 2.0, ix, iy));
  EXPECT_FLOAT_EQ(prior[static_cast<std::size_t>(iy * g.cells + ix)], 2.0F);
  // egomotion lost: everything goes
  t.update({}, 16 * kPeriod, nullptr);
  EXPECT_TRUE(t.tracks().empty());
  EXPECT_EQ(t.stats().lost_trails, 0);
  t.trail_prior(g, prior);
  for (const float v : prior) ASSERT_EQ(v, 0.0F);
}

// A car on a circle (10 m/s, 0.2 rad/s), the sensor standing still, detected in every scan,
// every second or every third (occlusion, segmentation): the turn rate the predictions turn by
// (eq. 6.4) is per second of time, not per scan, however many scans the detections are apart.
TEST(TrackingTracker, TheTurnRateIsPerSecondWhateverTheMissedScans) {
  const double w = 0.2, v = 10.0, r = v / w;
  for (const int every : {1, 2, 3}) {
    tk::TrackerConfig cfg;
    cfg.max_misses = 3;
    tk::Tracker t(cfg);
    const ego::Pose2d still{};
    for (int k = 0; k <= 60; ++k) {
      const double a = w * 0.1 * k;
      std::vector<tk::Detection> d;
      if (k % every == 0) d.push_back(vehicle_at(r * std::sin(a) - 10.0, r * (1.0 - std::cos(a)) - 20.0, a));
      t.update(d, k * kPeriod, k == 0 ? nullptr : &still);
    }
    ASSERT_EQ(t.tracks().size(), 1U) << every;
    const tk::Track& tr = t.tracks()[0];
    ASSERT_TRUE(tr.moving) << every;
    EXPECT_NEAR(tr.turn_rate, w, 0.02) << "detected every " << every << " scans";
    // so the prediction 3 s ahead stays near the circle (the filter's velocity lags the turn)
    std::vector<tk::TrailEntry> pred(static_cast<std::size_t>(t.prediction_steps()));
    const int n = t.predict(tr, pred);
    ASSERT_EQ(n, 30);
    const double end = w * (6.0 + 3.0);
    EXPECT_LT(std::hypot(pred[29].x_m - (r * std::sin(end) - 10.0), pred[29].y_m - (r * (1.0 - std::cos(end)) - 20.0)), 4.0)
        << every;
  }
}

// A full trail is thinned and stays within its capacity, however small: it keeps its oldest
// entry (the trail's extent) and takes the newest.
TEST(TrackingTracker, FullTrailsOfAnyCapacityKeepTheirEndsAndTheirBounds) {
  const ego::Pose2d still{};
  for (const int capacity : {2, 3, 4, 5, 16}) {
    tk::TrackerConfig cfg;
    cfg.trail_capacity = capacity;
    tk::Tracker t(cfg);
    for (int k = 0; k < 40; ++k) {
      std::vector<tk::Detection> d = {vehicle_at(-20.0 + 1.0 * k, 2.0)};  // 10 m/s along x
      t.update(d, k * kPeriod, k == 0 ? nullptr : &still);
      for (const tk::Trail& tr : t.trails()) {
        if (!tr.in_use) continue;
        ASSERT_LE(tr.count, capacity) << "capacity " << capacity << " scan " << k;
        ASSERT_EQ(tr.entries.size(), static_cast<std::size_t>(capacity));
      }
    }
    ASSERT_EQ(t.tracks().size(), 1U);
    const tk::Trail& tr = t.trails()[static_cast<std::size_t>(t.tracks()[0].trail)];
    ASSERT_GE(tr.count, 2) << capacity;
    EXPECT_LT(tr.entries[0].x_m, -15.0) << capacity;  // the trail still reaches back to its start
    EXPECT_NEAR(tr.entries[static_cast<std::size_t>(tr.count - 1)].x_m, t.tracks()[0].x(0), 0.5) << capacity;
    for (int i = 1; i < tr.count; ++i) {
      EXPECT_GT(tr.entries[static_cast<std::size_t>(i)].x_m, tr.entries[static_cast<std::size_t>(i - 1)].x_m) << capacity;
    }
  }
}

TEST(TrackingTracker, FullTablesAreCountedAndBadConfigsRefused) {
  tk::TrackerConfig cfg;
  cfg.max_tracks = 2;
  tk::Tracker t(cfg);
  std::vector<tk::Detection> d = {vehicle_at(0, 10), vehicle_at(0, 20), vehicle_at(0, -10)};
  t.update(d, 0, nullptr);
  EXPECT_EQ(t.tracks().size(), 2U);
  EXPECT_EQ(t.stats().tracks_refused, 1U);
  EXPECT_THROW(tk::Tracker({.max_tracks = 0}), std::invalid_argument);
  EXPECT_THROW(tk::Tracker({.min_hits = 1}), std::invalid_argument);
  tk::TrackerConfig bad;
  bad.prediction_step_s = 0.0;
  EXPECT_THROW(tk::Tracker{bad}, std::invalid_argument);
}

}  // namespace

// A track outlives max_misses scans without a detection and goes with the next one.
TEST(TrackingTracker, ATrackLastsMaxMissesScansWithoutADetection) {
  for (const int max_misses : {1, 3}) {
    tk::TrackerConfig cfg;
    cfg.max_misses = max_misses;
    tk::Tracker t(cfg);
    const ego::Pose2d still{};
    int k = 0;
    for (; k < 6; ++k) {
      std::vector<tk::Detection> d = {vehicle_at(-10.0 + 1.5 * k, 2.0)};
      t.update(d, k * kPeriod, k == 0 ? nullptr : &still);
    }
    ASSERT_EQ(t.tracks().size(), 1U);
    for (int miss = 1; miss <= max_misses; ++miss, ++k) {
      t.update({}, k * kPeriod, &still);
      ASSERT_EQ(t.tracks().size(), 1U) << max_misses << " after " << miss << " misses";
      EXPECT_EQ(t.tracks()[0].misses, miss);
    }
    t.update({}, k * kPeriod, &still);
    EXPECT_TRUE(t.tracks().empty()) << max_misses;
    EXPECT_EQ(t.stats().tracks_lost, 1U);
  }
}
