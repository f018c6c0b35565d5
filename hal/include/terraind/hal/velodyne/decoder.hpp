// Velodyne data-packet decoder: 1206 bytes in, points in the sensor frame out
// (REP-103: x forward, y left, z up, metres), into a DecodedPacket the caller owns.
// Pure: no I/O, no allocation after construction; every rejected block or packet is counted.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "terraind/hal/velodyne/calibration.hpp"
#include "terraind/hal/velodyne/sensor.hpp"
#include "terraind/pipeline/decoded_packet.hpp"

namespace terraind::hal::velodyne {

/// Layout of the HDL-64E's last 6 bytes.
enum class Hdl64Trailer : std::uint8_t {
  Auto = 0,   ///< S2/S3 when the blocks alternate upper/lower at one azimuth, else Legacy
  Legacy,     ///< original HDL-64E: 6 bytes without a GPS time or status cycle
  GpsStatus,  ///< S2/S3: GPS time (us past the hour) + status type + status value
};

struct DecoderConfig {
  double min_range_m = 0.0;  ///< returns closer than this are dropped (0: keep all non-zero)
  double max_range_m = std::numeric_limits<double>::infinity();
  Hdl64Trailer hdl64_trailer = Hdl64Trailer::Auto;
  ReturnMode hdl64_return_mode = ReturnMode::Strongest;  ///< the 64E has no factory byte
};

enum class DecodeStatus : std::uint8_t {
  Ok = 0,
  ShortDatagram,  ///< fewer than 1206 bytes
  LongDatagram,   ///< more than 1206 bytes
  NoValidBlock,   ///< every block had a bad id or azimuth
};

/// Drop counters by reason (DESIGN.md: every drop is counted).
struct DecodeStats {
  std::uint64_t packets = 0;          ///< datagrams offered
  std::uint64_t decoded = 0;          ///< packets that gave at least one valid block
  std::uint64_t short_datagrams = 0;
  std::uint64_t long_datagrams = 0;
  std::uint64_t no_valid_block = 0;   ///< packets whose every block was rejected
  std::uint64_t bad_block_id = 0;     ///< blocks: id neither 0xEEFF nor (64E) 0xDDFF
  std::uint64_t bad_azimuth = 0;      ///< blocks: azimuth above 36000
  std::uint64_t zero_distance = 0;    ///< returns with distance 0 (no echo)
  std::uint64_t out_of_range = 0;     ///< returns outside [min_range_m, max_range_m]
  std::uint64_t bad_gps_time = 0;     ///< GPS time beyond an hour (packet stamped on arrival)
  std::uint64_t points = 0;           ///< points produced
};

/// HDL-64E S2/S3 state from the status byte cycle (manual: "Status type / Status value").
/// Bytes of the unit's calibration cycle (types '1'..'7') are collected as they come.
struct UnitStatus {
  std::uint8_t gps_hours = 0, gps_minutes = 0, gps_seconds = 0;
  std::uint8_t gps_day = 0, gps_month = 0, gps_year = 0;  ///< year since 2000
  std::uint8_t gps_status = 0;  ///< 'A' sync + NMEA, 'V' NMEA only, 'P' sync only, 0 none
  std::uint8_t temperature_c = 0;
  std::uint8_t firmware_version = 0;
  std::uint64_t status_bytes = 0;        ///< status pairs seen
  std::uint64_t unknown_status_types = 0;
  std::array<std::uint64_t, 7> calibration_bytes{};   ///< per type '1'..'7': bytes seen
  std::array<std::uint8_t, 7> last_calibration_value{};
  std::uint8_t last_type = 0, last_value = 0;
};

/// Per-packet facts from the trailer and the block ids, without the full decode.
struct PacketInfo {
  std::uint32_t upper_blocks = 0, lower_blocks = 0, bad_blocks = 0;
  bool s2_pairing = false;              ///< blocks alternate upper, lower (64E S2/S3)
  bool has_gps_time = false;
  std::uint32_t gps_us_past_hour = 0;
  std::uint8_t factory_return = 0, factory_product = 0;  ///< bytes 1204, 1205
};

/// Parses ids and the trailer of a 1206-byte packet; false on a wrong length.
bool inspect_packet(const std::uint8_t* data, std::size_t size, SensorModel model,
                    PacketInfo& info);

/// Returns the HDL-64E S2/S3 status pair into `status`; false if the type is unknown.
bool apply_status_byte(std::uint8_t type, std::uint8_t value, UnitStatus& status);

/// Folds GPS time "microseconds past the hour" into a running sensor clock, handling the
/// top-of-hour wrap (and packets that arrive late across it). Returns ns on the sensor clock:
/// hours since the first packet + us past the hour.
class HourClock {
 public:
  std::int64_t to_ns(std::uint32_t us_past_hour);

 private:
  std::int64_t hour_base_us_ = 0;
  std::uint32_t last_us_ = 0;
  bool started_ = false;
};

class PacketDecoder {
 public:
  /// `cal` must hold at least laser_count(model) lasers (CalibrationError otherwise).
  PacketDecoder(SensorModel model, const Calibration& cal, const DecoderConfig& cfg = {});

  /// Decodes one data-packet payload into `out` (cleared first). `arrival_ns` is the host
  /// or capture time; it stamps packets that carry no GPS time (the original HDL-64E).
  DecodeStatus decode(const std::uint8_t* data, std::size_t size, std::int64_t arrival_ns,
                      DecodedPacket& out);

  [[nodiscard]] const DecodeStats& stats() const { return stats_; }
  [[nodiscard]] const UnitStatus& unit_status() const { return unit_status_; }
  [[nodiscard]] SensorModel model() const { return model_; }
  [[nodiscard]] ReturnMode last_return_mode() const { return last_return_mode_; }

 private:
  /// Precomputed per laser so that the hot loop holds no trigonometry (ROS velodyne driver
  /// and VeloView formulae; see docs/ingestion.md "Point equations").
  struct Laser {
    float cos_vert = 1.0F, sin_vert = 0.0F;
    float cos_rot = 1.0F, sin_rot = 0.0F;
    float dist_corr_m = 0.0F;
    float dist_corr_x_m = 0.0F, dist_corr_y_m = 0.0F;
    float vert_offset_m = 0.0F, horiz_offset_m = 0.0F;
    float focal_offset = 0.0F, focal_slope = 0.0F;
    float min_intensity = 0.0F, max_intensity = 255.0F;
    std::int32_t rot_cdeg = 0;  ///< rotational correction, hundredths of a degree
    bool two_pt = false;
    bool intensity_corr = false;
  };

  void decode_block(const std::uint8_t* block, std::size_t laser_base, std::size_t lasers,
                    std::uint32_t azimuth_cdeg, std::uint32_t azimuth2_cdeg,
                    std::int64_t stamp_ns, std::uint8_t return_index, DecodedPacket& out,
                    DecodedBlock& b);

  SensorModel model_;
  DecoderConfig cfg_;
  float distance_lsb_m_ = 0.002F;
  float min_range_m_ = 0.0F, max_range_m_ = 0.0F;
  std::array<Laser, 64> lasers_{};
  /// cos, sin of every block azimuth (one load for both).
  std::array<std::array<float, 2>, kAzimuthFullTurnCdeg> trig_az_{};
  std::array<std::int64_t, kReturnsPerBlock> laser_offset_ns_{};  ///< firing order in block
  std::int64_t block_period_ns_ = 0;
  HourClock clock_;
  DecodeStats stats_;
  UnitStatus unit_status_;
  ReturnMode last_return_mode_ = ReturnMode::Strongest;
};

}  // namespace terraind::hal::velodyne
