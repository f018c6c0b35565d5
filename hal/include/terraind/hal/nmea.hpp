// NMEA 0183 sentences from GNSS receivers ($--RMC, $--GGA), as a pure parser.
//
// Bytes in, a fixed-size struct out (STYLE.md habit 2): no allocation, no locale, every
// field bounds-checked. Used for the GPS serial port and for the sentence a Velodyne embeds
// in its position packets (velodyne_position.hpp). Any talker is accepted ("GP", "GN",
// "GL", ...): the sentence formatter ("RMC", "GGA") decides how the fields are read.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace terraind::hal::nmea {

/// NMEA 0183 limits a sentence to 82 characters including "$" and CR LF; real receivers
/// (u-blox with NMEA 4.1 extensions, Hemisphere) exceed it, so lines up to this length are
/// accepted and longer ones are counted as overlong.
inline constexpr std::size_t kMaxSentenceBytes = 128;

enum class Status : std::uint8_t {
  Ok,           ///< checksum verified, a supported sentence decoded into `Sentence`
  Unsupported,  ///< checksum verified, but a formatter this parser does not decode (GSV, ...)
  BadChecksum,  ///< the "*hh" checksum does not match the bytes
  NoChecksum,   ///< no "*hh" at all (NMEA 0183 makes it mandatory for RMC and GGA)
  Malformed,    ///< framing or a field is wrong; Sentence::error names what
};

enum class Formatter : std::uint8_t { Other, Rmc, Gga };

/// UTC time of day from an "hhmmss.sss" field.
struct UtcTime {
  bool present = false;
  std::uint8_t hour = 0, minute = 0, second = 0;
  std::uint32_t nanosecond = 0;
  /// Time of day in ns since 00:00:00 UTC.
  [[nodiscard]] std::int64_t ns_of_day() const {
    return ((static_cast<std::int64_t>(hour) * 60 + minute) * 60 + second) * 1'000'000'000LL +
           nanosecond;
  }
};

/// Recommended minimum data ($--RMC).
struct Rmc {
  UtcTime time;
  bool valid = false;            ///< status field 'A' (data valid); 'V' = receiver warning
  bool has_date = false;
  std::uint16_t year = 0;        ///< 4 digits: two-digit years 80..99 -> 19xx, 00..79 -> 20xx
  std::uint8_t month = 0, day = 0;
  bool has_position = false;
  double lat_deg = 0.0;          ///< WGS84, north positive
  double lon_deg = 0.0;          ///< WGS84, east positive
  bool has_speed = false;
  double speed_mps = 0.0;        ///< speed over ground (the sentence gives knots)
  bool has_course = false;
  double course_deg = 0.0;       ///< course over ground, true north, degrees
  bool has_magvar = false;
  double magvar_deg = 0.0;       ///< magnetic variation, east positive
  char mode = '\0';              ///< NMEA 2.3 mode indicator (A, D, E, N, ...); '\0' absent
};

/// Fix data ($--GGA).
struct Gga {
  UtcTime time;
  bool has_position = false;
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  std::uint8_t quality = 0;      ///< 0 no fix, 1 GPS, 2 DGPS, 4 RTK fixed, 5 RTK float, 6 DR, ...
  bool has_satellites = false;
  std::uint8_t satellites = 0;
  bool has_hdop = false;
  double hdop = 0.0;
  bool has_altitude = false;
  double altitude_msl_m = 0.0;   ///< antenna altitude above mean sea level
  bool has_geoid_separation = false;
  double geoid_separation_m = 0.0;
};

struct Sentence {
  std::array<char, 3> talker{};     ///< e.g. "GP" (NUL-terminated; proprietary "P" sentences: "P")
  std::array<char, 8> formatter{};  ///< e.g. "RMC" (NUL-terminated)
  Formatter kind = Formatter::Other;
  Rmc rmc;                          ///< meaningful when kind == Rmc
  Gga gga;                          ///< meaningful when kind == Gga
  const char* error = "";           ///< static text naming what is wrong when not Ok
};

/// Parses one sentence, "$" to "*hh", with or without the trailing CR LF. `out` is fully
/// overwritten. Never reads outside [data, data + size).
[[nodiscard]] Status parse_sentence(const std::uint8_t* data, std::size_t size, Sentence& out);

/// Counters of a sentence stream: nothing is dropped without being counted.
struct Counters {
  std::uint64_t ok = 0;
  std::uint64_t unsupported = 0;
  std::uint64_t bad_checksum = 0;
  std::uint64_t no_checksum = 0;
  std::uint64_t malformed = 0;
  std::uint64_t overlong = 0;       ///< lines longer than kMaxSentenceBytes (LineAssembler)
  void count(Status s);
};

/// Splits a serial byte stream into sentences (a pure state machine, PX4 style): bytes
/// before a '$' or '!' are skipped, a line ends at CR or LF; overlong and cut lines are
/// dropped and counted. The line lives in a fixed buffer until the next push().
class LineAssembler {
 public:
  /// Feeds one byte; returns true when line() holds a complete sentence.
  [[nodiscard]] bool push(std::uint8_t byte);
  [[nodiscard]] const std::uint8_t* data() const { return buf_.data(); }
  [[nodiscard]] std::size_t size() const { return size_; }
  [[nodiscard]] std::uint64_t overlong() const { return overlong_; }
  [[nodiscard]] std::uint64_t skipped_bytes() const { return skipped_; }
  /// Lines cut short by a new start character before their end of line.
  [[nodiscard]] std::uint64_t cut_lines() const { return cut_; }

 private:
  std::array<std::uint8_t, kMaxSentenceBytes> buf_{};
  std::size_t size_ = 0;
  bool in_line_ = false;
  bool discarding_ = false;   ///< inside an overlong line, until its end
  bool complete_ = false;
  std::uint64_t overlong_ = 0;
  std::uint64_t skipped_ = 0;
  std::uint64_t cut_ = 0;
};

}  // namespace terraind::hal::nmea
