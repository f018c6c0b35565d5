// Moving objects for the planner's tests and benchmarks (planner::MovingObstacle), and the
// exact geometry the tests hold the planner's moving-object test against.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "terraind/pipeline/planner/planner.hpp"
#include "tools/box_geometry.hpp"

namespace terraind::test {

/// A car (4.5 m by 1.8 m) at (x, y) driving along its velocity, known exactly.
inline planner::MovingObstacle moving_car(double x, double y, double vx, double vy) {
  planner::MovingObstacle o;
  o.x_m = x;
  o.y_m = y;
  o.vx_mps = vx;
  o.vy_mps = vy;
  o.yaw_rad = std::atan2(vy, vx);
  o.length_m = 4.5;
  o.width_m = 1.8;
  return o;
}

/// The robot's speed on first-level template `t` (its band's).
inline double template_speed(const planner::Planner& p, int t) {
  return p.params().templates.bands[static_cast<std::size_t>(p.templates().at(t).band)].speed_mps;
}

/// Whether `o` is a follower for template `t` by the planner's rule: behind the robot now, in
/// its lane, faster along its heading than the template drives.
inline bool is_follower(const planner::Planner& p, int t, const planner::MovingObstacle& o) {
  const auto& rb = p.params().templates.robot;
  const double lane = 0.5 * rb.width_m + rb.safety_distance_m + 0.5 * o.width_m;
  return o.x_m < 0.0 && std::abs(o.y_m) < lane && o.vx_mps > template_speed(p, t);
}

/// Smallest distance between the robot's box driving first-level template `t` at its band's
/// speed and the object's box at the same instants (the template's poses, up to the horizon).
inline double closest_approach(const planner::Planner& p, int t, const planner::MovingObstacle& o) {
  const auto& rb = p.params().templates.robot;
  const double v = template_speed(p, t);
  double best = 1e9;
  for (const planner::PathPose& q : p.templates().path_poses(t)) {
    const double time = q.s_m / v;
    if (time > p.params().moving.horizon_s) break;
    const auto robot = box_corners(q.x_m, q.y_m, q.heading_rad, rb.length_m, rb.width_m);
    const auto obj = box_corners(o.x_m + o.vx_mps * time, o.y_m + o.vy_mps * time, o.yaw_rad, o.length_m, o.width_m);
    best = std::min(best, box_distance(robot, obj));
  }
  return best;
}

}  // namespace terraind::test
