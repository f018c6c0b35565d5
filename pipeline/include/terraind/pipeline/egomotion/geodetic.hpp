// The local frame of the egomotion EKF (ekf.hpp): north-west-up (thesis 4.5), a plane tangent
// to the WGS-84 ellipsoid at an origin (the first GPS fix), and the conversions of the
// attitude outputs IMUs give (east-north-up or north-east-down Euler angles) into it.
#pragma once

#include <Eigen/Core>

namespace terraind::egomotion {

/// WGS-84 geodetic to local north-west-up metres about an origin: exact (through ECEF), so
/// it holds over the whole drive, not only near the origin.
class LocalFrame {
 public:
  LocalFrame() = default;
  LocalFrame(double lat_deg, double lon_deg, double height_m);

  [[nodiscard]] bool valid() const { return valid_; }
  /// (north, west, up) of a geodetic point; height above the ellipsoid (or above mean sea
  /// level for both the origin and the point: the geoid differs little over a drive).
  [[nodiscard]] Eigen::Vector3d to_nwu(double lat_deg, double lon_deg, double height_m) const;

 private:
  bool valid_ = false;
  Eigen::Vector3d origin_ecef_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d nwu_from_ecef_ = Eigen::Matrix3d::Identity();
};

/// The rotation Rz(yaw) Ry(pitch) Rx(roll) of ZYX Euler angles (roll, pitch, yaw; radians),
/// and back (pitch in [-90, 90] deg; at +-90 deg the yaw takes the whole turn).
[[nodiscard]] Eigen::Matrix3d rotation_from_euler(const Eigen::Vector3d& rpy);
[[nodiscard]] Eigen::Vector3d euler_from_rotation(const Eigen::Matrix3d& r);

/// WGS-84 geodetic (degrees, metres) to earth-centred, earth-fixed metres.
[[nodiscard]] Eigen::Vector3d ecef_from_geodetic(double lat_deg, double lon_deg, double height_m);

/// ZYX Euler angles (roll, pitch, yaw; radians) of a body in an east-north-up frame with
/// x forward, y left, z up body axes (an Xsens MTi's ENU output) -> the same body in NWU:
/// the frames differ by a turn of 90 deg about up, so only the yaw changes.
[[nodiscard]] Eigen::Vector3d nwu_euler_from_enu(const Eigen::Vector3d& rpy_enu);
/// ... from a north-east-down frame with x forward, y right, z down body axes (aviation,
/// Xsens NED): both frames turn by 180 deg about north / forward, so pitch and yaw change sign.
[[nodiscard]] Eigen::Vector3d nwu_euler_from_ned(const Eigen::Vector3d& rpy_ned);
/// A course over ground (degrees clockwise from true north, as NMEA RMC gives it) as a yaw in
/// NWU (radians counter-clockwise from north, in (-pi, pi]).
[[nodiscard]] double nwu_yaw_from_course_deg(double course_deg);

}  // namespace terraind::egomotion
