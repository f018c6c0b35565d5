// planner:, can:, gpio:, safety: sections (owned by the grid-to-wheels area).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace terraind::config {

struct PlannerConfig {
  double wheelbase_m = 2.7;
  double width_m = 1.8;
  double length_m = 4.5;
  double max_steering_deg = 30.0;
  double safety_distance_m = 0.5;     ///< corridor half-width margin d (thesis 4.7)
  int templates_per_band = 31;
  std::string goal = "heading:0";     ///< heading:DEG | point:X,Y (robot frame, m)
  // three speed bands (thesis 4.7: "around 30 spline templates ... for three speed intervals")
  double slow_speed_mps = 1.5;
  double medium_speed_mps = 3.0;
  double fast_speed_mps = 5.0;
  double slow_length_m = 8.0;         ///< template length per band
  double medium_length_m = 12.0;
  double fast_length_m = 18.0;
  double max_lateral_accel_mps2 = 2.0;
  int heading_bins = 36;              ///< start headings of chained templates
  int chain_candidates = 8;
  double cost_street = 1.0;           ///< per metre; Street < Rough < Unknown
  double cost_rough = 3.0;
  double cost_unknown = 6.0;
  double max_unknown_share = 0.5;     ///< a corridor more Unknown than this is no path
  double smoothness_per_deg = 0.1;
  double band_penalty = 2.0;
  double inject_delay_ms = 0.0;       ///< fault injection: extra time spent per plan (tests)
  // moving objects (tracking.enabled): templates meeting their predicted paths are refused
  bool avoid_moving = true;
  double moving_horizon_s = 3.0;      ///< predictions used this far ahead
  double moving_time_margin_s = 0.5;  ///< the robot's and the object's passage this far apart
  double moving_sigmas = 0.0;         ///< objects grown by this many sd of their predicted place
  double moving_clearance_m = 2.0;    ///< passing closer than this (beyond the reach) costs more
  double moving_clearance_cost = 10.0;  ///< ... up to this for a whole template at a gap of 0
};

struct CanConfig {
  std::string backend = "log";        ///< socketcan | log | socket
  std::string interface = "can0";
  std::filesystem::path log_path = "commands.log";
  std::string socket_address = "127.0.0.1:29536";  ///< for backend: socket (UDP)
  std::uint32_t drive_command_id = 0x100;
  std::uint32_t status_id = 0x101;
  int drive_command_data_id = -1;     ///< E2E data id; -1 = the CAN id
  int status_data_id = -1;
  double period_ms = 0.0;             ///< command period while no scans arrive; 0 = the scan period
};

struct GpioConfig {
  std::string backend = "none";       ///< gpiod | file | none
  std::string chip = "gpiochip0";
  std::string estop_line;             ///< line name of the e-stop input (active = stop)
  std::string system_ok_line;         ///< line name of the system-OK output
  std::string speed_pulse_line;       ///< optional radar ground-speed pulse input
  std::filesystem::path file_dir;     ///< for backend: file
  bool estop_active_low = false;      ///< e-stop pressed reads 0
  bool system_ok_active_low = false;
};

struct SafetyConfig {
  double lidar_timeout_s = 0.3;       ///< stop when the newest scan is older than this
  double plan_timeout_s = 0.3;        ///< stop when the newest plan is older than this
  int max_consecutive_misses = 3;     ///< stop after more deadline misses in a row
  double resume_after_s = 1.0;        ///< fresh data needed this long before driving again
};

}  // namespace terraind::config
