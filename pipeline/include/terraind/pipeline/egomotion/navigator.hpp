// The EKF (ekf.hpp) as the daemon runs it: measurements from the IMU and GPS readers, stamped
// on the host clock, go in; at each scan stamp the sensor's motion since the previous scan
// comes out, as the guess the scan matcher's ICP starts from (thesis 4.5: "the extended Kalman
// filter prediction ... further refined" by ICP).
//
// Plain values only: the readers (daemon) turn Xbus and NMEA messages into NavMeasurements
// and pass them through SPSC rings; the consumer feeds them here in time order.
#pragma once

#include <array>
#include <cstdint>

#include "terraind/pipeline/egomotion/ekf.hpp"
#include "terraind/pipeline/egomotion/geodetic.hpp"
#include "terraind/pipeline/egomotion/icp2d.hpp"

namespace terraind::egomotion {

enum class NavKind : std::uint8_t {
  Rates,     ///< v: body rates of turn (rad/s, x forward y left z up)
  Attitude,  ///< v: roll, pitch, yaw (rad, NWU); sigma: tilt; sigma2: yaw (<= 0: yaw unused)
  Speed,     ///< v[0]: ground speed (m/s, a magnitude: see Navigator); sigma
  Course,    ///< v[0]: course over ground as an NWU yaw (rad); sigma
  Fix,       ///< v: latitude, longitude (deg), height (m); sigma: horizontal; sigma2: vertical (<= 0: unused)
};
const char* to_string(NavKind k);

struct NavMeasurement {
  NavKind kind = NavKind::Rates;
  std::int64_t t_ns = 0;  ///< host clock (CLOCK_MONOTONIC in the daemon), as ClockAnchor maps it
  std::array<double, 3> v{};
  double sigma = 0.0;
  double sigma2 = 0.0;
};

/// Maps a device's own clock (an IMU's sample counter, a GPS fix's time of day) onto the host
/// clock from the arrival times of its messages. A message never arrives before it was made,
/// so host - device is least for the least delayed message: the offset is the running minimum
/// of arrival - device time, allowed to rise by `drift` (seconds per second: the two crystals'
/// difference) so that it follows a slow drift. The device's steps between messages are kept
/// exactly, whatever bursts the serial driver delivers them in. A device clock that wraps
/// (`period_ns`: 2^32 ticks of a counter, a day for a time of day) is unwrapped. A sample
/// stamped up to `max_back_ns` before the last one is mapped as it is (out of order); one
/// further back (a device reset) starts the anchor again.
class ClockAnchor {
 public:
  explicit ClockAnchor(std::int64_t period_ns = 0, double drift = 1e-4, std::int64_t max_back_ns = 1'000'000'000)
      : period_ns_(period_ns), drift_(drift), max_back_ns_(max_back_ns) {}
  /// The host time of a device time that arrived at `arrival_ns`; never later than arrival.
  [[nodiscard]] std::int64_t host_time(std::int64_t device_ns, std::int64_t arrival_ns);
  [[nodiscard]] std::uint64_t restarts() const { return restarts_; }

 private:
  std::int64_t period_ns_;
  double drift_;
  std::int64_t max_back_ns_;
  bool started_ = false;
  std::int64_t last_raw_ = 0, device_ = 0, offset_ = 0;
  std::uint64_t restarts_ = 0;
};

/// A ground-speed sensor's pulses (a radar such as the thesis' Speed Wedge SW01, on a GPIO line
/// whose edges the back-end counts) -> speed: the pulses over a window of at least `window_s`,
/// `pulses_per_m` of them a metre, two edges a pulse. A counter that goes back starts again.
class PulseSpeed {
 public:
  PulseSpeed(double pulses_per_m, double window_s) : pulses_per_m_(pulses_per_m), window_ns_(static_cast<std::int64_t>(window_s * 1e9)) {}
  /// The edges counted so far at `t_ns`; true and the speed when a window is complete.
  bool update(std::uint64_t edges, std::int64_t t_ns, double& speed_mps);

 private:
  double pulses_per_m_;
  std::int64_t window_ns_;
  bool started_ = false;
  std::uint64_t edges0_ = 0;
  std::int64_t t0_ns_ = 0;
};

struct NavigatorConfig {
  EkfConfig ekf;
  /// The sensor's planar pose on the vehicle (lidar.mount x, y, yaw): the vehicle's motion is
  /// turned into the sensor's.
  Pose2d mount;
  /// The guess is given only while the filter's newest input is at most this old at the scan
  /// stamp (a silent IMU or GPS: back to the scan matcher's own guess).
  double max_input_age_s = 1.5;
};

/// Driving backwards. GPS speed over ground and a radar's pulses are magnitudes, and a GPS
/// course is the direction of travel, not the vehicle's heading: reversing, it lies half a turn
/// from the heading. Taken as they come, the filter would refuse the courses, then (after
/// EkfConfig::reinitialise_after of them) turn its yaw half a turn, and drive on forwards. So a
/// course more than 100 deg from the filter's yaw (known from an earlier course or the IMU, and
/// carried by the gyro) says the vehicle reverses; one within 80 deg that it drives forwards;
/// in between the direction stays. While reversing, courses go in turned by half a turn and
/// speeds with a minus sign. A vehicle cannot turn round between two courses (1 Hz), so a jump
/// of half a turn is a change of direction, not a turn. Until the yaw is known, forwards.
class Navigator {
 public:
  explicit Navigator(const NavigatorConfig& config);

  /// One measurement, in time order (older than the filter: Stale, counted by the filter). A
  /// course before the speed of the same stamp (so that the speed takes its direction).
  EkfStatus feed(const NavMeasurement& m);
  /// Predicts (a copy of the filter) to the scan stamp; true and the sensor's motion since the previous scan's stamp
  /// (previous_from_current, as the scan matcher takes it) where the filter can tell it: it has
  /// a speed (a speed measurement, or two fixes), fresh input, and a previous scan stamp.
  bool motion_to_scan(std::int64_t scan_ns, Pose2d& previous_from_current);
  /// Forgets the previous scan stamp (after a gap in the scans); the filter goes on.
  void forget_scan() { have_scan_pose_ = false; }

  [[nodiscard]] const Ekf& ekf() const { return ekf_; }
  [[nodiscard]] std::uint64_t guesses() const { return guesses_; }
  /// Driving backwards, by the last decisive course; and how often the direction changed.
  [[nodiscard]] bool reversing() const { return reversing_; }
  [[nodiscard]] std::uint64_t direction_changes() const { return direction_changes_; }

 private:
  /// Decides the direction of travel from a course (see above); the course as a yaw.
  double directed_course(double course_rad);

  NavigatorConfig config_;
  Ekf ekf_;
  Ekf ahead_;  ///< the filter predicted to the scan (a copy: no allocation)
  LocalFrame frame_;
  std::int64_t last_input_ns_ = 0;
  bool have_input_ = false;
  Pose2d scan_pose_;
  std::uint64_t scan_pose_restarts_ = 0;  ///< the filter's restarts when scan_pose_ was taken
  bool have_scan_pose_ = false;
  std::uint64_t guesses_ = 0;
  bool reversing_ = false;
  std::uint64_t direction_changes_ = 0;
};

}  // namespace terraind::egomotion
