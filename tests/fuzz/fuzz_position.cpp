// libFuzzer target for the NMEA 0183 parser, its line splitter and the Velodyne position
// packet parser (hal/src/position). Built by tests/fuzz/CMakeLists.txt under
// -DTERRAIND_FUZZ=ON (clang-14 sub-build, see tests/cmake/fuzz.cmake). Any input is (a) one sentence, (b) a serial byte stream
// split into lines, (c) a position packet of its own length and (d) the same bytes padded or
// cut to a 512-byte packet, so the sentence area is reached. Besides ASan/UBSan findings,
// a decoded value outside its documented range stops the run.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "terraind/hal/nmea.hpp"
#include "terraind/hal/velodyne_position.hpp"
#include "fuzz_util.hpp"

namespace nmea = terraind::hal::nmea;

namespace {

using terraind::fuzz::check;

void check_time(const nmea::UtcTime& t) {
  if (!t.present) return;
  check(t.hour < 24 && t.minute < 60 && t.second <= 60 && t.nanosecond < 1'000'000'000U);
}

void check_sentence(nmea::Status st, const nmea::Sentence& s) {
  check(s.error != nullptr);
  check(s.talker[2] == '\0');
  check(s.formatter[s.formatter.size() - 1] == '\0');
  if (st != nmea::Status::Ok) return;
  if (s.kind == nmea::Formatter::Rmc) {
    const nmea::Rmc& r = s.rmc;
    check_time(r.time);
    if (r.has_position) check(std::fabs(r.lat_deg) <= 90.0 && std::fabs(r.lon_deg) <= 180.0);
    if (r.has_speed) check(r.speed_mps >= 0.0 && std::isfinite(r.speed_mps));
    if (r.has_course) check(r.course_deg >= 0.0 && r.course_deg <= 360.0);
    if (r.has_date) check(r.month >= 1 && r.month <= 12 && r.day >= 1 && r.day <= 31);
  } else if (s.kind == nmea::Formatter::Gga) {
    const nmea::Gga& g = s.gga;
    check_time(g.time);
    if (g.has_position) check(std::fabs(g.lat_deg) <= 90.0 && std::fabs(g.lon_deg) <= 180.0);
    check(g.quality <= 9);
    if (g.has_altitude) check(std::isfinite(g.altitude_msl_m));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  nmea::Sentence s;
  check_sentence(nmea::parse_sentence(data, size, s), s);

  nmea::LineAssembler lines;
  nmea::Counters counters;
  for (std::size_t i = 0; i < size; ++i) {
    if (lines.push(data[i])) {
      check(lines.size() <= nmea::kMaxSentenceBytes);
      const nmea::Status st = nmea::parse_sentence(lines.data(), lines.size(), s);
      check_sentence(st, s);
      counters.count(st);
    }
  }

  terraind::hal::PositionPacket p;
  terraind::hal::PositionCounters pc;
  auto st = terraind::hal::parse_position_packet(data, size, p);
  pc.count(st, p);
  check((st == terraind::hal::PositionStatus::WrongSize) == (size != terraind::hal::kPositionPacketBytes));

  std::array<std::uint8_t, terraind::hal::kPositionPacketBytes> packet{};
  std::memcpy(packet.data(), data, size < packet.size() ? size : packet.size());
  st = terraind::hal::parse_position_packet(packet.data(), packet.size(), p);
  pc.count(st, p);
  if (st == terraind::hal::PositionStatus::Ok) {
    check(p.gps_timestamp_us < terraind::hal::kMicrosecondsPerHour);
    check(p.nmea_size <= nmea::kMaxSentenceBytes && p.nmea_text[p.nmea_size] == '\0');
    if (p.has_nmea) check_sentence(p.nmea_status, p.nmea);
    (void)terraind::hal::position_utc_ns(p);
  }
  return 0;
}
