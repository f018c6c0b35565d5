// Xsens Xbus messages (MTi 1/10/100/600 series, "MT Low Level Communication Protocol") and
// the MTData2 payload they carry, as pure parsers.
//
// Bytes in, fixed-size structs out (STYLE.md habit 2): no allocation after construction, no
// exceptions, every length bounds-checked. Used for the IMU serial port of the egomotion EKF
// (DESIGN.md step 2).
//
// A message: PRE 0xFA, BID 0xFF (the bus master: every MTi speaks as it), MID, LEN, DATA,
// CS. LEN 0xFF announces an extended length in the next two bytes (big endian). The checksum
// byte makes the sum of every byte after the preamble, itself included, 0 modulo 256.
// Multi-byte values are big endian.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace terraind::hal::xbus {

inline constexpr std::uint8_t kPreamble = 0xFA;
inline constexpr std::uint8_t kBusMaster = 0xFF;
/// Payloads longer than this are refused (the protocol's extended length allows 2048).
inline constexpr std::size_t kMaxPayload = 2048;
/// PRE BID MID LEN LENH LENL + payload + CS.
inline constexpr std::size_t kMaxMessage = kMaxPayload + 7;

/// Message identifiers this code names; others pass through with their MID.
enum class Mid : std::uint8_t {
  WakeUp = 0x3E,
  Error = 0x42,
  MtData2 = 0x36,
  OutputConfiguration = 0xC1,  ///< the device's answer to SetOutputConfiguration (0xC0)
};

/// One checksum-verified message. `payload` points into the Framer's buffer and stays valid
/// until its next write() or next().
struct Message {
  std::uint8_t mid = 0;
  std::span<const std::uint8_t> payload;
  std::size_t wire_bytes = 0;  ///< the whole message as received, preamble to checksum
};

/// Counters of a byte stream: nothing is dropped without being counted.
struct FramerCounters {
  std::uint64_t messages = 0;       ///< complete, checksum-verified messages handed out
  std::uint64_t bad_checksum = 0;   ///< messages whose checksum did not add up (dropped)
  std::uint64_t oversize = 0;       ///< announced payload longer than kMaxPayload (dropped)
  std::uint64_t skipped_bytes = 0;  ///< bytes outside any message: noise, or the body of a dropped one
};

/// Splits a serial byte stream into messages (a pure state machine). Bytes before a
/// preamble-bus-id pair are skipped. A message that fails its checksum, or announces an
/// oversize payload, gives up only its preamble: the search resumes at the next byte, so a
/// corrupted length cannot swallow the good messages after it.
///
///   while (n > 0) { const std::size_t k = f.write(p, n); p += k; n -= k;
///                   xbus::Message m; while (f.next(m)) handle(m); }
class Framer {
 public:
  /// Appends as many of the bytes as the buffer takes (at least one while next() has
  /// nothing left to hand out); returns how many it took.
  std::size_t write(const std::uint8_t* data, std::size_t size);
  /// The next complete message in the bytes written so far; false when more are needed.
  [[nodiscard]] bool next(Message& out);
  [[nodiscard]] const FramerCounters& counters() const { return counters_; }
  /// Bytes held that do not yet form a message.
  [[nodiscard]] std::size_t pending() const { return end_ - begin_; }

 private:
  void release();  ///< drops the message handed out last
  void compact();
  std::array<std::uint8_t, 2 * kMaxMessage> buf_{};
  std::size_t begin_ = 0;
  std::size_t end_ = 0;
  std::size_t consumed_ = 0;  ///< length of the message handed out last, dropped at the next call
  FramerCounters counters_;
};

/// Checksum byte for BID, MID, LEN(+ext) and payload: what a host appends when it sends.
[[nodiscard]] std::uint8_t checksum(std::uint8_t mid, std::span<const std::uint8_t> payload,
                                    std::uint8_t bid = kBusMaster);

/// Writes a whole message (preamble to checksum) into `out`; returns its length, or 0 when
/// the payload is over kMaxPayload or `out` is too small.
std::size_t encode(std::uint8_t mid, std::span<const std::uint8_t> payload, std::span<std::uint8_t> out);

// --- MTData2 --------------------------------------------------------------------------------

/// The low bits of a data identifier (XDI): the number format of the values...
enum class Precision : std::uint8_t { Float32 = 0, Fp1220 = 1, Fp1632 = 2, Float64 = 3 };
/// ... and, for orientation, velocity and position, the reference frame.
enum class Frame : std::uint8_t { EastNorthUp = 0, NorthEastDown = 1, NorthWestUp = 2, Invalid = 3 };

[[nodiscard]] constexpr Precision precision_of(std::uint16_t xdi) {
  return static_cast<Precision>(xdi & 0x0003U);
}
[[nodiscard]] constexpr Frame frame_of(std::uint16_t xdi) {
  return static_cast<Frame>((xdi >> 2) & 0x0003U);
}
/// The identifier without its format bits: what names the quantity.
[[nodiscard]] constexpr std::uint16_t type_of(std::uint16_t xdi) {
  return static_cast<std::uint16_t>(xdi & 0xFFF0U);
}

/// The quantities decoded (XDI type values, format bits 0).
enum class Xdi : std::uint16_t {
  Temperature = 0x0810,
  UtcTime = 0x1010,
  PacketCounter = 0x1020,
  SampleTimeFine = 0x1060,
  SampleTimeCoarse = 0x1070,
  Quaternion = 0x2010,
  RotationMatrix = 0x2020,
  EulerAngles = 0x2030,
  BaroPressure = 0x3010,
  DeltaV = 0x4010,
  Acceleration = 0x4020,
  FreeAcceleration = 0x4030,
  AccelerationHR = 0x4040,
  AltitudeEllipsoid = 0x5020,
  PositionEcef = 0x5030,
  LatLon = 0x5040,
  GnssPvtData = 0x7010,
  GnssSatInfo = 0x7020,
  RateOfTurn = 0x8020,
  DeltaQ = 0x8030,
  RateOfTurnHR = 0x8040,
  MagneticField = 0xC020,
  VelocityXyz = 0xD010,
  StatusByte = 0xE010,
  StatusWord = 0xE020,
};

/// The name Xsens gives the quantity ("Acceleration", "GNSSPVTData"); "" for one not decoded.
[[nodiscard]] const char* xdi_name(std::uint16_t xdi);
[[nodiscard]] const char* precision_name(Precision p);  ///< "Float32", "FP1220", ...
[[nodiscard]] const char* frame_name(Frame f);          ///< "EastNorthUp", ...

/// A vector of up to 9 values (a rotation matrix) with the identifier it came with.
template <std::size_t N>
struct Values {
  bool present = false;
  std::uint16_t xdi = 0;  ///< with its format bits
  std::array<double, N> v{};
};

struct UtcTime {
  bool present = false;
  std::uint32_t nanosecond = 0;  ///< within the second
  std::uint16_t year = 0;
  std::uint8_t month = 0, day = 0, hour = 0, minute = 0, second = 0;
  std::uint8_t flags = 0;        ///< bit 0 valid time of week, 1 valid week number, 2 valid UTC
};

/// GNSS position-velocity-time solution (u-blox NAV-PVT as the MTi relays it).
struct GnssPvt {
  bool present = false;
  std::uint32_t itow_ms = 0;
  std::uint16_t year = 0;
  std::uint8_t month = 0, day = 0, hour = 0, minute = 0, second = 0;
  std::uint8_t valid = 0;
  std::uint32_t time_accuracy_ns = 0;
  std::int32_t nano = 0;
  std::uint8_t fix_type = 0;      ///< 0 none, 2 2D, 3 3D, 4 GNSS + dead reckoning
  std::uint8_t flags = 0;
  std::uint8_t num_sv = 0;
  std::uint8_t reserved1 = 0;
  std::int32_t lon_1e7deg = 0, lat_1e7deg = 0;
  std::int32_t height_mm = 0, height_msl_mm = 0;
  std::uint32_t h_accuracy_mm = 0, v_accuracy_mm = 0;
  std::int32_t vel_n_mmps = 0, vel_e_mmps = 0, vel_d_mmps = 0, ground_speed_mmps = 0;
  std::int32_t heading_motion_1e5deg = 0;
  std::uint32_t speed_accuracy_mmps = 0;
  std::uint32_t heading_accuracy_1e5deg = 0;
  std::int32_t heading_vehicle_1e5deg = 0;
  std::uint16_t gdop = 0, pdop = 0, tdop = 0, vdop = 0, hdop = 0, ndop = 0, edop = 0;  ///< 0.01
};

struct GnssSatellite {
  std::uint8_t gnss_id = 0, sv_id = 0, cno_dbhz = 0, flags = 0;
};

inline constexpr std::size_t kMaxSatellites = 64;

struct GnssSatInfo {
  bool present = false;
  std::uint32_t itow_ms = 0;
  std::uint8_t num_svs = 0;
  std::array<std::uint8_t, 3> reserved{};
  std::array<GnssSatellite, kMaxSatellites> satellites{};  ///< the first min(num_svs, 64)
};

/// Items one MTData2 message may hold, at the most (the protocol has no limit but the length).
inline constexpr std::size_t kMaxItems = 64;

/// One decoded MTData2 message. Vectors are in the units of the device (m/s^2, rad/s, deg,
/// m/s, ...), converted to double from whatever precision was sent.
struct MtData2 {
  /// The items in the order they came (identifiers with format bits), unknown ones included.
  std::array<std::uint16_t, kMaxItems> order{};
  std::size_t item_count = 0;
  std::size_t unknown_items = 0;  ///< well-formed items of a type not decoded here (skipped)

  bool has_packet_counter = false;
  std::uint16_t packet_counter = 0;
  bool has_sample_time_fine = false;
  std::uint32_t sample_time_fine = 0;  ///< 10 kHz ticks
  bool has_sample_time_coarse = false;
  std::uint32_t sample_time_coarse = 0;  ///< s
  UtcTime utc;
  bool has_status_byte = false;
  std::uint8_t status_byte = 0;
  bool has_status_word = false;
  std::uint32_t status_word = 0;
  bool has_baro_pressure = false;
  std::uint32_t baro_pressure_pa = 0;

  Values<1> temperature;        ///< deg C
  Values<4> quaternion;         ///< q0 (w), q1, q2, q3
  Values<9> rotation_matrix;    ///< a b c d e f g h i: the matrix column by column (test Xbus.RotationMatrixIsSentColumnByColumn)
  Values<3> euler_angles;       ///< roll, pitch, yaw (deg)
  Values<3> delta_v;            ///< m/s per sample
  Values<3> acceleration;       ///< m/s^2, calibrated
  Values<3> free_acceleration;  ///< m/s^2, gravity removed, in the orientation's frame
  Values<3> acceleration_hr;
  Values<3> rate_of_turn;       ///< rad/s
  Values<4> delta_q;            ///< orientation increment per sample
  Values<3> rate_of_turn_hr;
  Values<3> magnetic_field;     ///< a.u.
  Values<2> lat_lon;            ///< deg
  Values<1> altitude_ellipsoid; ///< m
  Values<3> position_ecef;      ///< m
  Values<3> velocity;           ///< m/s, in the frame of its identifier
  GnssPvt gnss_pvt;
  GnssSatInfo gnss_sat_info;
};

enum class Status : std::uint8_t {
  Ok,
  Malformed,  ///< an item runs past the payload, or a known item has the wrong size; `error` says which
};

struct ParseResult {
  Status status = Status::Ok;
  const char* error = "";       ///< static text naming what is wrong when not Ok
  std::uint16_t bad_xdi = 0;    ///< the identifier of the offending item when not Ok
};

/// Decodes an MTData2 payload (the DATA of a MID 0x36 message). `out` is fully overwritten;
/// on Malformed it holds the items before the bad one. Never reads outside the payload.
[[nodiscard]] ParseResult parse_mtdata2(std::span<const std::uint8_t> payload, MtData2& out);

/// One entry of an output configuration: an identifier and its rate (Hz; 0xFFFF "as fast as
/// the device can", which Xsens tools print as "Max").
struct OutputSetting {
  std::uint16_t xdi = 0;
  std::uint16_t rate_hz = 0;
};
inline constexpr std::uint16_t kRateMax = 0xFFFF;

struct OutputConfiguration {
  std::array<OutputSetting, 32> settings{};  ///< the protocol allows at most 32
  std::size_t count = 0;
};

/// Decodes the payload of SetOutputConfiguration / its acknowledgement (pairs of 16-bit
/// identifier and rate). Malformed when the length is odd in pairs or over 32 entries.
[[nodiscard]] ParseResult parse_output_configuration(std::span<const std::uint8_t> payload,
                                                     OutputConfiguration& out);

}  // namespace terraind::hal::xbus
