// Config validation: a table of bad files, each with the message it must produce (the key,
// the file and the line), bad --set overrides, and the shipped examples loading cleanly.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "terraind/config/config.hpp"
#include "terraind/daemon/terrain_setup.hpp"
#include "test_data.hpp"

using terraind::config::Config;
using terraind::config::ConfigError;

namespace {

struct BadCase {
  const char* name;
  const char* yaml;
  std::vector<std::string> overrides;
  std::vector<std::string> expect;  ///< every one of these must appear in the message
};

// Readable names in test listings (instead of the bytes of the struct).
void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

std::string message_of(const std::string& yaml, const std::vector<std::string>& overrides) {
  // Written to a real file so that load_file (what `terraind run` calls) is what is tested.
  const auto dir = std::filesystem::temp_directory_path() /
                   ("terraind-cfg-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto file = dir / "bad.yaml";
  {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out << yaml;
  }
  std::string message = "<no error>";
  try {
    (void)terraind::config::load_file(file, overrides);
  } catch (const ConfigError& e) {
    message = e.what();
  }
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);  // one folder per test process, gone after each case
  return message;
}

const std::vector<BadCase>& bad_cases() {
  static const std::vector<BadCase> cases = {
      {"unknown_top_level_key", "lidar:\n  port: 2368\nbogus: 1\n", {},
       {"bad.yaml:3", "unknown key 'bogus'"}},
      {"unknown_nested_key", "lidar:\n  sensor: hdl32e\n  prot: 2368\n", {},
       {"bad.yaml:3", "unknown key 'lidar.prot'"}},
      {"unknown_key_deep", "pipeline:\n  stage_budget:\n    decod_ms: 5\n", {},
       {"bad.yaml:3", "unknown key 'pipeline.stage_budget.decod_ms'"}},
      {"wrong_type_integer", "lidar:\n  port: abc\n", {},
       {"bad.yaml:2", "key 'lidar.port'", "expected an integer, got 'abc'"}},
      {"wrong_type_number", "\ngrid:\n  size_m: [60]\n", {},
       {"bad.yaml:3", "key 'grid.size_m'", "expected a number"}},
      {"wrong_type_bool", "threads:\n  mlockall: maybe\n", {},
       {"bad.yaml:2", "key 'threads.mlockall'", "expected true or false, got 'maybe'"}},
      {"wrong_type_mapping", "status: 5\n", {}, {"bad.yaml:1", "key 'status'", "expected a mapping"}},
      {"out_of_range", "grid:\n  size_m: 500\n", {},
       {"bad.yaml:2", "key 'grid.size_m'", "out of range [20, 100]"}},
      {"out_of_range_priority", "threads:\n  perception_priority: 120\n", {},
       {"bad.yaml:2", "key 'threads.perception_priority'", "out of range [0, 99]"}},
      {"bad_enum", "can:\n  backend: usb\n", {},
       {"bad.yaml:2", "key 'can.backend'", "unknown value 'usb'", "socketcan, log, socket"}},
      {"bad_endpoint", "status:\n  address: localhost\n", {},
       {"bad.yaml:2", "key 'status.address'", "expected host:port"}},
      {"syntax_error_with_line", "lidar:\n  port: 2368\n  sensor: [hdl32e\ngrid:\n  size_m: 60\n",
       {}, {"bad.yaml:", "YAML syntax error"}},
      {"syntax_error_tab_line", "lidar:\n  port: 2368\n\tsensor: hdl32e\n", {},
       {"bad.yaml:3", "YAML syntax error"}},
      {"deadline_above_scan_period", "lidar:\n  rpm: 1200\npipeline:\n  deadline_ms: 67\n", {},
       {"bad.yaml:4", "key 'pipeline.deadline_ms'", "exceeds the scan period of 50 ms"}},
      {"set_deadline_above_scan_period", "lidar:\n  rpm: 1200\n", {"pipeline.deadline_ms=60"},
       {"(--set)", "key 'pipeline.deadline_ms'", "exceeds the scan period"}},
      {"set_unknown_key", "lidar:\n  port: 2368\n", {"lidar.prot=1"},
       {"(--set)", "unknown key 'lidar.prot'"}},
      {"set_wrong_type", "lidar:\n  port: 2368\n", {"lidar.port=abc"},
       {"(--set)", "key 'lidar.port'", "expected an integer, got 'abc'"}},
      {"set_out_of_range", "", {"lidar.port=70000"},
       {"(--set)", "key 'lidar.port'", "out of range [0, 65535]"}},
      {"set_without_equals", "", {"lidar.port"}, {"--set 'lidar.port'", "expected key.path=value"}},
      {"set_empty_component", "", {"lidar..port=1"}, {"empty component"}},
      {"set_into_scalar", "lidar:\n  port: 2368\n", {"lidar.port.x=1"},
       {"key 'lidar.port' is not a mapping"}},
      {"unknown_feature", "features:\n  set: [roughness, slope]\n", {},
       {"bad.yaml:2", "key 'features.set'", "unknown feature 'slope'", "area_top"}},
      {"too_many_features", "", {"features.set=[roughness, roughness, roughness, roughness, roughness, roughness, roughness, "
                                  "roughness, roughness, roughness, roughness, roughness, roughness]"},
       {"key 'features.set'", "expected 1 to 12 feature names"}},
      {"bad_egomotion_source", "egomotion:\n  source: gps\n", {},
       {"bad.yaml:2", "key 'egomotion.source'", "unknown value 'gps'", "none, icp"}},
      {"egomotion_band_inverted", "egomotion:\n  band_min_m: 1.5\n  band_max_m: 1.0\n", {},
       {"bad.yaml:3", "key 'egomotion.band_max_m'", "must exceed band_min_m"}},
      {"egomotion_unknown_key", "egomotion:\n  carry_age: 3\n", {},
       {"bad.yaml:2", "unknown key 'egomotion.carry_age'"}},
      {"set_egomotion_age_out_of_range", "", {"egomotion.carry_max_age_scans=0"},
       {"(--set)", "key 'egomotion.carry_max_age_scans'", "out of range [1, 250]"}},
      {"egomotion_ekf_guess_without_inputs", "egomotion:\n  source: icp\n  guess: ekf\n", {},
       {"bad.yaml:3", "key 'egomotion.guess'", "set imu.device, gps.device, lidar_gps or radar_pulses_per_m"}},
      {"egomotion_ekf_guess_without_icp", "egomotion:\n  guess: ekf\n  gps:\n    device: /dev/ttyUSB1\n", {},
       {"key 'egomotion.guess'", "needs source: icp"}},
      {"egomotion_imu_bad_baud", "egomotion:\n  imu:\n    baud: 100000\n", {},
       {"bad.yaml:3", "key 'egomotion.imu.baud'", "not a rate a serial port can be set to"}},
      {"egomotion_gps_required_not_bool", "egomotion:\n  gps:\n    required: sometimes\n", {},
       {"bad.yaml:3", "key 'egomotion.gps.required'"}},
      {"egomotion_imu_mount_needs_three", "egomotion:\n  imu:\n    mount_rpy_deg: [0, 90]\n", {},
       {"bad.yaml:3", "key 'egomotion.imu.mount_rpy_deg'", "3 numbers"}},
      {"egomotion_lidar_gps_without_position_port", "lidar:\n  position_port: 0\negomotion:\n  lidar_gps: true\n", {},
       {"bad.yaml:4", "key 'egomotion.lidar_gps'", "needs lidar.position_port"}},
      {"egomotion_radar_without_pulse_line", "egomotion:\n  radar_pulses_per_m: 40\n", {},
       {"bad.yaml:2", "key 'egomotion.radar_pulses_per_m'", "gpio.backend and gpio.speed_pulse_line"}},
      {"egomotion_gps_unknown_key", "egomotion:\n  gps:\n    hdop_scale: 2\n", {},
       {"bad.yaml:3", "unknown key 'egomotion.gps.hdop_scale'"}},
      {"set_egomotion_gps_uere_out_of_range", "", {"egomotion.gps.uere_m=0"},
       {"(--set)", "key 'egomotion.gps.uere_m'", "out of range"}},
      {"tracking_without_icp", "egomotion:\n  source: none\ntracking:\n  enabled: true\n", {},
       {"bad.yaml:4", "key 'tracking.enabled'", "needs egomotion.source: icp"}},
      {"tracking_heights_inverted", "tracking:\n  min_height_m: 1.0\n  max_height_m: 0.5\n", {},
       {"bad.yaml:3", "key 'tracking.max_height_m'", "must exceed min_height_m"}},
      {"tracking_unknown_key", "tracking:\n  max_speed: 3\n", {}, {"bad.yaml:2", "unknown key 'tracking.max_speed'"}},
      {"set_tracking_min_hits_out_of_range", "", {"tracking.min_hits=1"},
       {"(--set)", "key 'tracking.min_hits'", "out of range [2, 1000]"}},
      {"planner_avoid_moving_not_bool", "planner:\n  avoid_moving: sometimes\n", {},
       {"bad.yaml:2", "key 'planner.avoid_moving'", "expected true or false"}},
      {"planner_moving_horizon_out_of_range", "planner:\n  moving_horizon_s: 60\n", {},
       {"bad.yaml:2", "key 'planner.moving_horizon_s'", "out of range [0, 30]"}},
      {"set_planner_moving_sigmas_negative", "", {"planner.moving_sigmas=-1"},
       {"(--set)", "key 'planner.moving_sigmas'", "out of range [0, 10]"}},
      {"set_planner_moving_clearance_negative", "", {"planner.moving_clearance_m=-0.5"},
       {"(--set)", "key 'planner.moving_clearance_m'", "out of range [0, 20]"}},
      {"set_planner_moving_margin_out_of_range", "", {"planner.moving_time_margin_s=11"},
       {"(--set)", "key 'planner.moving_time_margin_s'", "out of range [0, 10]"}},
      {"tracking_too_many_prediction_steps", "tracking:\n  max_prediction_s: 30\n  prediction_step_s: 0.01\n", {},
       {"key 'tracking.prediction_step_s'", "at most 1000 steps"}},
      {"intensity_mismatch_unknown", "features:\n  intensity_mismatch: ignore\n", {},
       {"bad.yaml:2", "key 'features.intensity_mismatch'", "unknown value 'ignore'", "drop, keep, rescale"}},
      {"mrf_runs_zero", "mrf:\n  runs: 0\n", {}, {"bad.yaml:2", "key 'mrf.runs'", "out of range [1, 31]"}},
      {"set_mrf_runs_too_many", "", {"mrf.runs=32"}, {"(--set)", "key 'mrf.runs'", "out of range [1, 31]"}},
      {"mrf_pool_min_cells_negative", "mrf:\n  pool_min_cells: -1\n", {},
       {"bad.yaml:2", "key 'mrf.pool_min_cells'", "out of range [0, 1048576]"}},
      // yaml-cpp keeps both copies of a key and finds the first: the second must not vanish
      {"key_given_twice", "grid:\n  size_m: 60\n  size_m: 5000\n", {},
       {"bad.yaml:3", "key 'grid.size_m' given twice", "first on line 2"}},
      {"section_given_twice", "lidar:\n  port: 2368\nlidar:\n  prot: 1\n", {},
       {"bad.yaml:3", "key 'lidar' given twice", "first on line 1"}},
      {"second_document", "grid:\n  size_m: 60\n---\ngrid:\n  bogus: 1\n", {},
       {"bad.yaml:3", "a second YAML document"}},  // the line of its ---
      // text yaml-cpp's parser reads as endless empty documents (YAML::LoadAll would fill
      // memory; found by fuzz_config): refused at once
      {"stray_comma", " ,\n", {}, {"bad.yaml:1", "a second YAML document"}},
      // a misspelt key is named as such, not blamed on the default it left in place
      {"typo_beside_a_cross_check", "lidar:\n  rpm: 1200\npipeline:\n  deadlin_ms: 40\n", {},
       {"bad.yaml:4", "unknown key 'pipeline.deadlin_ms'"}},
      {"typo_beside_t_end", "mrf:\n  t_start: 0.01\n  t_edn: 0.005\n", {},
       {"bad.yaml:3", "unknown key 'mrf.t_edn'"}},
      {"typo_beside_speeds", "planner:\n  slow_speed_mps: 4\n  medium_sped_mps: 6\n", {},
       {"bad.yaml:3", "unknown key 'planner.medium_sped_mps'"}},
      {"cross_check_still_reported", "mrf:\n  t_start: 0.01\n  t_end: 0.05\n", {},
       {"key 'mrf.t_end'", "must not exceed t_start"}},
      // a leading zero is not octal: refused, as is a hex float
      {"leading_zero_port", "lidar:\n  port: 02370\n", {},
       {"bad.yaml:2", "key 'lidar.port'", "no leading zero", "'02370'"}},
      {"leading_zero_cpu", "threads:\n  rx_cpus: [0, 01]\n", {}, {"bad.yaml:2", "key 'threads.rx_cpus'"}},
      {"hex_float", "grid:\n  size_m: 0x1.4p4\n", {}, {"bad.yaml:2", "key 'grid.size_m'", "expected a number"}},
      {"key_without_value", "grid:\n  size_m:\n", {}, {"bad.yaml:2", "key 'grid.size_m'", "has no value"}},
      {"key_with_null", "grid:\n  cell_m: ~\n", {}, {"bad.yaml:2", "key 'grid.cell_m'", "has no value"}},
      {"feature_listed_twice", "features:\n  set: [roughness, roughness]\n", {},
       {"bad.yaml:2", "key 'features.set'", "'roughness' listed twice"}},
      // what start-up would refuse is refused when the configuration is read, naming the key
      {"set_lidar_address_not_ipv4", "", {"lidar.address=abc"}, {"key 'lidar.address'", "not an IPv4 address"}},
      {"lidar_source_address_short", "lidar:\n  source_address: 1.2.3\n", {},
       {"bad.yaml:2", "key 'lidar.source_address'", "not an IPv4 address"}},
      {"status_address_named_host", "status:\n  address: localhost:18099\n", {},
       {"bad.yaml:2", "key 'status.address'", "not an IPv4 address"}},
      {"set_can_socket_port_zero", "", {"can.backend=socket", "can.socket_address=127.0.0.1:0"},
       {"key 'can.socket_address'", "is 0"}},
      {"set_can_log_path_empty", "", {"can.backend=log", "can.log_path="}, {"key 'can.log_path'", "required with backend: log"}},
      {"position_port_is_data_port", "lidar:\n  port: 2368\n  position_port: 2368\n", {},
       {"bad.yaml:3", "key 'lidar.position_port'", "must differ from port"}},
      {"templates_per_band_even", "planner:\n  templates_per_band: 30\n", {},
       {"key 'planner.templates_per_band'", "must be odd"}},
      {"can_period_between_0_and_5", "can:\n  period_ms: 2\n", {},
       {"key 'can.period_ms'", "0 (the scan period) or 5-1000"}},
  };
  return cases;
}

}  // namespace

class ConfigBadFile : public ::testing::TestWithParam<BadCase> {};

TEST_P(ConfigBadFile, FailsNamingKeyAndLine) {
  const BadCase& c = GetParam();
  const std::string msg = message_of(c.yaml, c.overrides);
  for (const auto& want : c.expect) {
    EXPECT_NE(msg.find(want), std::string::npos) << "message: " << msg << "\nwanted: " << want;
  }
}

INSTANTIATE_TEST_SUITE_P(Table, ConfigBadFile, ::testing::ValuesIn(bad_cases()),
                         [](const ::testing::TestParamInfo<BadCase>& p) { return std::string(p.param.name); });

TEST(ConfigValidation, HexIdsEmptySectionsAndAZeroCommandPeriodAreAccepted) {
  const Config c = terraind::config::load_string(
      "can:\n  drive_command_id: 0x120\n  period_ms: 0\nstatus:\ntracking:\n", "ok.yaml", {});
  EXPECT_EQ(c.can.drive_command_id, 0x120U);
  EXPECT_EQ(c.can.period_ms, 0.0);  // the scan period (the default too)
  EXPECT_EQ(Config{}.can.period_ms, 0.0);
  EXPECT_EQ(c.status.address, Config{}.status.address);
  // A folder is not a configuration: named as such, not read as an empty one.
  try {
    (void)terraind::config::load_file(std::filesystem::temp_directory_path());
    ADD_FAILURE() << "a folder loaded as a configuration";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("not a regular file"), std::string::npos) << e.what();
  }
}

TEST(ConfigValidation, MissingFileIsNamed) {
  try {
    (void)terraind::config::load_file("does-not-exist.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("does-not-exist.yaml: cannot open"), std::string::npos);
  }
}

TEST(ConfigValidation, ExamplesLoadAndSetOverrides) {
  const auto dir = terraind::test::source_dir() / "config" / "examples";
  for (const char* f : {"hdl64e-kitti.yaml", "hdl32e.yaml", "rellis-os1.yaml", "loopback.yaml", "vlp16.yaml"}) {
    EXPECT_NO_THROW((void)terraind::config::load_file(dir / f)) << f;
  }
  const Config c = terraind::config::load_file(
      dir / "loopback.yaml",
      {"lidar.port=40001", "status.address=127.0.0.1:40002", "can.log_path=/tmp/x.log",
       "pipeline.stage_budget.classify_ms=30", "threads.perception_cpus=[1]"});
  EXPECT_EQ(c.lidar.port, 40001);
  EXPECT_EQ(c.status.address, "127.0.0.1:40002");
  EXPECT_EQ(c.can.log_path, std::filesystem::path("/tmp/x.log"));
  EXPECT_DOUBLE_EQ(c.pipeline.stage_budget.classify_ms, 30.0);
  EXPECT_EQ(c.threads.perception_cpus, std::vector<int>{1});
  // Relative paths resolve against the file's directory, not the working directory.
  EXPECT_TRUE(c.model.path.is_absolute());
  EXPECT_TRUE(std::filesystem::exists(c.model.path)) << c.model.path;
}

TEST(ConfigValidation, EgomotionEkfInputsAreRead) {
  const Config c = terraind::config::load_string(
      "egomotion:\n  source: icp\n  guess: ekf\n  imu:\n    device: /dev/ttyUSB0\n    baud: 921600\n"
      "    mount_rpy_deg: [-90, 0, 180]\n    sigma_yaw_deg: 2\n  gps:\n    device: /dev/ttyUSB1\n"
      "    uere_m: 2.5\n  ekf:\n    gyro_noise_rad_s: 0.01\n",
      "ok", ".", {"egomotion.gps.baud=38400", "egomotion.gps.required=false"});
  EXPECT_EQ(c.egomotion.guess, "ekf");
  EXPECT_TRUE(c.egomotion.imu.required);  // the default: a missing device stops the start-up
  EXPECT_FALSE(c.egomotion.gps.required);
  EXPECT_EQ(c.egomotion.imu.device, "/dev/ttyUSB0");
  EXPECT_EQ(c.egomotion.imu.baud, 921600);
  EXPECT_EQ(c.egomotion.imu.mount_rpy_deg, (std::vector<double>{-90.0, 0.0, 180.0}));
  EXPECT_DOUBLE_EQ(c.egomotion.imu.sigma_yaw_deg, 2.0);
  EXPECT_EQ(c.egomotion.gps.device, "/dev/ttyUSB1");
  EXPECT_EQ(c.egomotion.gps.baud, 38400);
  EXPECT_DOUBLE_EQ(c.egomotion.gps.uere_m, 2.5);
  EXPECT_DOUBLE_EQ(c.egomotion.ekf.gyro_noise_rad_s, 0.01);
  const Config l = terraind::config::load_string("egomotion:\n  source: icp\n  guess: ekf\n  lidar_gps: true\n", "ok", ".");
  EXPECT_TRUE(l.egomotion.lidar_gps);  // the lidar's own GPS is input enough for guess: ekf
  const Config d = terraind::config::load_string("", "empty", ".");
  EXPECT_EQ(d.egomotion.guess, "previous");
  EXPECT_FALSE(d.egomotion.lidar_gps);
  EXPECT_TRUE(d.egomotion.imu.device.empty());
}

TEST(ConfigValidation, TrackingKeysAreRead) {
  const Config c = terraind::config::load_string(
      "egomotion:\n  source: icp\n  max_gap_s: 0.3\ntracking:\n  enabled: true\n  prior: false\n  min_points: 8\n"
      "  max_tracks: 40\n  min_hits: 4\n  vehicle_min_speed_mps: 2.5\n  max_prediction_s: 2\n",
      "ok", ".", {"tracking.min_evidence_cells=6", "tracking.max_heading_offset_deg=35"});
  EXPECT_TRUE(c.tracking.enabled);
  EXPECT_FALSE(c.tracking.prior);
  const auto o = terraind::setup::object_config(c);
  EXPECT_EQ(o.min_points, 8);
  const auto t = terraind::setup::tracker_config(c);
  EXPECT_EQ(t.max_tracks, 40);
  EXPECT_EQ(t.min_hits, 4);
  EXPECT_DOUBLE_EQ(t.vehicle_min_speed_mps, 2.5);
  EXPECT_DOUBLE_EQ(t.max_prediction_s, 2.0);
  EXPECT_EQ(t.min_evidence_cells, 6);
  EXPECT_DOUBLE_EQ(t.max_heading_offset_deg, 35.0);
  EXPECT_DOUBLE_EQ(t.max_gap_s, 0.3);  // the egomotion's: a gap it restarts on, the tracks restart on too
  const Config d = terraind::config::load_string("", "empty", ".");
  EXPECT_FALSE(d.tracking.enabled);
  EXPECT_TRUE(d.tracking.prior);
}

TEST(ConfigValidation, DefaultsWhenSectionsAreAbsent) {
  const Config c = terraind::config::load_string("", "empty", ".");
  EXPECT_DOUBLE_EQ(c.pipeline.deadline_ms, 67.0);
  EXPECT_EQ(c.pipeline.packet_ring_slots, 4096);
  EXPECT_EQ(c.log.level, "info");
  EXPECT_FALSE(c.threads.mlockall);
}
