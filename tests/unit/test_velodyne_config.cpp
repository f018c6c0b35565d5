// lidar.hdl64_return_mode: the YAML key is validated by the config loader and reaches the
// decoder's configuration through the same names.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include "terraind/config/config.hpp"
#include "terraind/hal/velodyne/decoder.hpp"

namespace vd = terraind::hal::velodyne;

namespace {
std::filesystem::path write_yaml(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("terraind-velodyne-cfg-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto file = dir / name;
  std::ofstream(file, std::ios::binary | std::ios::trunc) << text;
  return file;
}
}  // namespace

TEST(VelodyneConfig, Hdl64ReturnModeKey) {
  for (const char* mode : {"auto", "strongest", "last", "dual"}) {
    const auto cfg = terraind::config::load_file(
        write_yaml("ok.yaml", std::string("lidar:\n  hdl64_return_mode: ") + mode + "\n"), {});
    EXPECT_EQ(cfg.lidar.hdl64_return_mode, mode);
    EXPECT_TRUE(vd::parse_hdl64_return_mode(cfg.lidar.hdl64_return_mode).has_value());
  }
  EXPECT_EQ(terraind::config::Config{}.lidar.hdl64_return_mode, "auto");
  try {
    (void)terraind::config::load_file(
        write_yaml("bad.yaml", "lidar:\n  port: 2368\n  hdl64_return_mode: both\n"), {});
    FAIL() << "no error for an unknown return mode";
  } catch (const terraind::config::ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("bad.yaml:3"), std::string::npos) << m;
    EXPECT_NE(m.find("lidar.hdl64_return_mode"), std::string::npos) << m;
    EXPECT_NE(m.find("'both'"), std::string::npos) << m;
    EXPECT_NE(m.find("auto, strongest, last, dual"), std::string::npos) << m;
  }
}

// A revolution's capacity covers the most returns a unit gives: the slowest rotation (5 Hz)
// in dual-return mode. HDL-64E S3 dual: 2 returns x 64 lasers every 57.6 us, 0.2 s.
TEST(VelodyneConfig, RevolutionCapacityHoldsTheSlowestDualRevolution) {
  EXPECT_GE(vd::revolution_capacity(vd::SensorModel::Hdl64e), 2U * 64U * 3472U);  // 444,416
  EXPECT_GE(vd::revolution_capacity(vd::SensorModel::Hdl32e), 2U * 32U * 4340U);  // 277,760
  EXPECT_GE(vd::revolution_capacity(vd::SensorModel::Vlp16), 2U * 16U * 3616U);   // 115,712
  // ... with a tenth to spare, not more
  EXPECT_LE(vd::revolution_capacity(vd::SensorModel::Hdl64e), 444445U * 111U / 100U);
  EXPECT_EQ(vd::revolution_capacity(vd::SensorModel::Unknown), 0U);
  const auto cfg = terraind::config::load_file(
      write_yaml("cap.yaml", "lidar:\n  max_scan_points: 200000\n"), {});
  EXPECT_EQ(cfg.lidar.max_scan_points, 200000U);
  EXPECT_EQ(terraind::config::Config{}.lidar.max_scan_points, 0U);
  try {
    (void)terraind::config::load_file(write_yaml("big.yaml", "lidar:\n  max_scan_points: 600000\n"), {});
    FAIL() << "no error for a capacity beyond the per-point buffers";
  } catch (const terraind::config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("lidar.max_scan_points"), std::string::npos) << e.what();
  }
}
