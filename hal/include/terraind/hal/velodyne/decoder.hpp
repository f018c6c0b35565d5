// Velodyne data-packet decoder: 1206 bytes in, points in the sensor frame out
// (REP-103: x forward, y left, z up, metres), into a DecodedPacket the caller owns.
// Pure: no I/O, no allocation after construction; every rejected block or packet is counted.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string_view>

#include "terraind/hal/velodyne/calibration.hpp"
#include "terraind/hal/velodyne/sensor.hpp"
#include "terraind/hal/velodyne/unit_status.hpp"
#include "terraind/pipeline/decoded_packet.hpp"

namespace terraind::hal::velodyne {

/// Layout of the HDL-64E's last 6 bytes.
enum class Hdl64Trailer : std::uint8_t {
  Auto = 0,   ///< S2/S3 when the blocks alternate upper/lower at one azimuth, else Legacy
  Legacy,     ///< original HDL-64E: 6 bytes without a GPS time or status cycle
  GpsStatus,  ///< S2/S3: GPS time (us past the hour) + status type + status value
};

/// Return mode of an HDL-64E (it has no factory byte; docs/ingestion.md "Return modes").
enum class Hdl64ReturnMode : std::uint8_t {
  Auto = 0,   ///< the unit's "multiple return status" (status type 0xF9) once seen; before
              ///< that the block layout: 4 blocks at one azimuth (U, L, U, L) are dual
  Strongest,
  Last,
  Dual,       ///< S3 "both": [upper strongest, lower strongest, upper last, lower last] x 3
};

/// "auto" | "strongest" | "last" | "dual" (as lidar.hdl64_return_mode spells them).
std::optional<Hdl64ReturnMode> parse_hdl64_return_mode(std::string_view name);

struct DecoderConfig {
  double min_range_m = 0.0;  ///< returns closer than this are dropped (0: keep all non-zero)
  double max_range_m = std::numeric_limits<double>::infinity();
  Hdl64Trailer hdl64_trailer = Hdl64Trailer::Auto;
  Hdl64ReturnMode hdl64_return_mode = Hdl64ReturnMode::Auto;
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
  std::uint64_t bad_gps_time = 0;     ///< GPS time beyond an hour (stamped from the last good one)
  std::uint64_t dual_duplicates = 0;  ///< dual mode: strongest return equal to the last one
  std::uint64_t hdl64_mode_from_layout = 0;  ///< 64E packets whose mode the layout decided
  std::uint64_t points = 0;           ///< points produced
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

  /// Firing schedules inside a block (offset of each of the 32 records from the block's
  /// firing start): see the table in decoder.cpp.
  enum Schedule : std::size_t { kModelSchedule = 0, kHdl64Single, kHdl64Dual, kSchedules };

  /// `partner` (dual mode, strongest-return blocks only): the records of the last-return
  /// block of the same firing; a record equal to its partner is a repeated single return.
  template <bool kDedupe>
  void decode_block(const std::uint8_t* block, const std::uint8_t* partner,
                    std::size_t laser_base, std::size_t lasers, std::uint32_t azimuth_cdeg,
                    std::uint32_t azimuth2_cdeg, std::int64_t stamp_ns,
                    const std::int64_t* laser_offset_ns, std::uint8_t return_index,
                    DecodedPacket& out, DecodedBlock& b);

  SensorModel model_;
  DecoderConfig cfg_;
  float distance_lsb_m_ = 0.002F;
  float min_range_m_ = 0.0F, max_range_m_ = 0.0F;
  std::array<Laser, 64> lasers_{};
  /// cos, sin of every block azimuth (one load for both).
  std::array<std::array<float, 2>, kAzimuthFullTurnCdeg> trig_az_{};
  std::array<std::array<std::int64_t, kReturnsPerBlock>, kSchedules> laser_offset_ns_{};
  HourClock clock_;
  /// The last packet with a valid GPS time: its stamp and arrival, which carry the sensor's
  /// clock over a packet whose time is out of range.
  std::int64_t last_good_stamp_ns_ = 0, last_good_arrival_ns_ = 0;
  bool have_good_stamp_ = false;
  DecodeStats stats_;
  UnitStatus unit_status_;
  ReturnMode last_return_mode_ = ReturnMode::Strongest;
};

}  // namespace terraind::hal::velodyne
