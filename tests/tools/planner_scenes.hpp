// Moving objects for the planner's tests and benchmarks (planner::MovingObstacle).
#pragma once

#include <cmath>

#include "terraind/pipeline/planner/planner.hpp"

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

}  // namespace terraind::test
