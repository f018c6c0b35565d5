// Velodyne position packet parser (see velodyne_position.hpp for the layout).
#include "terraind/hal/velodyne_position.hpp"
#include "../byte_order.hpp"

namespace terraind::hal {
namespace {

constexpr std::size_t kTimestampOffset = 198;
constexpr std::size_t kPpsOffset = 202;
constexpr std::size_t kNmeaOffset = 206;

using bytes::le32;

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

std::int64_t days_from_civil(int year, unsigned month, unsigned day) {
  // Eras of 400 years (146097 days) starting on 1 March, so that the leap day ends a year.
  const int y = year - (month <= 2 ? 1 : 0);
  const int era = (y >= 0 ? y : y - 399) / 400;
  const auto yoe = static_cast<unsigned>(y - era * 400);                      // [0, 399]
  const unsigned mp = month > 2 ? month - 3 : month + 9;                       // March = 0
  const unsigned doy = (153 * mp + 2) / 5 + day - 1;                           // [0, 365]
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;                  // [0, 146096]
  return static_cast<std::int64_t>(era) * 146097 + static_cast<std::int64_t>(doe) - 719468;
}

std::optional<std::int64_t> position_utc_ns(const PositionPacket& p) {
  if (!p.has_nmea || p.nmea_status != nmea::Status::Ok || p.nmea.kind != nmea::Formatter::Rmc) {
    return std::nullopt;
  }
  const nmea::Rmc& r = p.nmea.rmc;
  if (!r.valid || !r.has_date || !r.time.present) return std::nullopt;
  std::int64_t hour_start_s = days_from_civil(r.year, r.month, r.day) * 86400 +
                              static_cast<std::int64_t>(r.time.hour) * 3600;
  const double sentence_s = seconds_past_hour(r.time);
  const double counter_s = static_cast<double>(p.gps_timestamp_us) * 1e-6;
  // The two disagree by about a second at most; half an hour apart means a wrap.
  if (counter_s < sentence_s - 1800.0) hour_start_s += 3600;
  if (counter_s > sentence_s + 1800.0) hour_start_s -= 3600;
  return hour_start_s * 1'000'000'000LL + static_cast<std::int64_t>(p.gps_timestamp_us) * 1000;
}

}  // namespace terraind::hal
