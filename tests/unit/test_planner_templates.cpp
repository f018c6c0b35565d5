// Spline templates (thesis 4.7): feasibility and corridors.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "terraind/pipeline/planner/templates.hpp"

using namespace terraind;
using namespace terraind::planner;

TEST(PlannerTemplates, ThreeBandsOfFeasibleTemplates) {
  TemplateParams p;
  const auto g = GridGeometry::from_size(60.0, 0.51282);
  TemplateSet ts(p, g);
  ASSERT_EQ(ts.size(), 3 * 31);
  const double kappa_max = std::tan(p.robot.max_steering_deg * M_PI / 180.0) / p.robot.wheelbase_m;
  for (int b = 0; b < kNumBands; ++b) {
    const double v = p.bands[static_cast<std::size_t>(b)].speed_mps;
    double prev = -1e9;
    int straight = 0;
    for (int i = 0; i < ts.per_band(); ++i) {
      const SplineTemplate& t = ts.at(b * ts.per_band() + i);
      EXPECT_EQ(t.band, b);
      EXPECT_LE(std::abs(t.curvature_1pm), kappa_max + 1e-12);                       // bicycle model
      EXPECT_LE(std::abs(t.curvature_1pm) * v * v, p.max_lateral_accel_mps2 + 1e-9);  // lateral accel
      EXPECT_LE(std::abs(t.steering_deg), p.robot.max_steering_deg + 1e-9);
      EXPECT_GT(t.curvature_1pm, prev);  // ordered right to left, no duplicates
      prev = t.curvature_1pm;
      if (t.curvature_1pm == 0.0) ++straight;
      // the end pose lies at about the template length for gentle curves, never beyond it
      EXPECT_LE(std::hypot(t.end.x_m, t.end.y_m), t.length_m + 1e-6);
      EXPECT_GT(t.end.x_m, 0.0);
      // left curvature ends left of the start and turned left
      if (t.curvature_1pm > 0.0) {
        EXPECT_GT(t.end.y_m, 0.0);
        EXPECT_GT(t.end.heading_rad, 0.0);
      }
    }
    EXPECT_EQ(straight, 1);
  }
  // The sharpest slow template reaches the steering limit; the fast band is limited by a_lat.
  EXPECT_NEAR(ts.at(ts.per_band() - 1).steering_deg, p.robot.max_steering_deg, 1e-9);
  EXPECT_LT(std::abs(ts.at(2 * ts.per_band()).curvature_1pm), kappa_max);
}

TEST(PlannerTemplates, StraightCorridorHasTheRobotWidthPlusSafetyDistance) {
  TemplateParams p;
  p.robot.width_m = 2.0;
  p.robot.safety_distance_m = 0.5;  // half-width 1.5 m
  const auto g = GridGeometry::from_size(60.0, 0.5);  // 120 cells: sensor on a cell corner
  TemplateSet ts(p, g);
  const int straight = ts.per_band() / 2;
  ASSERT_EQ(ts.at(straight).curvature_1pm, 0.0);
  std::set<int> rows;
  double max_x = -1e9;
  for (const std::int32_t idx : ts.first_corridor(straight)) {
    ASSERT_GE(idx, 0);
    const int ix = idx % g.cells;
    const int iy = idx / g.cells;
    rows.insert(iy);
    // every covered cell's square lies within the half width of the centre line (y = 0)
    const double y_near = std::min(std::abs(g.center_m(iy) - 0.25), std::abs(g.center_m(iy) + 0.25));
    EXPECT_LE(y_near, 1.5 + 1e-9);
    max_x = std::max(max_x, g.center_m(ix));
  }
  // |y| <= 1.5 m with 0.5 m cells from a cell corner: rows -3..2 relative, 6 rows
  EXPECT_EQ(rows.size(), 6U);
  // length 8 m + half the robot length (2.25 m) + half-width reach ahead
  EXPECT_NEAR(max_x, 8.0 + 0.5 * p.robot.length_m + 1.5, 0.5);
  // the chained variant starts at a cell centre: |y| < 1.5 m from 0.25 m inside a cell covers
  // rows -3..3 relative, 7 rows
  std::set<int> chained_rows;
  for (const CellOffset o : ts.chained_corridor(straight, 0)) chained_rows.insert(o.dy);
  EXPECT_EQ(chained_rows.size(), 7U);
  EXPECT_EQ(*chained_rows.begin(), -3);
}

TEST(PlannerTemplates, ChainedCorridorsAreRotated) {
  TemplateParams p;
  const auto g = GridGeometry::from_size(60.0, 0.51282);
  TemplateSet ts(p, g);
  const int straight = ts.per_band() / 2;
  const int quarter = ts.heading_bins() / 4;  // +90 degrees: straight ahead becomes +y
  double sum_dx = 0;
  double sum_dy = 0;
  for (const CellOffset o : ts.chained_corridor(straight, quarter)) {
    sum_dx += o.dx;
    sum_dy += o.dy;
  }
  EXPECT_GT(sum_dy, 5.0 * std::abs(sum_dx));
  const Pose2 e = ts.end_pose(straight, M_PI / 2);
  EXPECT_NEAR(e.x_m, 0.0, 1e-9);
  EXPECT_NEAR(e.y_m, p.bands[0].length_m, 1e-9);
  EXPECT_EQ(ts.heading_bin(M_PI / 2), quarter);
  EXPECT_EQ(ts.heading_bin(-M_PI / 2), ts.heading_bins() - quarter);
}
