// Velodyne position packet parser (see velodyne_position.hpp for the layout).
#include "terraind/hal/velodyne_position.hpp"

namespace terraind::hal {
namespace {

constexpr std::size_t kTimestampOffset = 198;
constexpr std::size_t kPpsOffset = 202;
constexpr std::size_t kNmeaOffset = 206;

[[nodiscard]] std::uint32_t le32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8U) |
         (static_cast<std::uint32_t>(p[2]) << 16U) | (static_cast<std::uint32_t>(p[3]) << 24U);
}

}  // namespace

PositionStatus parse_position_packet(const std::uint8_t* data, std::size_t size,
                                     PositionPacket& out) {
  out = PositionPacket{};
  if (data == nullptr || size != kPositionPacketBytes) {
    out.error = "position packet payload is not 512 bytes";
    return PositionStatus::WrongSize;
  }
  out.gps_timestamp_us = le32(data + kTimestampOffset);
  out.pps_raw = data[kPpsOffset];
  out.pps = out.pps_raw <= 3 ? static_cast<PpsStatus>(out.pps_raw) : PpsStatus::Unknown;
  if (out.gps_timestamp_us >= kMicrosecondsPerHour) {
    out.error = "GPS timestamp is not below 3600 s of microseconds";
    return PositionStatus::BadTimestamp;
  }

  // The sentence runs to its CR LF or the NUL padding, at most kMaxSentenceBytes.
  const std::size_t area = size - kNmeaOffset;
  const std::size_t limit = area < nmea::kMaxSentenceBytes ? area : nmea::kMaxSentenceBytes;
  const std::uint8_t* s = data + kNmeaOffset;
  if (s[0] != '$') return PositionStatus::Ok;  // no receiver: no sentence, not an error
  out.has_nmea = true;
  std::size_t n = 0;
  while (n < limit && s[n] != 0 && s[n] != '\r' && s[n] != '\n') ++n;
  for (std::size_t i = 0; i < n; ++i) out.nmea_text[i] = static_cast<char>(s[i]);
  out.nmea_text[n] = '\0';
  out.nmea_size = n;
  out.nmea_status = nmea::parse_sentence(s, n, out.nmea);
  return PositionStatus::Ok;
}

void PositionCounters::count(PositionStatus s, const PositionPacket& p) {
  switch (s) {
    case PositionStatus::Ok:
      ++packets;
      if (p.has_nmea) {
        nmea.count(p.nmea_status);
      } else {
        ++without_nmea;
      }
      break;
    case PositionStatus::WrongSize: ++wrong_size; break;
    case PositionStatus::BadTimestamp: ++bad_timestamp; break;
  }
}

double seconds_past_hour(const nmea::UtcTime& t) {
  return static_cast<double>(t.minute) * 60.0 + static_cast<double>(t.second) +
         static_cast<double>(t.nanosecond) * 1e-9;
}

}  // namespace terraind::hal
