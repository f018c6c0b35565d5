// egomotion: section: the motion between scans and what it carries over (thesis 4.5).
#pragma once

#include <string>
#include <vector>

namespace terraind::config {

/// egomotion.imu: an Xsens MTi on a serial port (Xbus, MTData2 with RateOfTurn and
/// EulerAngles or Quaternion; docs/sources.md, docs/egomotion.md "In the daemon").
struct ImuConfig {
  std::string device;            ///< tty path (/dev/ttyUSB0, /dev/serial/by-id/...); empty: none
  int baud = 115200;
  /// true: a device missing at start-up stops the start-up; false: the daemon starts without
  /// it and opens it once it appears (as it does for a device lost later).
  bool required = true;
  double sigma_tilt_deg = 0.5;   ///< of its roll and pitch
  double sigma_yaw_deg = 0.0;    ///< of its yaw; 0: the yaw is not used (no north reference)
  bool gnss = false;             ///< an MTi-G's own LatLon + height as GPS fixes
  double sigma_gnss_m = 2.0;     ///< of those fixes, horizontal (vertical: twice)
  /// The IMU's orientation on the vehicle (roll, pitch, yaw; ZYX): its rates and attitude are
  /// turned into the vehicle's axes (x forward, y left, z up).
  std::vector<double> mount_rpy_deg{0.0, 0.0, 0.0};
};

/// egomotion.gps: an NMEA 0183 receiver on a serial port (GGA fixes, RMC speed and course).
struct GpsConfig {
  std::string device;            ///< tty path; empty: none
  int baud = 9600;
  bool required = true;          ///< as ImuConfig::required
  double uere_m = 3.0;           ///< a fix's horizontal sigma = uere_m * HDOP (2 * uere_m without one)
  double sigma_speed_mps = 0.3;
  double sigma_course_deg = 3.0;
  double min_course_speed_mps = 2.0;  ///< below this the course over ground is not used
};

/// egomotion.ekf: the filter's process noise (ekf.hpp EkfConfig) and when its guess is used.
struct EkfSectionConfig {
  double position_noise_m = 0.05;
  double accel_noise_mps2 = 1.0;
  double gyro_noise_rad_s = 0.005;
  double max_input_age_s = 1.5;  ///< newest input older than this at a scan: no EKF guess (a 1 Hz GPS alone: 1 s)
};

struct EgomotionConfig {
  /// none: every scan is classified on its own; icp: scan-to-scan 2D ICP on virtual scans
  /// (the motion the grid memory is moved by).
  std::string source = "none";
  /// Carry the classification over to cells the next scans do not see (thesis 4.5, Fig. 4.9).
  bool carry_over = true;
  double carry_weight = 2.0;      ///< the carry-over term's weight (mrf::Problem::carry_weight)
  int carry_max_age_scans = 5;    ///< a cell not seen for longer is forgotten
  /// Scans further apart than this (or a clock that went back) start afresh: no registration
  /// across the gap, the memory forgotten.
  double max_gap_s = 0.5;
  /// Registered motions beyond these between two scans are refused (memory forgotten).
  double max_step_m = 5.0;
  double max_step_deg = 20.0;
  double max_rms_m = 0.3;
  double min_match_fraction = 0.5;
  /// The virtual scan's target band above the local ground (thesis: 0.5-2.0 m).
  double band_min_m = 0.5;
  double band_max_m = 2.0;
  double max_range_m = 60.0;
  /// Where the ICP starts: previous (the previous scan pair's motion: constant velocity) or
  /// ekf (the EKF's prediction from the IMU and GPS below, thesis 4.5; the previous motion
  /// while the EKF cannot tell).
  std::string guess = "previous";
  ImuConfig imu;
  GpsConfig gps;
  /// The $GPRMC sentences in the lidar's position packets (an HDL-32E or VLP-16 with a GPS
  /// receiver attached, lidar.position_port) as GPS input: speed, course and position, with
  /// gps.* sigmas. Live (run) and from captures (replay --pcap).
  bool lidar_gps = false;
  /// The ground-speed radar's pulses on gpio.speed_pulse_line as speed input (run only):
  /// pulses per metre (0: not used), the window they are counted over, the speed's sigma.
  double radar_pulses_per_m = 0.0;
  double radar_window_s = 0.2;
  double radar_sigma_mps = 0.1;
  EkfSectionConfig ekf;
  int ring_slots = 1024;  ///< measurements from each serial reader to the egomotion thread
};

}  // namespace terraind::config
