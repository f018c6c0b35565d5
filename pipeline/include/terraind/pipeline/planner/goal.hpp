// Where the planner should go: a heading or a point in the robot (sensor) frame, REP-103
// (x forward, y left). GPS waypoints become robot-frame points once egomotion gives the robot's
// geodetic pose (thesis 4.5); goal_from_waypoint is that conversion.
#pragma once

#include <string>

namespace terraind::planner {

struct Goal {
  enum class Kind { Heading, Point };
  Kind kind = Kind::Heading;
  double heading_deg = 0.0;  ///< Heading: direction in the robot frame, left positive
  double x_m = 0.0;          ///< Point: robot frame
  double y_m = 0.0;

  static Goal heading(double deg) { return {Kind::Heading, deg, 0.0, 0.0}; }
  static Goal point(double x, double y) { return {Kind::Point, 0.0, x, y}; }
};

/// Parses the `planner.goal` syntax: "heading:DEG" or "point:X,Y". False with a message in
/// `error` when malformed.
bool parse_goal(const std::string& text, Goal& out, std::string& error);

struct GeoPoint {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
};

/// Robot pose on the earth: position and yaw (ENU: 0 = east, counter-clockwise positive).
struct GeoPose {
  GeoPoint position;
  double yaw_enu_deg = 0.0;
};

/// A GPS waypoint as a robot-frame point (local tangent plane; fine for the few hundred
/// metres a waypoint lies ahead).
Goal goal_from_waypoint(const GeoPoint& waypoint, const GeoPose& robot);

}  // namespace terraind::planner
