// Xsens Xbus framing and the MTData2 / output-configuration payloads (MT Low Level
// Communication Protocol). Everything big endian.
#include "terraind/hal/xbus.hpp"
#include "../byte_order.hpp"

#include <algorithm>
#include <bit>
#include <cstring>

namespace terraind::hal::xbus {
namespace {

using bytes::be16;
using bytes::be32;
using bytes::be64;

[[nodiscard]] std::int32_t be32s(const std::uint8_t* p) { return std::bit_cast<std::int32_t>(be32(p)); }

[[nodiscard]] std::size_t value_width(Precision p) {
  switch (p) {
    case Precision::Float32: return 4;
    case Precision::Fp1220: return 4;
    case Precision::Fp1632: return 6;
    case Precision::Float64: return 8;
  }
  return 0;
}

/// One value in the item's number format. FP12.20: a signed 32-bit integer of 2^-20 units.
/// FP16.32: the 32-bit fraction, then the signed 16-bit integer part.
[[nodiscard]] double read_value(const std::uint8_t* p, Precision prec) {
  switch (prec) {
    case Precision::Float32: return static_cast<double>(std::bit_cast<float>(be32(p)));
    case Precision::Fp1220: return static_cast<double>(be32s(p)) / 1048576.0;
    case Precision::Fp1632: {
      const auto whole = static_cast<std::int16_t>(be16(p + 4));
      const std::int64_t fixed = static_cast<std::int64_t>(whole) * 4294967296LL + be32(p);
      return static_cast<double>(fixed) / 4294967296.0;
    }
    case Precision::Float64: return std::bit_cast<double>(be64(p));
  }
  return 0.0;
}

template <std::size_t N>
[[nodiscard]] bool read_values(std::uint16_t xdi, const std::uint8_t* p, std::size_t size, Values<N>& out) {
  const Precision prec = precision_of(xdi);
  const std::size_t w = value_width(prec);
  if (size != N * w) return false;
  for (std::size_t i = 0; i < N; ++i) out.v[i] = read_value(p + i * w, prec);
  out.xdi = xdi;
  out.present = true;
  return true;
}

[[nodiscard]] bool read_pvt(const std::uint8_t* p, std::size_t size, GnssPvt& g) {
  if (size != 94) return false;
  g.itow_ms = be32(p);
  g.year = be16(p + 4);
  g.month = p[6];
  g.day = p[7];
  g.hour = p[8];
  g.minute = p[9];
  g.second = p[10];
  g.valid = p[11];
  g.time_accuracy_ns = be32(p + 12);
  g.nano = be32s(p + 16);
  g.fix_type = p[20];
  g.flags = p[21];
  g.num_sv = p[22];
  g.reserved1 = p[23];
  g.lon_1e7deg = be32s(p + 24);
  g.lat_1e7deg = be32s(p + 28);
  g.height_mm = be32s(p + 32);
  g.height_msl_mm = be32s(p + 36);
  g.h_accuracy_mm = be32(p + 40);
  g.v_accuracy_mm = be32(p + 44);
  g.vel_n_mmps = be32s(p + 48);
  g.vel_e_mmps = be32s(p + 52);
  g.vel_d_mmps = be32s(p + 56);
  g.ground_speed_mmps = be32s(p + 60);
  g.heading_motion_1e5deg = be32s(p + 64);
  g.speed_accuracy_mmps = be32(p + 68);
  g.heading_accuracy_1e5deg = be32(p + 72);
  g.heading_vehicle_1e5deg = be32s(p + 76);
  std::uint16_t* dops[] = {&g.gdop, &g.pdop, &g.tdop, &g.vdop, &g.hdop, &g.ndop, &g.edop};
  for (std::size_t i = 0; i < 7; ++i) *dops[i] = be16(p + 80 + 2 * i);
  g.present = true;
  return true;
}

[[nodiscard]] bool read_sat_info(const std::uint8_t* p, std::size_t size, GnssSatInfo& s) {
  if (size < 8) return false;
  const std::size_t n = p[4];
  if (size != 8 + 4 * n) return false;
  s.itow_ms = be32(p);
  s.num_svs = p[4];
  s.reserved = {p[5], p[6], p[7]};
  for (std::size_t i = 0; i < n && i < kMaxSatellites; ++i) {
    const std::uint8_t* q = p + 8 + 4 * i;
    s.satellites[i] = {q[0], q[1], q[2], q[3]};
  }
  s.present = true;
  return true;
}

[[nodiscard]] bool read_utc(const std::uint8_t* p, std::size_t size, UtcTime& t) {
  if (size != 12) return false;
  t.nanosecond = be32(p);
  t.year = be16(p + 4);
  t.month = p[6];
  t.day = p[7];
  t.hour = p[8];
  t.minute = p[9];
  t.second = p[10];
  t.flags = p[11];
  t.present = true;
  return true;
}

template <typename T>
[[nodiscard]] bool read_uint(const std::uint8_t* p, std::size_t size, bool& has, T& out) {
  if (size != sizeof(T)) return false;
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) v = (v << 8) | p[i];
  out = static_cast<T>(v);
  has = true;
  return true;
}

/// Decodes one item; false when its size is wrong for its identifier. `known` is cleared for
/// an identifier this parser does not decode.
[[nodiscard]] bool decode_item(std::uint16_t xdi, const std::uint8_t* p, std::size_t n, MtData2& m, bool& known) {
  known = true;
  switch (static_cast<Xdi>(type_of(xdi))) {
    case Xdi::Temperature: return read_values(xdi, p, n, m.temperature);
    case Xdi::UtcTime: return read_utc(p, n, m.utc);
    case Xdi::PacketCounter: return read_uint(p, n, m.has_packet_counter, m.packet_counter);
    case Xdi::SampleTimeFine: return read_uint(p, n, m.has_sample_time_fine, m.sample_time_fine);
    case Xdi::SampleTimeCoarse: return read_uint(p, n, m.has_sample_time_coarse, m.sample_time_coarse);
    case Xdi::Quaternion: return read_values(xdi, p, n, m.quaternion);
    case Xdi::RotationMatrix: return read_values(xdi, p, n, m.rotation_matrix);
    case Xdi::EulerAngles: return read_values(xdi, p, n, m.euler_angles);
    case Xdi::BaroPressure: return read_uint(p, n, m.has_baro_pressure, m.baro_pressure_pa);
    case Xdi::DeltaV: return read_values(xdi, p, n, m.delta_v);
    case Xdi::Acceleration: return read_values(xdi, p, n, m.acceleration);
    case Xdi::FreeAcceleration: return read_values(xdi, p, n, m.free_acceleration);
    case Xdi::AccelerationHR: return read_values(xdi, p, n, m.acceleration_hr);
    case Xdi::AltitudeEllipsoid: return read_values(xdi, p, n, m.altitude_ellipsoid);
    case Xdi::PositionEcef: return read_values(xdi, p, n, m.position_ecef);
    case Xdi::LatLon: return read_values(xdi, p, n, m.lat_lon);
    case Xdi::GnssPvtData: return read_pvt(p, n, m.gnss_pvt);
    case Xdi::GnssSatInfo: return read_sat_info(p, n, m.gnss_sat_info);
    case Xdi::RateOfTurn: return read_values(xdi, p, n, m.rate_of_turn);
    case Xdi::DeltaQ: return read_values(xdi, p, n, m.delta_q);
    case Xdi::RateOfTurnHR: return read_values(xdi, p, n, m.rate_of_turn_hr);
    case Xdi::MagneticField: return read_values(xdi, p, n, m.magnetic_field);
    case Xdi::VelocityXyz: return read_values(xdi, p, n, m.velocity);
    case Xdi::StatusByte: return read_uint(p, n, m.has_status_byte, m.status_byte);
    case Xdi::StatusWord: return read_uint(p, n, m.has_status_word, m.status_word);
  }
  known = false;
  return true;
}

}  // namespace

const char* xdi_name(std::uint16_t xdi) {
  switch (static_cast<Xdi>(type_of(xdi))) {
    case Xdi::Temperature: return "Temperature";
    case Xdi::UtcTime: return "UTCTime";
    case Xdi::PacketCounter: return "PacketCounter";
    case Xdi::SampleTimeFine: return "SampleTimeFine";
    case Xdi::SampleTimeCoarse: return "SampleTimeCoarse";
    case Xdi::Quaternion: return "Quaternion";
    case Xdi::RotationMatrix: return "RotationMatrix";
    case Xdi::EulerAngles: return "EulerAngles";
    case Xdi::BaroPressure: return "BaroPressure";
    case Xdi::DeltaV: return "DeltaV";
    case Xdi::Acceleration: return "Acceleration";
    case Xdi::FreeAcceleration: return "FreeAcceleration";
    case Xdi::AccelerationHR: return "AccelerationHR";
    case Xdi::AltitudeEllipsoid: return "AltitudeEllipsoid";
    case Xdi::PositionEcef: return "PositionECEF";
    case Xdi::LatLon: return "LatLon";
    case Xdi::GnssPvtData: return "GNSSPVTData";
    case Xdi::GnssSatInfo: return "GNSSSatInfo";
    case Xdi::RateOfTurn: return "RateOfTurn";
    case Xdi::DeltaQ: return "DeltaQ";
    case Xdi::RateOfTurnHR: return "RateOfTurnHR";
    case Xdi::MagneticField: return "MagneticField";
    case Xdi::VelocityXyz: return "VelocityXYZ";
    case Xdi::StatusByte: return "StatusByte";
    case Xdi::StatusWord: return "StatusWord";
  }
  return "";
}

const char* precision_name(Precision p) {
  switch (p) {
    case Precision::Float32: return "Float32";
    case Precision::Fp1220: return "FP1220";
    case Precision::Fp1632: return "FP1632";
    case Precision::Float64: return "Float64";
  }
  return "";
}

const char* frame_name(Frame f) {
  switch (f) {
    case Frame::EastNorthUp: return "EastNorthUp";
    case Frame::NorthEastDown: return "NorthEastDown";
    case Frame::NorthWestUp: return "NorthWestUp";
    case Frame::Invalid: return "Invalid";
  }
  return "";
}

// --- framing --------------------------------------------------------------------------------

void Framer::release() {
  begin_ += consumed_;
  consumed_ = 0;
}

void Framer::compact() {
  if (begin_ == 0) return;
  std::memmove(buf_.data(), buf_.data() + begin_, end_ - begin_);
  end_ -= begin_;
  begin_ = 0;
}

std::size_t Framer::write(const std::uint8_t* data, std::size_t size) {
  release();
  if (end_ + size > buf_.size()) compact();
  const std::size_t n = std::min(size, buf_.size() - end_);
  if (n > 0) std::memcpy(buf_.data() + end_, data, n);
  end_ += n;
  return n;
}

bool Framer::next(Message& out) {
  release();
  for (;;) {
    // Find PRE BID; a lone preamble at the end waits for its next byte.
    while (begin_ < end_ && !(buf_[begin_] == kPreamble && (begin_ + 1 == end_ || buf_[begin_ + 1] == kBusMaster))) {
      ++begin_;
      ++counters_.skipped_bytes;
    }
    const std::size_t have = end_ - begin_;
    if (have < 4) break;
    const std::uint8_t* p = buf_.data() + begin_;
    std::size_t header = 4;
    std::size_t len = p[3];
    if (len == 0xFF) {
      if (have < 6) break;
      header = 6;
      len = be16(p + 4);
      if (len > kMaxPayload) {
        ++counters_.oversize;
        ++counters_.skipped_bytes;
        ++begin_;
        continue;
      }
    }
    const std::size_t total = header + len + 1;
    if (have < total) break;
    std::uint8_t sum = 0;
    for (std::size_t i = 1; i < total; ++i) sum = static_cast<std::uint8_t>(sum + p[i]);
    if (sum != 0) {
      // Give up the preamble only: a real message may start inside this one.
      ++counters_.bad_checksum;
      ++counters_.skipped_bytes;
      ++begin_;
      continue;
    }
    out.mid = p[2];
    out.payload = std::span<const std::uint8_t>(p + header, len);
    out.wire_bytes = total;
    consumed_ = total;
    ++counters_.messages;
    return true;
  }
  // Keep the partial message at the front, so that a whole one always fits behind it.
  compact();
  return false;
}

std::uint8_t checksum(std::uint8_t mid, std::span<const std::uint8_t> payload, std::uint8_t bid) {
  const auto n = static_cast<unsigned>(payload.size() & 0xFFFFU);
  unsigned sum = static_cast<unsigned>(bid) + mid;
  sum += n < 0xFFU ? n : 0xFFU + (n >> 8) + (n & 0xFFU);
  for (std::uint8_t b : payload) sum += b;
  return static_cast<std::uint8_t>(0x100U - (sum & 0xFFU));
}

std::size_t encode(std::uint8_t mid, std::span<const std::uint8_t> payload, std::span<std::uint8_t> out) {
  if (payload.size() > kMaxPayload) return 0;
  const std::size_t header = payload.size() < 0xFF ? 4 : 6;
  const std::size_t total = header + payload.size() + 1;
  if (out.size() < total) return 0;
  out[0] = kPreamble;
  out[1] = kBusMaster;
  out[2] = mid;
  if (header == 4) {
    out[3] = static_cast<std::uint8_t>(payload.size());
  } else {
    out[3] = 0xFF;
    out[4] = static_cast<std::uint8_t>(payload.size() >> 8);
    out[5] = static_cast<std::uint8_t>(payload.size() & 0xFFU);
  }
  if (!payload.empty()) std::memcpy(out.data() + header, payload.data(), payload.size());
  out[total - 1] = checksum(mid, payload);
  return total;
}

// --- payloads -------------------------------------------------------------------------------

ParseResult parse_mtdata2(std::span<const std::uint8_t> payload, MtData2& out) {
  out = MtData2{};
  std::size_t i = 0;
  while (i < payload.size()) {
    if (payload.size() - i < 3) {
      return {Status::Malformed, "MTData2: trailing bytes shorter than an item header", 0};
    }
    const std::uint16_t xdi = be16(payload.data() + i);
    const std::size_t n = payload[i + 2];
    if (payload.size() - i - 3 < n) return {Status::Malformed, "MTData2: item runs past the payload", xdi};
    bool known = true;
    if (!decode_item(xdi, payload.data() + i + 3, n, out, known)) {
      return {Status::Malformed, "MTData2: item size does not match its identifier", xdi};
    }
    if (out.item_count < kMaxItems) out.order[out.item_count] = xdi;
    ++out.item_count;
    if (!known) ++out.unknown_items;
    i += 3 + n;
  }
  return {};
}

ParseResult parse_output_configuration(std::span<const std::uint8_t> payload, OutputConfiguration& out) {
  out = OutputConfiguration{};
  if (payload.size() % 4 != 0) {
    return {Status::Malformed, "output configuration: length is not a whole number of (identifier, rate) pairs", 0};
  }
  if (payload.size() / 4 > out.settings.size()) {
    return {Status::Malformed, "output configuration: more than 32 entries", 0};
  }
  for (std::size_t k = 0; k < payload.size() / 4; ++k) {
    out.settings[k] = {be16(payload.data() + 4 * k), be16(payload.data() + 4 * k + 2)};
  }
  out.count = payload.size() / 4;
  return {};
}

}  // namespace terraind::hal::xbus
