// The planner and moving objects (thesis 3.2: the planner regards "trajectories of other
// dynamic obstacles"): templates are refused where the robot would meet a moving object's
// predicted place at about the same time, and only there.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "terraind/pipeline/planner/planner.hpp"
#include "tools/planner_scenes.hpp"

using namespace terraind;
using namespace terraind::planner;
using terraind::test::closest_approach;

namespace {

LabelGrid street_grid(double size_m = 60.0) {
  LabelGrid g(GridGeometry::from_size(size_m, 0.51282));
  std::fill(g.labels.begin(), g.labels.end(), Terrain::Street);
  return g;
}

int straight_index(const Planner& p, int band) { return band * p.templates().per_band() + p.templates().per_band() / 2; }

MovingObstacle car(double x, double y, double vx, double vy) { return terraind::test::moving_car(x, y, vx, vy); }

PlannerParams exact_params() {
  PlannerParams p;
  p.moving.time_margin_s = 0.0;  // the object where it is at the robot's own time
  p.moving.sigmas = 0.0;
  return p;
}

}  // namespace

TEST(PlannerMoving, ACarCrossingWhereTheRobotWillBeIsLetPass) {
  const LabelGrid g = street_grid();
  Planner p({}, g.geometry);
  PlanResult free_run;
  p.plan(g, {.goal = Goal::heading(0.0), .current_band = 2}, free_run);
  ASSERT_TRUE(free_run.ok);
  ASSERT_EQ(free_run.template_index, straight_index(p, 2));
  EXPECT_EQ(free_run.moving_refused, 0);

  // A car from the right crossing 10 m ahead at 10 m/s: it reaches the robot's lane at 1.5 s,
  // when the robot at 5 m/s would be 7.5 m on.
  const std::array<MovingObstacle, 1> crossing{car(10.0, -15.0, 0.0, 10.0)};
  ASSERT_TRUE(p.meets_moving(straight_index(p, 2), crossing));
  PlanResult r;
  p.plan(g, {.goal = Goal::heading(0.0), .current_band = 2, .moving = crossing}, r);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.moving_used, 1);
  EXPECT_GT(r.moving_refused, 0);
  EXPECT_NE(r.template_index, straight_index(p, 2));
  EXPECT_FALSE(p.meets_moving(r.template_index, crossing));
  // the template taken keeps the robot's box clear of the car's, the safety distance included
  EXPECT_GT(closest_approach(p, r.template_index, crossing[0]), p.params().templates.robot.safety_distance_m);
  // and the one refused would not have
  EXPECT_LT(closest_approach(p, straight_index(p, 2), crossing[0]), p.params().templates.robot.safety_distance_m);
}

TEST(PlannerMoving, OnlyTheSameTimeCounts) {
  const LabelGrid g = street_grid();
  Planner p({}, g.geometry);
  const int straight = straight_index(p, 2);
  // crossing 15 m ahead, but gone from the lane long before the robot arrives (3 s)
  EXPECT_FALSE(p.meets_moving(straight, std::array{car(15.0, -3.0, 0.0, 12.0)}));
  // the same car a little later meets the robot there
  EXPECT_TRUE(p.meets_moving(straight, std::array{car(15.0, -30.0, 0.0, 10.0)}));
  // a car in the next lane, same way or the other: passes beside
  EXPECT_FALSE(p.meets_moving(straight, std::array{car(5.0, 3.5, 8.0, 0.0)}));
  EXPECT_FALSE(p.meets_moving(straight, std::array{car(30.0, 3.5, -8.0, 0.0)}));
  // an oncoming car in the robot's lane, a car ahead driving slower: met
  EXPECT_TRUE(p.meets_moving(straight, std::array{car(35.0, 0.0, -8.0, 0.0)}));
  EXPECT_TRUE(p.meets_moving(straight, std::array{car(9.0, 0.0, 2.0, 0.0)}));
  // ... one driving away faster: not
  EXPECT_FALSE(p.meets_moving(straight, std::array{car(9.0, 0.0, 9.0, 0.0)}));
}

TEST(PlannerMoving, ACarClosingInFromBehindIsTheFollowersToAvoid) {
  const LabelGrid g = street_grid();
  Planner p({}, g.geometry);
  // 10 m/s in the robot's lane, 9 m behind: it reaches the robot within a second whatever the
  // robot does; stopping for it would not help
  const std::array<MovingObstacle, 1> follower{car(-9.0, 0.0, 10.0, 0.0)};
  EXPECT_LT(closest_approach(p, straight_index(p, 0), follower[0]), 0.1);
  for (int band = 0; band < kNumBands; ++band) EXPECT_FALSE(p.meets_moving(straight_index(p, band), follower));
  PlanResult r;
  p.plan(g, {.goal = Goal::heading(0.0), .current_band = 0, .moving = follower}, r);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.moving_refused, 0);
  // the same car coming from ahead is met
  EXPECT_TRUE(p.meets_moving(straight_index(p, 0), std::array{car(9.0, 0.0, -10.0, 0.0)}));
  // one behind but slower than the robot never reaches it; one behind crossing is met; so is
  // one overtaking in the next lane where the robot would swerve into it
  EXPECT_FALSE(p.meets_moving(straight_index(p, 2), std::array{car(-10.0, 0.0, 2.0, 0.0)}));
  EXPECT_TRUE(p.meets_moving(straight_index(p, 0), std::array{car(-1.0, -8.0, 0.0, 8.0)}));
  const std::array<MovingObstacle, 1> overtaking{car(-6.0, 3.5, 8.0, 0.0)};
  EXPECT_FALSE(p.meets_moving(straight_index(p, 0), overtaking));
  EXPECT_TRUE(p.meets_moving(0 * p.templates().per_band() + p.templates().per_band() - 1, overtaking));  // hard left
}

TEST(PlannerMoving, PredictionsEndAtTheHorizon) {
  const LabelGrid g = street_grid();
  // The slow band's straight template: 8 m at 1.5 m/s, 5.3 s. A car reaching its end only
  // after 4 s is beyond the default 3 s horizon (and its 0.5 s margin).
  const std::array<MovingObstacle, 1> late{car(7.0, -45.0, 0.0, 10.0)};
  Planner p3({}, g.geometry);
  EXPECT_FALSE(p3.meets_moving(straight_index(p3, 0), late));
  PlannerParams longer;
  longer.moving.horizon_s = 6.0;
  Planner p6(longer, g.geometry);
  EXPECT_TRUE(p6.meets_moving(straight_index(p6, 0), late));
  PlannerParams off;
  off.moving.enabled = false;
  Planner p0(off, g.geometry);
  EXPECT_FALSE(p0.meets_moving(straight_index(p0, 0), std::array{car(10.0, 0.0, -5.0, 0.0)}));
}

TEST(PlannerMoving, UncertaintyWidensTheBerth) {
  const LabelGrid g = street_grid();
  // a pedestrian walking along 3.2 m to the left of the robot's path
  MovingObstacle ped;
  ped.x_m = 6.0;
  ped.y_m = 3.2;
  ped.vx_mps = 1.0;
  ped.length_m = ped.width_m = 0.6;
  ped.cylinder = true;
  Planner exact(exact_params(), g.geometry);
  const int straight = straight_index(exact, 1);
  EXPECT_FALSE(exact.meets_moving(straight, std::array{ped}));
  // a velocity that is uncertain by 1 m/s, at 1 sigma: it may come 2-3 m closer in time
  ped.velocity_sigma_mps = 1.0;
  PlannerParams one = exact_params();
  one.moving.sigmas = 1.0;
  Planner p1(one, g.geometry);
  EXPECT_TRUE(p1.meets_moving(straight, std::array{ped}));
  // and so may one walking steadily but able to turn (its class's acceleration)
  ped.velocity_sigma_mps = 0.0;
  ped.accel_sigma_mps2 = 1.5;
  EXPECT_TRUE(p1.meets_moving(straight, std::array{ped}));
}

TEST(PlannerMoving, NoWayPastStops) {
  const LabelGrid g = street_grid();
  Planner p({}, g.geometry);
  // a car 6 m ahead coming at the robot at 5 m/s: every template starts where it will be
  PlanResult r;
  p.plan(g, {.goal = Goal::heading(0.0), .current_band = 1, .moving = std::array{car(6.0, 0.0, -5.0, 0.0)}}, r);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.mode, vehicle::DriveMode::Stop);
  EXPECT_EQ(r.admissible, 0);
  EXPECT_EQ(r.moving_refused, 3 * p.templates().per_band());  // every band considered from band 1
}

TEST(PlannerMoving, ChainedTemplatesAreCheckedAtTheirOwnTime) {
  const LabelGrid g = street_grid();
  PlannerParams prm;
  prm.moving.horizon_s = 12.0;
  Planner p(prm, g.geometry);
  PlanResult free_run, r;
  p.plan(g, {.goal = Goal::heading(0.0), .current_band = 0}, free_run);
  ASSERT_TRUE(free_run.ok);
  ASSERT_GE(free_run.chained_index, 0);
  EXPECT_EQ(p.templates().at(free_run.template_index).index_in_band, p.templates().per_band() / 2);
  EXPECT_EQ(p.templates().at(free_run.chained_index).index_in_band, p.templates().per_band() / 2);
  // Straight on, then straight on again. A car crossing half-way along the second template,
  // when the robot is there, meets only the chained part: the first template stays free,
  // but its straight continuation is not taken.
  const SplineTemplate& first = p.templates().at(free_run.template_index);
  const double v = prm.templates.bands[static_cast<std::size_t>(first.band)].speed_mps;
  const double t_cross = 1.5 * first.length_m / v;
  const std::array<MovingObstacle, 1> later{car(1.5 * first.length_m, -10.0 * t_cross, 0.0, 10.0)};
  EXPECT_FALSE(p.meets_moving(free_run.template_index, later));
  p.plan(g, {.goal = Goal::heading(0.0), .current_band = 0, .moving = later}, r);
  ASSERT_TRUE(r.ok);
  ASSERT_EQ(free_run.template_index, r.template_index);
  EXPECT_NE(r.chained_index, free_run.chained_index);  // another, or none (a dead end)
  EXPECT_GT(r.cost, free_run.cost);
}

TEST(PlannerMoving, RefusesEveryTemplateThatTouchesAMovingBoxAndLittleMore) {
  // Random cars and pedestrians around the robot; with no time margin and no uncertainty the
  // planner's test must refuse every first-level template whose box comes within the safety
  // distance of the object's box at the same instant (its circles cover both boxes), and it
  // may refuse others only where they come close (the circles' excess over the boxes).
  const LabelGrid g = street_grid();
  Planner p(exact_params(), g.geometry);
  const double d = p.params().templates.robot.safety_distance_m;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> pos(-5.0, 25.0), side(-12.0, 12.0), vel(-10.0, 10.0), yaw(-3.2, 3.2);
  int met = 0, clear = 0;
  for (int k = 0; k < 60; ++k) {
    MovingObstacle o = car(pos(rng), side(rng), vel(rng), vel(rng));
    if (k % 3 == 0) o.yaw_rad = yaw(rng);  // a box not along its motion
    if (k % 4 == 0) {
      o.length_m = o.width_m = 0.7;
    }
    for (int t = 0; t < p.templates().size(); t += 3) {
      // a follower is not met by the planner's rule: no gap to hold it to
      const double gap = terraind::test::is_follower(p, t, o) ? 1e9 : closest_approach(p, t, o);
      const bool refused = p.meets_moving(t, std::array{o});
      if (gap < d - 1e-6) {
        EXPECT_TRUE(refused) << "object " << k << " template " << t << " gap " << gap;
      }
      if (refused) {
        ++met;
        EXPECT_LT(gap, d + 1.2) << "object " << k << " template " << t;
      } else {
        ++clear;
      }
    }
  }
  EXPECT_GT(met, 50);
  EXPECT_GT(clear, 50);
}

// A needle: a box 4 m long and 1e-20 m wide (a corrupt track's width). Its covering circles
// were counted as the int of 4e20, a value no int holds (UBSan in the sanitizer build and in
// fuzz_planner); as many circles as a box may have, it is still met wherever a template comes
// within the safety distance of it.
TEST(PlannerMoving, ANeedleThinBoxIsMetLikeAnyOther) {
  const LabelGrid g = street_grid();
  Planner p(exact_params(), g.geometry);
  const double d = p.params().templates.robot.safety_distance_m;
  int met = 0;
  for (const double y : {-6.0, -2.0, 0.0, 3.0}) {
    MovingObstacle o = car(10.0, y, 0.0, 0.0);
    o.width_m = 1e-20;
    o.yaw_rad = 1.2;
    for (int t = 0; t < p.templates().size(); t += 2) {
      const double gap = closest_approach(p, t, o);
      const bool refused = p.meets_moving(t, std::array{o});
      if (gap < d - 1e-6) {
        EXPECT_TRUE(refused) << "y " << y << " template " << t << " gap " << gap;
      }
      if (refused) {
        ++met;
        EXPECT_LT(gap, d + 1.2) << "y " << y << " template " << t;
      }
    }
  }
  EXPECT_GT(met, 10);
}

TEST(PlannerMoving, ObjectsThatAreNotFiniteOrTooManyAreCountedAndLeftOut) {
  const LabelGrid g = street_grid();
  Planner p({}, g.geometry);
  std::vector<MovingObstacle> v(kMaxMovingObstacles + 7, car(40.0, 40.0, 0.0, 1.0));  // far off
  v[0].x_m = std::nan("");
  v[1].length_m = 0.0;
  // what no tracker of ground traffic reports: each alone would meet every template
  v[2] = car(20.0, 0.0, -1e6, 0.0);
  v[3] = car(20.0, 0.0, 0.0, 0.0);
  v[3].velocity_sigma_mps = 1e150;
  v[4] = car(20.0, 0.0, 0.0, 0.0);
  v[4].position_sigma_m = -1.0;
  v[5] = car(20.0, 0.0, 0.0, 0.0);
  v[5].accel_sigma_mps2 = std::numeric_limits<double>::infinity();
  v[6].x_m = 2e4;
  PlanResult r;
  p.plan(g, {.goal = Goal::heading(0.0), .current_band = 2, .moving = v}, r);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.moving_used, kMaxMovingObstacles);
  EXPECT_EQ(r.moving_ignored, 7);
  EXPECT_EQ(r.template_index, straight_index(p, 2));
  EXPECT_EQ(r.moving_refused, 0);
}

TEST(PlannerMoving, APathGivingTheObjectAWiderBerthIsPreferred) {
  // A car keeping pace 3.6 m to the right of the robot's way, at the robot's medium speed: not
  // met (3.6 m against a reach of 2.84 m), but close all along. Passing it costs more the
  // closer and the longer, so the planner edges away from it; without that cost it drives
  // straight on.
  const LabelGrid g = street_grid();
  const std::array<MovingObstacle, 1> beside{car(0.0, -3.6, 3.0, 0.0)};
  PlannerParams none;
  none.moving.clearance_cost = 0.0;
  Planner flat(none, g.geometry);
  Planner p({}, g.geometry);
  const int straight = straight_index(p, 1);
  // the gap is 3.6 m less the reach (robot circle + the car's: 1.5 m pieces of 1.8 m width)
  const double gap = 3.6 - p.robot_circle_radius() - std::hypot(0.75, 0.9);
  // ... at every pose the robot reaches within the horizon (and its margin); later ones add 0
  const auto poses = p.templates().path_poses(straight);
  const double v = p.params().templates.bands[1].speed_mps;
  const auto within = std::count_if(poses.begin(), poses.end(), [&](const PathPose& q) {
    return q.s_m / v - p.params().moving.time_margin_s <= p.params().moving.horizon_s;
  });
  EXPECT_NEAR(p.moving_closeness(straight, beside),
              (1.0 - gap / p.params().moving.clearance_m) * static_cast<double>(within) / static_cast<double>(poses.size()),
              0.01);
  const int left = straight + 3;
  const int right = straight - 3;
  EXPECT_GT(p.templates().at(left).curvature_1pm, 0.0);
  EXPECT_LT(p.moving_closeness(left, beside), p.moving_closeness(straight, beside));
  const double towards = p.moving_closeness(right, beside);
  EXPECT_TRUE(towards < 0.0 || towards > p.moving_closeness(straight, beside)) << towards;  // met, or nearer
  PlanResult a, b;
  flat.plan(g, {.goal = Goal::heading(0.0), .current_band = 1, .moving = beside}, a);
  p.plan(g, {.goal = Goal::heading(0.0), .current_band = 1, .moving = beside}, b);
  ASSERT_TRUE(a.ok);
  ASSERT_TRUE(b.ok);
  EXPECT_DOUBLE_EQ(a.steering_deg, 0.0);
  EXPECT_GT(b.steering_deg, 0.0);  // left: away from it
  EXPECT_LT(p.moving_closeness(b.template_index, beside), p.moving_closeness(straight, beside));
  // a car far off costs nothing: the plan is the plain one
  const std::array<MovingObstacle, 1> far{car(0.0, -12.0, 3.0, 0.0)};
  PlanResult c;
  p.plan(g, {.goal = Goal::heading(0.0), .current_band = 1, .moving = far}, c);
  EXPECT_EQ(c.template_index, a.template_index);
  EXPECT_DOUBLE_EQ(p.moving_closeness(straight, far), 0.0);
}

TEST(PlannerMoving, InvalidParametersAreRefused) {
  const GridGeometry geo = GridGeometry::from_size(40.0, 0.51282);
  for (const double bad : {-1.0, std::nan("")}) {
    for (double MovingParams::*knob : {&MovingParams::horizon_s, &MovingParams::time_margin_s, &MovingParams::sigmas,
                                        &MovingParams::clearance_m, &MovingParams::clearance_cost}) {
      PlannerParams prm;
      prm.moving.*knob = bad;
      EXPECT_THROW(Planner(prm, geo), std::invalid_argument);
    }
  }
}

TEST(PlannerMoving, RobotCirclesCoverTheRobotWithItsSafetyDistance) {
  const GridGeometry geo = GridGeometry::from_size(40.0, 0.51282);
  Planner p({}, geo);
  const auto& rb = p.params().templates.robot;
  const auto off = p.robot_circle_offsets();
  ASSERT_EQ(off.size(), 3U);  // 4.5 m by 1.8 m
  // every point within d of the box lies in some circle
  const double hx = 0.5 * rb.length_m, hy = 0.5 * rb.width_m, d = rb.safety_distance_m;
  int points = 0;
  for (double x = -hx - d; x <= hx + d; x += 0.05) {
    for (double y = -hy - d; y <= hy + d; y += 0.05) {
      if (std::hypot(std::max(0.0, std::abs(x) - hx), std::max(0.0, std::abs(y) - hy)) > d) continue;
      ++points;
      bool covered = false;
      for (const double o : off) covered = covered || std::hypot(x - o, y) <= p.robot_circle_radius() + 1e-9;
      EXPECT_TRUE(covered) << x << " " << y;
    }
  }
  EXPECT_GT(points, 4000);
}
