// The whole configuration of terraind: plain structs with defaults (STYLE.md habit 7).
// Only this library reads YAML; every other library receives these values.
// Each section has its own header, owned by the area it configures.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "terraind/config/daemon_section.hpp"
#include "terraind/config/egomotion_section.hpp"
#include "terraind/config/lidar_section.hpp"
#include "terraind/config/terrain_section.hpp"
#include "terraind/config/tracking_section.hpp"
#include "terraind/config/vehicle_section.hpp"

namespace terraind::config {

/// Start-up error: names the file, line, key and what is wrong.
struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Config {
  std::filesystem::path file;        ///< the file it was read from (for messages)
  LidarConfig lidar;                 ///< lidar: sensor, calibration, address, mounting pose
  GridConfig grid;                   ///< grid: size and resolution (thesis 4.3.1)
  FeaturesConfig features;           ///< features: per-cell feature extraction (4.3.2)
  MrfConfig mrf;                     ///< mrf: energy weights and sampler schedule (4.3.4, 4.4.1)
  EgomotionConfig egomotion;         ///< egomotion: motion between scans, carry-over (4.5)
  TrackingConfig tracking;           ///< tracking: moving objects, trails, their prior (ch. 5-6)
  ModelConfig model;                 ///< model: the trained feature model file
  PlannerConfig planner;             ///< planner: robot geometry, templates, goal (4.7)
  CanConfig can;                     ///< can: vehicle bus back-end and frame ids
  GpioConfig gpio;                   ///< gpio: e-stop, system-OK, ground-speed lines
  SafetyConfig safety;               ///< safety: staleness timeouts, stop rules
  ThreadsConfig threads;             ///< threads: priorities, affinity, mlockall
  PipelineConfig pipeline;           ///< pipeline: deadline, ring sizes
  StatusConfig status;               ///< status: metrics/status endpoint, grid publisher
  LogConfig log;                     ///< log: level
};

/// Reads and validates FILE, then applies `key.path=value` overrides (as from --set).
/// Unknown keys, wrong types, out-of-range values and syntax errors throw ConfigError
/// naming the key and the file line. Relative paths resolve against FILE's directory.
Config load_file(const std::filesystem::path& file, const std::vector<std::string>& overrides = {});

/// Same, from a YAML text (`origin` names it in messages; relative paths resolve against
/// `base_dir`).
Config load_string(const std::string& yaml, const std::string& origin,
                   const std::filesystem::path& base_dir,
                   const std::vector<std::string>& overrides = {});

}  // namespace terraind::config
