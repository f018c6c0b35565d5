// planner:, can:, gpio:, safety: configuration keys: defaults, validation naming the key.
#include <gtest/gtest.h>

#include "terraind/config/config.hpp"

using namespace terraind;

namespace {
std::string error_of(const std::string& yaml, const std::vector<std::string>& set = {}) {
  try {
    (void)config::load_string(yaml, "test.yaml", ".", set);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(VehicleConfig, ReadsTheVehicleSections) {
  const auto c = config::load_string(
      "planner: {goal: 'point:10,2', fast_speed_mps: 6.5, cost_rough: 4}\n"
      "can: {backend: socket, socket_address: '127.0.0.1:4000', period_ms: 50, drive_command_data_id: 0x2A}\n"
      "gpio: {backend: file, file_dir: lines, estop_line: estop, estop_active_low: true}\n"
      "safety: {lidar_timeout_s: 0.2, plan_timeout_s: 0.25, resume_after_s: 2}\n",
      "test.yaml", "base");
  EXPECT_EQ(c.planner.goal, "point:10,2");
  EXPECT_DOUBLE_EQ(c.planner.fast_speed_mps, 6.5);
  EXPECT_EQ(c.can.backend, "socket");
  EXPECT_DOUBLE_EQ(c.can.period_ms, 50.0);
  EXPECT_EQ(c.can.drive_command_data_id, 0x2A);
  EXPECT_EQ(c.can.status_data_id, -1);
  EXPECT_EQ(c.gpio.file_dir, std::filesystem::path("base/lines"));
  EXPECT_TRUE(c.gpio.estop_active_low);
  EXPECT_DOUBLE_EQ(c.safety.plan_timeout_s, 0.25);
}

TEST(VehicleConfig, ErrorsNameTheKey) {
  EXPECT_NE(error_of("planner: {goal: north}\n").find("planner.goal"), std::string::npos);
  EXPECT_NE(error_of("can: {backend: socket, socket_address: '10.0.0.1:4000'}\n").find("can.socket_address"),
            std::string::npos);
  EXPECT_NE(error_of("can: {backend: carrier}\n").find("can.backend"), std::string::npos);
  EXPECT_NE(error_of("planner: {slow_speed_mps: 4, medium_speed_mps: 3}\n").find("planner.medium_speed_mps"),
            std::string::npos);
  EXPECT_NE(error_of("gpio: {backend: file}\n").find("gpio.file_dir"), std::string::npos);
  EXPECT_NE(error_of("safety: {lidar_timeout: 1}\n").find("unknown key 'safety.lidar_timeout'"),
            std::string::npos);
  EXPECT_NE(error_of("can: {}\n", {"can.backend=vcan"}).find("can.backend"), std::string::npos);
  EXPECT_EQ(error_of("can: {}\n", {"can.backend=socket", "can.log_path=x.log", "can.interface=vcan0"}), "");
}
