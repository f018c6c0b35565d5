#include "terraind/pipeline/planner/goal.hpp"

#include <cmath>
#include <cstdlib>
#include <numbers>

namespace terraind::planner {

namespace {
bool parse_number(const std::string& s, double& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(out);
}
}  // namespace

bool parse_goal(const std::string& text, Goal& out, std::string& error) {
  if (text.rfind("heading:", 0) == 0) {
    double d = 0.0;
    if (!parse_number(text.substr(8), d) || d < -180.0 || d > 180.0) {
      error = "expected heading:DEG with DEG in [-180, 180], got '" + text + "'";
      return false;
    }
    out = Goal::heading(d);
    return true;
  }
  if (text.rfind("point:", 0) == 0) {
    const std::string rest = text.substr(6);
    const auto comma = rest.find(',');
    double x = 0.0;
    double y = 0.0;
    if (comma == std::string::npos || !parse_number(rest.substr(0, comma), x) ||
        !parse_number(rest.substr(comma + 1), y)) {
      error = "expected point:X,Y (metres, robot frame), got '" + text + "'";
      return false;
    }
    out = Goal::point(x, y);
    return true;
  }
  error = "expected heading:DEG or point:X,Y, got '" + text + "'";
  return false;
}

Goal goal_from_waypoint(const GeoPoint& waypoint, const GeoPose& robot) {
  constexpr double kEarthRadiusM = 6378137.0;  // WGS-84 equatorial radius
  constexpr double kDeg = std::numbers::pi / 180.0;
  const double east = (waypoint.lon_deg - robot.position.lon_deg) * kDeg * kEarthRadiusM *
                      std::cos(robot.position.lat_deg * kDeg);
  const double north = (waypoint.lat_deg - robot.position.lat_deg) * kDeg * kEarthRadiusM;
  const double yaw = robot.yaw_enu_deg * kDeg;
  // ENU -> robot frame: rotate by -yaw.
  return Goal::point(std::cos(yaw) * east + std::sin(yaw) * north,
                     -std::sin(yaw) * east + std::cos(yaw) * north);
}

}  // namespace terraind::planner
