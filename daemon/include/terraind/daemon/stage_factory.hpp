// Wires the capability areas' code into the pipeline's stages (stages.hpp).
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "terraind/config/config.hpp"
#include "terraind/daemon/nav_readers.hpp"
#include "terraind/daemon/stages.hpp"
#include "terraind/hal/velodyne/sensor.hpp"

namespace terraind::daemon {

struct StageOptions {
  std::uint64_t seed = 1;          ///< sampler seed (mrf.seed, or --seed in replay)
  bool replay = false;             ///< command stage writes the capture's clock
  std::filesystem::path command_log;  ///< replay: commands.log in --out (can-utils log)
  /// Sensor recognised from the capture (replay with lidar.sensor: auto); Unknown otherwise.
  hal::velodyne::SensorModel detected_model = hal::velodyne::SensorModel::Unknown;
  /// The scans arrive as points (replay --scans), not as packets: with lidar.sensor auto and
  /// nothing to tell the sensor (no calibration), there is no decoder instead of an error
  /// (an Ouster's or any other lidar's scans in KITTI layout).
  bool points_input = false;
  /// The navigation readers' rings (run with egomotion.imu / gps devices; nav_readers.hpp):
  /// the egomotion thread drains them into the EKF. They outlive the stages.
  std::vector<NavRing*> nav_rings;
};

/// Throws std::runtime_error (start-up tier) naming what could not be set up.
Stages make_stages(const config::Config& cfg, const StageOptions& opt);

}  // namespace terraind::daemon
