// Velodyne sensor models, return modes and the constants of their data packets
// (HDL-64E S2/S3, HDL-32E and VLP-16 user manuals, "Data packet format").
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

namespace terraind::hal::velodyne {

enum class SensorModel : std::uint8_t { Unknown = 0, Hdl64e, Hdl32e, Vlp16 };

/// Return mode of the data packet (factory byte 1204 on the HDL-32E and VLP-16).
enum class ReturnMode : std::uint8_t { Strongest = 0, Last, Dual };

inline constexpr std::size_t kDataPacketBytes = 1206;  ///< UDP payload of a data packet
inline constexpr std::size_t kBlockBytes = 100;        ///< id (2) + azimuth (2) + 32 x 3 bytes
inline constexpr std::size_t kBlocksPerPacket = 12;
inline constexpr std::size_t kReturnsPerBlock = 32;
inline constexpr std::uint16_t kUpperBlockId = 0xEEFF;  ///< bytes FF EE on the wire
inline constexpr std::uint16_t kLowerBlockId = 0xDDFF;  ///< bytes FF DD: HDL-64E lasers 32-63
inline constexpr std::uint16_t kAzimuthFullTurnCdeg = 36000;
inline constexpr double kDistanceLsbM = 0.002;          ///< 2 mm per distance count

/// Factory bytes (1204: return mode, 1205: product id) of the HDL-32E / VLP-16.
inline constexpr std::uint8_t kFactoryStrongest = 0x37;
inline constexpr std::uint8_t kFactoryLast = 0x38;
inline constexpr std::uint8_t kFactoryDual = 0x39;
inline constexpr std::uint8_t kProductHdl32e = 0x21;  ///< also sent by early VLP-16 firmware
inline constexpr std::uint8_t kProductVlp16 = 0x22;

/// Lasers of a model (HDL-64E: 32 in the upper block, 32 in the lower one).
constexpr std::size_t laser_count(SensorModel m) {
  switch (m) {
    case SensorModel::Hdl64e: return 64;
    case SensorModel::Hdl32e: return 32;
    case SensorModel::Vlp16: return 16;
    case SensorModel::Unknown: break;
  }
  return 0;
}

/// Most returns a model can give per second: every laser's every return in a dual-return mode
/// (HDL-64E S2/S3: 64 lasers x 2 returns per 57.6 us firing; HDL-32E: 32 x 2 per 46.08 us;
/// VLP-16: 16 x 2 per 55.296 us), twice the single-return rate.
constexpr double max_returns_per_second(SensorModel m) {
  switch (m) {
    case SensorModel::Hdl64e: return 64.0 * 2.0 / 57.6e-6;
    case SensorModel::Hdl32e: return 32.0 * 2.0 / 46.08e-6;
    case SensorModel::Vlp16: return 16.0 * 2.0 / 55.296e-6;
    case SensorModel::Unknown: break;
  }
  return 0.0;
}

/// Points one revolution can hold at most, with a tenth to spare: the slowest rotation the
/// units allow (300 rpm, 5 Hz; whatever lidar.rpm says, a unit set slower would still fit)
/// and both returns of a dual-return mode. HDL-64E S3: 488,889 (444,444 returns at 5 Hz dual);
/// HDL-32E 305,556; VLP-16 127,315.
constexpr std::size_t revolution_capacity(SensorModel m) {
  return static_cast<std::size_t>(max_returns_per_second(m) * 0.2 * 1.1);
}

constexpr std::string_view to_string(SensorModel m) {
  switch (m) {
    case SensorModel::Hdl64e: return "hdl64e";
    case SensorModel::Hdl32e: return "hdl32e";
    case SensorModel::Vlp16: return "vlp16";
    case SensorModel::Unknown: break;
  }
  return "unknown";
}

constexpr std::string_view to_string(ReturnMode r) {
  switch (r) {
    case ReturnMode::Strongest: return "strongest";
    case ReturnMode::Last: return "last";
    case ReturnMode::Dual: return "dual";
  }
  return "?";
}

/// "hdl64e" | "hdl32e" | "vlp16" (as --sensor and lidar.sensor spell them).
std::optional<SensorModel> parse_sensor_model(std::string_view name);

}  // namespace terraind::hal::velodyne
