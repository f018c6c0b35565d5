// egomotion: section.
#include "reader.hpp"

#include <algorithm>
#include <array>

namespace terraind::config::detail {

namespace {

/// The rates a termios tty can be set to (Linux, above 1200).
void check_baud(MapReader& r, int baud) {
  static constexpr std::array<int, 21> kRates = {1200,   2400,    4800,    9600,    19200,   38400,  57600,
                                                 115200, 230400,  460800,  500000,  576000,  921600, 1000000,
                                                 1152000, 1500000, 2000000, 2500000, 3000000, 3500000, 4000000};
  if (std::find(kRates.begin(), kRates.end(), baud) == kRates.end()) {
    r.fail("baud", "not a rate a serial port can be set to (1200, 2400, ... 115200, 230400, ... 4000000)");
  }
}

}  // namespace

void parse_egomotion(MapReader& root, Config& c) {
  MapReader r = root.sub("egomotion");
  auto& e = c.egomotion;
  r.get_enum("source", e.source, {"none", "icp"});
  r.get("carry_over", e.carry_over);
  r.get("carry_weight", e.carry_weight, 0.0, 100.0);
  r.get("carry_max_age_scans", e.carry_max_age_scans, 1, 250);
  r.get("max_gap_s", e.max_gap_s, 0.01, 60.0);
  r.get("max_step_m", e.max_step_m, 0.01, 100.0);
  r.get("max_step_deg", e.max_step_deg, 0.01, 180.0);
  r.get("max_rms_m", e.max_rms_m, 0.01, 10.0);
  r.get("min_match_fraction", e.min_match_fraction, 0.0, 1.0);
  r.get("band_min_m", e.band_min_m, 0.0, 10.0);
  r.get("band_max_m", e.band_max_m, 0.0, 10.0);
  r.get("max_range_m", e.max_range_m, 5.0, 200.0);
  r.require(e.band_max_m > e.band_min_m, "band_max_m", "must exceed band_min_m");
  r.get_enum("guess", e.guess, {"previous", "ekf"});
  r.get("ring_slots", e.ring_slots, 16, 1 << 20);
  r.get("lidar_gps", e.lidar_gps);
  r.get("radar_pulses_per_m", e.radar_pulses_per_m, 0.0, 1e6);
  r.get("radar_window_s", e.radar_window_s, 0.01, 10.0);
  r.get("radar_sigma_mps", e.radar_sigma_mps, 0.001, 100.0);
  {
    MapReader m = r.sub("imu");
    m.get("device", e.imu.device);
    if (m.get("baud", e.imu.baud, 1200, 4000000)) check_baud(m, e.imu.baud);
    m.get("required", e.imu.required);
    m.get("sigma_tilt_deg", e.imu.sigma_tilt_deg, 0.001, 45.0);
    m.get("sigma_yaw_deg", e.imu.sigma_yaw_deg, 0.0, 180.0);
    m.get("gnss", e.imu.gnss);
    m.get("sigma_gnss_m", e.imu.sigma_gnss_m, 0.01, 1000.0);
    if (m.get("mount_rpy_deg", e.imu.mount_rpy_deg, -180.0, 180.0) && e.imu.mount_rpy_deg.size() != 3) {
      m.fail("mount_rpy_deg", "expected [roll, pitch, yaw] (3 numbers)");
    }
    m.finish();
  }
  {
    MapReader m = r.sub("gps");
    m.get("device", e.gps.device);
    if (m.get("baud", e.gps.baud, 1200, 4000000)) check_baud(m, e.gps.baud);
    m.get("required", e.gps.required);
    m.get("uere_m", e.gps.uere_m, 0.01, 1000.0);
    m.get("sigma_speed_mps", e.gps.sigma_speed_mps, 0.001, 100.0);
    m.get("sigma_course_deg", e.gps.sigma_course_deg, 0.01, 180.0);
    m.get("min_course_speed_mps", e.gps.min_course_speed_mps, 0.0, 100.0);
    m.finish();
  }
  {
    MapReader m = r.sub("ekf");
    m.get("position_noise_m", e.ekf.position_noise_m, 0.0, 100.0);
    m.get("accel_noise_mps2", e.ekf.accel_noise_mps2, 0.001, 100.0);
    m.get("gyro_noise_rad_s", e.ekf.gyro_noise_rad_s, 1e-6, 10.0);
    m.get("max_input_age_s", e.ekf.max_input_age_s, 0.01, 60.0);
    m.finish();
  }
  if (e.guess == "ekf") {
    r.require(e.source == "icp", "guess", "ekf needs source: icp (the EKF's guess is where the ICP starts)");
    r.require(!(e.imu.device.empty() && e.gps.device.empty() && !e.lidar_gps && e.radar_pulses_per_m <= 0.0),
              "guess", "ekf needs an input: set imu.device, gps.device, lidar_gps or radar_pulses_per_m");
  }
  r.require(!(e.radar_pulses_per_m > 0.0 && (c.gpio.speed_pulse_line.empty() || c.gpio.backend == "none")),
            "radar_pulses_per_m", "needs the pulses: gpio.backend and gpio.speed_pulse_line");
  r.require(!(e.lidar_gps && c.lidar.position_port == 0), "lidar_gps",
            "needs lidar.position_port (the position packets' port; 0 turns them off)");
  r.finish();
}

}  // namespace terraind::config::detail
