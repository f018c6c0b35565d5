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
