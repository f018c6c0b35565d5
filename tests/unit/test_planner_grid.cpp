// Planner on hand-made grids (thesis 4.7): walls, street vs. rough, single obstacle cells,
// no way out.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "terraind/pipeline/planner/planner.hpp"

using namespace terraind;
using namespace terraind::planner;

namespace {

LabelGrid make_grid(Terrain fill, double size_m = 60.0) {
  LabelGrid g(GridGeometry::from_size(size_m, 0.51282));
  std::fill(g.labels.begin(), g.labels.end(), fill);
  return g;
}

/// Sets every cell whose centre lies in [x0, x1] x [y0, y1] (metres, sensor frame).
void fill_rect(LabelGrid& g, double x0, double x1, double y0, double y1, Terrain t) {
  for (int iy = 0; iy < g.geometry.cells; ++iy) {
    for (int ix = 0; ix < g.geometry.cells; ++ix) {
      const double x = g.geometry.center_m(ix);
      const double y = g.geometry.center_m(iy);
      if (x >= x0 && x <= x1 && y >= y0 && y <= y1) g.at(ix, iy) = t;
    }
  }
}

int straight_index(const Planner& p, int band) { return band * p.templates().per_band() + p.templates().per_band() / 2; }

}  // namespace

TEST(PlannerGrid, OpenStreetGoesStraight) {
  const LabelGrid g = make_grid(Terrain::Street);
  Planner p({}, g.geometry);
  PlanResult r;
  p.plan(g, {.goal = Goal::heading(0.0), .current_band = 2}, r);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.mode, vehicle::DriveMode::Drive);
  EXPECT_NEAR(r.steering_deg, 0.0, 1e-9);
  EXPECT_EQ(r.band, 2);  // all Street: the fastest band
  EXPECT_DOUBLE_EQ(r.speed_mps, p.params().templates.bands[2].speed_mps);
  EXPECT_EQ(r.admissible, 3 * p.templates().per_band());  // from band 2 every band: slower is always allowed
  EXPECT_GT(r.path_len, 20);
  // path cells run forward from the sensor
  const int first_ix = r.path_cells[0] % g.geometry.cells;
  const int last_ix = r.path_cells[static_cast<std::size_t>(r.path_len - 1)] % g.geometry.cells;
  EXPECT_GT(last_ix, first_ix + 20);
}

TEST(PlannerGrid, FromTheFastestBandOntoRoughGroundItSlowsDownInsteadOfStopping) {
  // Rough everywhere: the medium and fast bands need mostly Street (band_max_mean_cost), only
  // the slow one may drive. From the fast band the plan drops straight to it; it may rise one
  // band a plan only.
  const LabelGrid g = make_grid(Terrain::Rough);
  Planner p({}, g.geometry);
  PlanResult r;
  p.plan(g, {.goal = Goal::heading(0.0), .current_band = 2}, r);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.band, 0);
  EXPECT_DOUBLE_EQ(r.speed_mps, p.params().templates.bands[0].speed_mps);
  const LabelGrid street = make_grid(Terrain::Street);
  p.plan(street, {.goal = Goal::heading(0.0), .current_band = 0}, r);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.band, 1);  // back onto Street: one band up, not two
}

TEST(PlannerGrid, WallAheadForcesATurnTowardsTheGap) {
  for (const int side : {+1, -1}) {
    LabelGrid g = make_grid(Terrain::Street);
    // wall 10-11 m ahead across the whole grid except a gap beyond 3 m to one side
    if (side > 0) fill_rect(g, 10.0, 11.0, -30.0, 3.0, Terrain::Obstacle);
    else fill_rect(g, 10.0, 11.0, -3.0, 30.0, Terrain::Obstacle);
    Planner p({}, g.geometry);
    for (int b = 0; b < kNumBands; ++b) EXPECT_FALSE(p.admissible(g, straight_index(p, b)));
    PlanResult r;
    p.plan(g, {.goal = Goal::heading(0.0)}, r);
    ASSERT_TRUE(r.ok) << "side " << side;
    EXPECT_EQ(r.mode, vehicle::DriveMode::Drive);
    EXPECT_GT(side * r.steering_deg, 5.0) << "side " << side << " steering " << r.steering_deg;
    EXPECT_TRUE(p.admissible(g, r.template_index));
    for (int i = 0; i < r.path_len; ++i) {
      EXPECT_NE(g.labels[static_cast<std::size_t>(r.path_cells[static_cast<std::size_t>(i)])], Terrain::Obstacle);
    }
  }
}

TEST(PlannerGrid, StreetCorridorPreferredToShorterRoughOne) {
  // Rough everywhere; a Street road bends left and runs parallel 6 m to the left. The goal is
  // straight ahead, so driving straight over Rough is shorter.
  LabelGrid g = make_grid(Terrain::Rough);
  for (int iy = 0; iy < g.geometry.cells; ++iy) {
    for (int ix = 0; ix < g.geometry.cells; ++ix) {
      const double x = g.geometry.center_m(ix);
      const double y = g.geometry.center_m(iy);
      if (x < -3.0) continue;
      const double road_y = x < 0.0 ? 0.0 : (x < 12.0 ? 0.5 * x : 6.0);  // centre line
      if (std::abs(y - road_y) <= 2.5) g.at(ix, iy) = Terrain::Street;
    }
  }
  Planner p({}, g.geometry);
  PlanResult r;
  p.plan(g, {.goal = Goal::heading(0.0)}, r);
  ASSERT_TRUE(r.ok);
  EXPECT_GT(r.steering_deg, 2.0);  // follows the road to the left
  EXPECT_TRUE(p.admissible(g, straight_index(p, 0)));  // straight was possible, just rough
  // Control: with the Rough replaced by Street the same planner goes straight.
  LabelGrid open = make_grid(Terrain::Street);
  PlanResult r2;
  p.plan(open, {.goal = Goal::heading(0.0)}, r2);
  ASSERT_TRUE(r2.ok);
  EXPECT_NEAR(r2.steering_deg, 0.0, 1e-9);
  // On the road the fast band is not allowed while the corridor is partly Rough.
  EXPECT_LT(r.band, 2);
}

TEST(PlannerGrid, SingleObstacleCellInTheCorridorRejectsTheTemplate) {
  LabelGrid g = make_grid(Terrain::Street);
  Planner p({}, g.geometry);
  const int t = straight_index(p, 0);
  const auto corridor = p.templates().first_corridor(t);
  const std::set<std::int32_t> in(corridor.begin(), corridor.end());
  // a corridor cell on the left edge 5 m ahead, and the cell just outside it
  int edge = -1;
  for (const std::int32_t idx : corridor) {
    const int ix = idx % g.geometry.cells;
    if (std::abs(g.geometry.center_m(ix) - 5.0) > 0.26) continue;
    if (edge < 0 || idx / g.geometry.cells > edge / g.geometry.cells) edge = idx;
  }
  ASSERT_GE(edge, 0);
  const std::int32_t outside = edge + g.geometry.cells;  // one row further left
  ASSERT_EQ(in.count(outside), 0U);

  g.labels[static_cast<std::size_t>(outside)] = Terrain::Obstacle;
  EXPECT_TRUE(p.admissible(g, t)) << "a cell outside the corridor must not reject it";
  g.labels[static_cast<std::size_t>(outside)] = Terrain::Street;
  g.labels[static_cast<std::size_t>(edge)] = Terrain::Obstacle;
  EXPECT_FALSE(p.admissible(g, t));
  PlanResult r;
  p.plan(g, {.goal = Goal::heading(0.0)}, r);
  ASSERT_TRUE(r.ok);
  EXPECT_NE(r.template_index, t);
  EXPECT_LT(r.admissible, p.templates().size());
  EXPECT_TRUE(p.admissible(g, r.template_index));
}

TEST(PlannerGrid, NoAdmissibleTemplateGivesStop) {
  LabelGrid g = make_grid(Terrain::Street);
  // a ring of obstacles 3 m around the robot
  for (int iy = 0; iy < g.geometry.cells; ++iy) {
    for (int ix = 0; ix < g.geometry.cells; ++ix) {
      const double r = std::hypot(g.geometry.center_m(ix), g.geometry.center_m(iy));
      if (r > 3.0 && r < 4.0) g.at(ix, iy) = Terrain::Obstacle;
    }
  }
  Planner p({}, g.geometry);
  PlanResult r;
  p.plan(g, {.goal = Goal::heading(0.0), .last_steering_deg = 4.0}, r);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.mode, vehicle::DriveMode::Stop);
  EXPECT_EQ(r.speed_mps, 0.0);
  EXPECT_EQ(r.admissible, 0);
  EXPECT_EQ(r.template_index, -1);
  EXPECT_EQ(r.steering_deg, 4.0);  // holds the wheel where it was
}

TEST(PlannerGrid, GoalPointAndHeadingSteerTowardsTheGoal) {
  const LabelGrid g = make_grid(Terrain::Street);
  Planner p({}, g.geometry);
  PlanResult left;
  PlanResult right;
  PlanResult behind;
  p.plan(g, {.goal = Goal::point(5.0, 20.0)}, left);
  p.plan(g, {.goal = Goal::point(5.0, -20.0)}, right);
  p.plan(g, {.goal = Goal::heading(-150.0)}, behind);
  ASSERT_TRUE(left.ok && right.ok && behind.ok);
  EXPECT_GT(left.steering_deg, 5.0);
  EXPECT_LT(right.steering_deg, -5.0);
  EXPECT_LT(behind.steering_deg, -10.0);
  // the cost-to-go falls towards the goal
  const int c = g.geometry.cells / 2;
  EXPECT_LT(p.cost_to_go(c, c - 20), p.cost_to_go(c, c + 20));
}

// A goal point however far (a waypoint thousands of km off, 2^32 cost quanta and more) steers
// as a near one in its direction does, and the cost-to-go stays the straight-line cost.
TEST(PlannerGrid, AGoalPointFarBeyondTheGridSteersLikeANearOne) {
  const LabelGrid g = make_grid(Terrain::Street);
  Planner p({}, g.geometry);
  const int c = g.geometry.cells / 2;
  for (const double d : {200.0, 1e4, 1e7, 1e9}) {
    PlanResult ahead, left, right;
    p.plan(g, {.goal = Goal::point(d, 0.0)}, ahead);
    p.plan(g, {.goal = Goal::point(d, d)}, left);
    p.plan(g, {.goal = Goal::point(d, -d)}, right);
    ASSERT_TRUE(ahead.ok && left.ok && right.ok) << d;
    EXPECT_NEAR(ahead.steering_deg, 0.0, 1e-9) << d;
    EXPECT_GT(left.steering_deg, 5.0) << d;
    EXPECT_LT(right.steering_deg, -5.0) << d;
    // the last plan's (goal to the right, behind the grid's border) cost-to-go falls towards it
    EXPECT_LT(p.cost_to_go(c + 20, c - 20), p.cost_to_go(c - 20, c + 20)) << d;
    EXPECT_GT(p.cost_to_go(c, c), p.params().cost_unknown * d) << d;
    EXPECT_LT(p.cost_to_go(c, c), p.params().cost_unknown * d * 1.5) << d;
  }
}

TEST(PlannerGrid, SmoothnessKeepsTheLastSteeringWhenCostsTie) {
  // Symmetric pillar straight ahead: left and right detours cost the same; the last command
  // decides.
  LabelGrid g = make_grid(Terrain::Street);
  fill_rect(g, 9.0, 10.0, -0.6, 0.6, Terrain::Obstacle);
  Planner p({}, g.geometry);
  PlanResult a;
  PlanResult b;
  p.plan(g, {.goal = Goal::heading(0.0), .last_steering_deg = 10.0}, a);
  p.plan(g, {.goal = Goal::heading(0.0), .last_steering_deg = -10.0}, b);
  ASSERT_TRUE(a.ok && b.ok);
  EXPECT_GT(a.steering_deg, 0.0);
  EXPECT_LT(b.steering_deg, 0.0);
}

TEST(PlannerGrid, WaypointBecomesARobotFramePoint) {
  // robot facing north (ENU yaw 90 deg); a waypoint 100 m north is straight ahead
  const GeoPose pose{{50.0, 7.0}, 90.0};
  const Goal gl = goal_from_waypoint({50.0 + 100.0 / 111319.49, 7.0}, pose);
  EXPECT_EQ(gl.kind, Goal::Kind::Point);
  EXPECT_NEAR(gl.x_m, 100.0, 0.5);
  EXPECT_NEAR(gl.y_m, 0.0, 0.5);
  Goal parsed;
  std::string err;
  EXPECT_TRUE(parse_goal("point:12.5,-3", parsed, err));
  EXPECT_EQ(parsed.kind, Goal::Kind::Point);
  EXPECT_DOUBLE_EQ(parsed.y_m, -3.0);
  EXPECT_TRUE(parse_goal("heading:-45", parsed, err));
  EXPECT_DOUBLE_EQ(parsed.heading_deg, -45.0);
  EXPECT_FALSE(parse_goal("north", parsed, err));
  EXPECT_NE(err.find("heading:DEG"), std::string::npos);
  EXPECT_FALSE(parse_goal("heading:400", parsed, err));
}

// An obstacle beside the robot, inside the safety margin but clear of the body (a car parked
// 1.5 m to the side of the sensor), rejects no template: no template can move the robot away
// from it, and the corridor's own covering rule decides what lies in the margin. The same
// obstacle just ahead of the robot's front rejects the straight templates.
TEST(PlannerGrid, ObstacleBesideTheRobotInTheMarginDoesNotBlockOneAheadDoes) {
  LabelGrid g = make_grid(Terrain::Street);
  const double cell = g.geometry.cell_m;
  const double y = -3.0 * cell;  // centre 1.54 m to the right: the square reaches to 1.28 m
  Planner p({}, g.geometry);
  ASSERT_LT(std::abs(y) - 0.5 * cell, p.templates().corridor_half_width_m());
  ASSERT_GT(std::abs(y), p.templates().corridor_half_width_m());
  fill_rect(g, -2.0, 2.0, y - 0.01, y + 0.01, Terrain::Obstacle);
  for (int b = 0; b < kNumBands; ++b) EXPECT_TRUE(p.admissible(g, straight_index(p, b))) << b;
  PlanResult r;
  p.plan(g, {.goal = Goal::heading(0.0)}, r);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.mode, vehicle::DriveMode::Drive);

  LabelGrid ahead = make_grid(Terrain::Street);
  fill_rect(ahead, 3.0, 5.0, y - 0.01, y + 0.01, Terrain::Obstacle);
  for (int b = 0; b < kNumBands; ++b) EXPECT_FALSE(p.admissible(ahead, straight_index(p, b))) << b;
}

// A lidar that sees nothing ahead (covered, blind, or a revolution cut short) leaves a grid of
// Unknown there. A path through it is no path: the plan stops, and says why (unseen_refused),
// where before it sent the vehicle into the unseen on the slow band. A gap in the data that
// leaves most of a corridor known refuses nothing.
TEST(PlannerGrid, AGridTheSensorDoesNotSeeIsNoPath) {
  const LabelGrid blind = make_grid(Terrain::Unknown);
  Planner p({}, blind.geometry);
  const int per_band = p.templates().per_band();
  PlanResult r;
  p.plan(blind, {.goal = Goal::heading(0.0), .current_band = 0}, r);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.mode, vehicle::DriveMode::Stop);
  EXPECT_EQ(r.admissible, 0);
  EXPECT_EQ(r.unseen_refused, 2 * per_band);  // bands 0 and 1 considered from band 0
  for (int b = 0; b < kNumBands; ++b) EXPECT_FALSE(p.admissible(blind, straight_index(p, b))) << b;

  // returns behind the sensor only: Street behind, nothing ahead
  LabelGrid rear = make_grid(Terrain::Unknown);
  fill_rect(rear, -30.0, 0.0, -30.0, 30.0, Terrain::Street);
  p.plan(rear, {.goal = Goal::heading(0.0), .current_band = 0}, r);
  EXPECT_FALSE(r.ok);
  EXPECT_GT(r.unseen_refused, 0);

  // Street with an unseen strip across the path, 2 m of the 8 m slow corridor: still a path
  LabelGrid gap = make_grid(Terrain::Street);
  fill_rect(gap, 4.0, 6.0, -30.0, 30.0, Terrain::Unknown);
  EXPECT_TRUE(p.admissible(gap, straight_index(p, 0)));
  p.plan(gap, {.goal = Goal::heading(0.0), .current_band = 0}, r);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.mode, vehicle::DriveMode::Drive);

  // max_unknown_share 1: Unknown is only expensive (the thesis' planner); 0: any Unknown refuses
  PlannerParams anything;
  anything.max_unknown_share = 1.0;
  Planner q(anything, blind.geometry);
  q.plan(blind, {.goal = Goal::heading(0.0), .current_band = 0}, r);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.band, 0);
  EXPECT_EQ(r.unseen_refused, 0);
  PlannerParams none;
  none.max_unknown_share = 0.0;
  Planner z(none, blind.geometry);
  EXPECT_FALSE(z.admissible(gap, straight_index(z, 0)));
  for (const double bad : {-0.1, 1.5, std::nan("")}) {
    PlannerParams b;
    b.max_unknown_share = bad;
    EXPECT_THROW(Planner(b, blind.geometry), std::invalid_argument) << bad;
  }
}

// The goal search grows an Obstacle cell by half the robot's width, k cells, the same on every
// side (a square): the cells within k of it are impassable, those k + 1 away are not.
TEST(PlannerGrid, ObstaclesGrowByHalfTheRobotWidthOnEverySide) {
  LabelGrid g = make_grid(Terrain::Street);
  const int n = g.geometry.cells, c = n / 2 + 10;
  g.at(c, c) = Terrain::Obstacle;
  Planner p({}, g.geometry);
  PlanResult r;
  p.plan(g, {.goal = Goal::heading(0.0)}, r);
  ASSERT_TRUE(r.ok);
  const int k = static_cast<int>(std::floor(0.5 * p.params().templates.robot.width_m / g.geometry.cell_m + 0.5));
  ASSERT_GE(k, 1);
  for (int dy = -k - 1; dy <= k + 1; ++dy) {
    for (int dx = -k - 1; dx <= k + 1; ++dx) {
      const bool inside = std::abs(dx) <= k && std::abs(dy) <= k;
      EXPECT_EQ(std::isinf(p.cost_to_go(c + dx, c + dy)), inside) << dx << " " << dy;
    }
  }
}
