// WGS-84 to the EKF's local north-west-up frame; IMU Euler conventions to NWU.
#include "terraind/pipeline/egomotion/geodetic.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace terraind::egomotion {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kWgs84A = 6378137.0;                   // semi-major axis, m
constexpr double kWgs84F = 1.0 / 298.257223563;         // flattening
constexpr double kWgs84E2 = kWgs84F * (2.0 - kWgs84F);  // first eccentricity squared

double wrap(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

}  // namespace

Eigen::Matrix3d rotation_from_euler(const Eigen::Vector3d& rpy) {
  const double cr = std::cos(rpy.x()), sr = std::sin(rpy.x());
  const double cp = std::cos(rpy.y()), sp = std::sin(rpy.y());
  const double cy = std::cos(rpy.z()), sy = std::sin(rpy.z());
  Eigen::Matrix3d r;
  r << cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,  //
      sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,   //
      -sp, cp * sr, cp * cr;
  return r;
}

Eigen::Vector3d euler_from_rotation(const Eigen::Matrix3d& r) {
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  if (std::abs(r(2, 0)) > 1.0 - 1e-12) {  // gimbal lock: roll folded into the yaw
    return {0.0, pitch, std::atan2(-r(0, 1), r(1, 1))};
  }
  return {std::atan2(r(2, 1), r(2, 2)), pitch, std::atan2(r(1, 0), r(0, 0))};
}

Eigen::Vector3d ecef_from_geodetic(double lat_deg, double lon_deg, double height_m) {
  const double lat = lat_deg * kDeg, lon = lon_deg * kDeg;
  const double s = std::sin(lat), c = std::cos(lat);
  const double n = kWgs84A / std::sqrt(1.0 - kWgs84E2 * s * s);  // prime vertical radius
  return {(n + height_m) * c * std::cos(lon), (n + height_m) * c * std::sin(lon),
          (n * (1.0 - kWgs84E2) + height_m) * s};
}

LocalFrame::LocalFrame(double lat_deg, double lon_deg, double height_m)
    : valid_(std::isfinite(lat_deg) && std::isfinite(lon_deg) && std::isfinite(height_m) &&
             std::abs(lat_deg) <= 90.0 && std::abs(lon_deg) <= 180.0) {
  if (!valid_) return;
  origin_ecef_ = ecef_from_geodetic(lat_deg, lon_deg, height_m);
  const double lat = lat_deg * kDeg, lon = lon_deg * kDeg;
  const double sl = std::sin(lat), cl = std::cos(lat), so = std::sin(lon), co = std::cos(lon);
  // Rows: north, west (= -east), up, in ECEF.
  nwu_from_ecef_ << -sl * co, -sl * so, cl,  //
      so, -co, 0.0,                          //
      cl * co, cl * so, sl;
}

Eigen::Vector3d LocalFrame::to_nwu(double lat_deg, double lon_deg, double height_m) const {
  return nwu_from_ecef_ * (ecef_from_geodetic(lat_deg, lon_deg, height_m) - origin_ecef_);
}

Eigen::Vector3d nwu_euler_from_enu(const Eigen::Vector3d& rpy_enu) {
  // R_nwu = Rz(-90 deg) R_enu, and Rz(-90) Rz(yaw) Ry(pitch) Rx(roll) = Rz(yaw - 90) Ry Rx.
  return {rpy_enu.x(), rpy_enu.y(), wrap(rpy_enu.z() - std::numbers::pi / 2.0)};
}

Eigen::Vector3d nwu_euler_from_ned(const Eigen::Vector3d& rpy_ned) {
  // S = diag(1, -1, -1) maps NED to NWU and FRD to FLU: R_nwu_flu = S R_ned_frd S, and
  // S Rz(a) S = Rz(-a), S Ry(a) S = Ry(-a), S Rx(a) S = Rx(a).
  return {rpy_ned.x(), -rpy_ned.y(), wrap(-rpy_ned.z())};
}

double nwu_yaw_from_course_deg(double course_deg) { return wrap(-course_deg * kDeg); }

}  // namespace terraind::egomotion
