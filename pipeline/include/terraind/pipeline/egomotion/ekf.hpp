// The egomotion EKF of thesis 4.5 (eq. 4.6-4.7): the vehicle's position, speed and attitude in
// a local north-west-up frame, predicted from the IMU's rates of turn and corrected by the
// measurements the vehicle has: IMU attitude, GPS position and course over ground, ground
// speed (radar, wheel odometry or GPS). sensor_motion() turns its poses at two scan stamps
// into the motion in the form the scan matcher's ICP takes as its guess (scan_matcher.hpp).
//
// State mu = (x, y, z, v, roll, pitch, yaw) (eq. 4.6): metres in the local NWU frame
// (geodetic.hpp), v the speed along the vehicle's x axis, angles in radians as ZYX Euler
// angles of the vehicle (REP-103 body axes: x forward, y left, z up) in that frame.
//
// Fixed-size Eigen matrices only: nothing allocates after construction (STYLE.md habit 2).
// Every measurement is checked (finite, not older than the filter, a positive sigma) and
// gated by its innovation (chi-square, p = 0.001); what is refused is counted per kind.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>

#include "terraind/pipeline/egomotion/icp2d.hpp"

namespace terraind::egomotion {

/// Indices into the state vector (eq. 4.6).
enum StateIndex : int { kX = 0, kY, kZ, kV, kRoll, kPitch, kYaw, kStateSize };

using EkfState = Eigen::Matrix<double, kStateSize, 1>;
using EkfCovariance = Eigen::Matrix<double, kStateSize, kStateSize>;

struct EkfConfig {
  /// Process noise, as the standard deviation each quantity gains over one second of
  /// prediction (random walks: the variance grows with dt):
  double position_noise_m = 0.05;     ///< model error of eq. 4.7 (slip, the lever arm)
  double accel_noise_mps2 = 1.0;      ///< the speed: accelerations the model does not know
  double gyro_noise_rad_s = 0.005;    ///< the angles, through the rates of turn (angle random walk)
  /// Without fresh rates of turn (no IMU, or its last sample older than rate_timeout_s) the
  /// angles are held, and may change by this much per second unseen: a car turns at up to
  /// about 0.5 rad/s.
  double unmeasured_turn_rate_rad_s = 0.5;
  double unmeasured_tilt_rate_rad_s = 0.1;  ///< likewise roll and pitch
  double rate_timeout_s = 0.2;
  /// A quantity whose first measurement has not come yet starts with this uncertainty.
  double initial_speed_sigma_mps = 10.0;
  /// After this many fixes in a row refused by the gate, a measurement kind re-initialises its
  /// part of the state from the next one (a GPS that jumped back after an outage, an
  /// attitude reference realigned), counted in EkfInputCounts::reinitialised.
  int reinitialise_after = 5;
  /// Pitch beyond this (from level) is refused: the Euler rates are singular at 90 deg.
  double max_pitch_rad = 1.2;
  /// Inputs beyond what a ground vehicle and its sensors can report are refused as Invalid (a
  /// corrupted value that passed its checksum must not overflow the state): rates of turn
  /// (a gyro's range: 2000 deg/s), speeds, positions from the local origin, sigmas.
  double max_rate_rad_s = 35.0;
  double max_speed_mps = 150.0;
  double max_position_m = 1e7;
  double max_sigma = 1e6;
  /// A silence longer than this between inputs starts the filter again (reset, counts kept):
  /// what it held is too old to predict from.
  double max_gap_s = 10.0;
};

/// What became of one input.
enum class EkfStatus : std::uint8_t {
  Accepted,       ///< used (a first measurement initialises its part of the state)
  Reinitialised,  ///< used to re-initialise its part after reinitialise_after refusals
  Gated,          ///< innovation beyond the chi-square gate: not used
  Stale,          ///< older than the filter's time: not used (the filter does not go back)
  Invalid,        ///< not finite, a sigma not positive, beyond the limits of EkfConfig
};
const char* to_string(EkfStatus s);

/// The kinds of input the filter counts separately.
enum class EkfInput : std::uint8_t { Rates, Speed, Attitude, Course, Position, kCount };
const char* to_string(EkfInput k);

struct EkfInputCounts {
  std::uint64_t accepted = 0;
  std::uint64_t reinitialised = 0;
  std::uint64_t gated = 0;
  std::uint64_t stale = 0;
  std::uint64_t invalid = 0;
  /// The count of one outcome.
  [[nodiscard]] std::uint64_t& of(EkfStatus s);
  [[nodiscard]] std::uint64_t of(EkfStatus s) const;
};

class Ekf {
 public:
  explicit Ekf(const EkfConfig& config = {});

  /// Forgets everything: the next inputs start the filter again.
  void reset();

  /// The IMU's rate of turn (body axes, rad/s) at time t: predicts to t with the rates held
  /// since the last sample (zero-order hold), then holds these.
  EkfStatus rates(std::int64_t t_ns, const Eigen::Vector3d& omega_body_rad_s);
  /// Ground speed along the vehicle's x axis (radar, odometry; GPS speed over ground).
  EkfStatus speed(std::int64_t t_ns, double v_mps, double sigma_mps);
  /// Attitude from the IMU's orientation output, in the NWU frame (geodetic.hpp converts
  /// an ENU or NED one). sigma_yaw_rad <= 0: the yaw is not used (an IMU whose heading is
  /// not referenced to north, or whose magnetometer is disturbed).
  EkfStatus attitude(std::int64_t t_ns, double roll_rad, double pitch_rad, double yaw_rad,
                     double sigma_tilt_rad, double sigma_yaw_rad);
  /// GPS course over ground as a yaw measurement (NWU: counter-clockwise from north). Only
  /// meaningful while the vehicle moves; the caller decides from the speed it reports.
  EkfStatus course(std::int64_t t_ns, double yaw_rad, double sigma_rad);
  /// GPS position in the local NWU frame. sigma_vertical_m <= 0: the height is not used.
  EkfStatus position(std::int64_t t_ns, const Eigen::Vector3d& nwu_m, double sigma_horizontal_m,
                     double sigma_vertical_m);
  /// Predicts to t with the rates held (what a scan stamp asks for); Stale if t is older.
  EkfStatus predict_to(std::int64_t t_ns);

  /// Which parts of the state have been measured since the filter (re)started: until then
  /// those parts carry their initial uncertainty. fixes(): position fixes taken since.
  [[nodiscard]] bool position_known() const { return position_known_; }
  [[nodiscard]] bool speed_known() const { return speed_known_; }
  [[nodiscard]] bool yaw_known() const { return yaw_known_; }
  [[nodiscard]] int fixes() const { return fixes_; }
  [[nodiscard]] std::int64_t time_ns() const { return t_ns_; }
  [[nodiscard]] const EkfState& state() const { return x_; }
  [[nodiscard]] const EkfCovariance& covariance() const { return p_; }
  /// The dead-reckoned pose: the predictions alone (eq. 4.7) added up in a frame of their own,
  /// each step along the odometry's own heading, which only the rates turn. Updates change the
  /// speed and rates the next steps use, but never move it: a GPS fix that pulls the state 4 m
  /// does not appear as 4 m of motion between two scans. What the scan-to-scan motion is made of
  /// (the thesis' "estimate of the robot's motion between two subsequent time steps").
  [[nodiscard]] const Pose2d& odometry() const { return odometry_; }
  [[nodiscard]] const EkfInputCounts& counts(EkfInput k) const {
    return counts_[static_cast<std::size_t>(k)];
  }
  [[nodiscard]] const EkfConfig& config() const { return config_; }
  /// Whether an input at t would start the filter again (a silence longer than max_gap_s).
  [[nodiscard]] bool restarts_at(std::int64_t t_ns) const {
    return started_ && t_ns >= t_ns_ && static_cast<double>(t_ns - t_ns_) * 1e-9 > config_.max_gap_s;
  }
  /// Times a silence longer than max_gap_s started the filter again.
  [[nodiscard]] std::uint64_t restarts() const { return restarts_; }

 private:
  /// Starts the clock at t (the first input), or predicts to t; Stale if t is older.
  EkfStatus advance(std::int64_t t_ns);
  void predict(double dt_s);
  /// A direct measurement z (sigma per component) of the state components idx: gated and
  /// used, or, where that part is not known yet, taken as it is (its first measurement).
  template <int M>
  EkfStatus measure(EkfInput kind, const std::array<int, static_cast<std::size_t>(M)>& idx, const Eigen::Matrix<double, M, 1>& z,
                    const Eigen::Matrix<double, M, 1>& sigma, bool known);
  /// Sets the components idx to z with variance sigma^2 and no correlation with the rest.
  template <int M>
  void initialise(const std::array<int, static_cast<std::size_t>(M)>& idx, const Eigen::Matrix<double, M, 1>& z,
                  const Eigen::Matrix<double, M, 1>& sigma);
  /// A measurement of one state component (speed, course): checked, then measure<1>.
  EkfStatus scalar(EkfInput kind, int index, std::int64_t t_ns, double z, double sigma, bool& known);
  void wrap_angles();
  [[nodiscard]] bool sigma_ok(double sigma) const;
  EkfStatus count(EkfInput kind, EkfStatus s) {
    ++counts_[static_cast<std::size_t>(kind)].of(s);
    return s;
  }

  EkfConfig config_;
  EkfState x_;
  EkfCovariance p_;
  std::int64_t t_ns_ = 0;
  Pose2d odometry_;
  bool started_ = false;
  bool position_known_ = false, speed_known_ = false, tilt_known_ = false, yaw_known_ = false;
  int fixes_ = 0;
  Eigen::Vector3d omega_ = Eigen::Vector3d::Zero();
  std::int64_t omega_t_ns_ = 0;
  bool have_omega_ = false;
  std::array<int, static_cast<std::size_t>(EkfInput::kCount)> refused_in_a_row_{};
  std::array<EkfInputCounts, static_cast<std::size_t>(EkfInput::kCount)> counts_{};
  std::uint64_t restarts_ = 0;
};

/// ZYX Euler angle rates (roll, pitch, yaw per second) of body rates omega at attitude
/// (roll, pitch): the kinematics behind eq. 4.7's angle rows.
[[nodiscard]] Eigen::Vector3d euler_rates(double roll_rad, double pitch_rad, const Eigen::Vector3d& omega_body);

/// The motion of the sensor between two vehicle poses (Ekf::odometry()), as the scan matcher
/// takes it: maps a point of the current scan's (levelled) sensor frame into the previous
/// scan's. `mount` is the sensor's planar pose on the vehicle (lidar.mount x, y, yaw).
[[nodiscard]] Pose2d sensor_motion(const Pose2d& previous_vehicle, const Pose2d& current_vehicle,
                                   const Pose2d& mount);

}  // namespace terraind::egomotion
