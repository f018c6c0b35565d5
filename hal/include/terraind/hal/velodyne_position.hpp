// Velodyne position packets (UDP port 8308, 512-byte payload), as a pure parser.
//
// Layout shared by the HDL-32E, HDL-64E S2/S3 and VLP-16 (Velodyne user manuals, "GPS/
// position packet"), offsets into the UDP payload:
//   0..197    HDL-32E: gyro, temperature and accelerometer readings; VLP-16: unused
//   198..201  GPS timestamp, microseconds past the top of the hour, little-endian uint32
//   202       PPS status (VLP-16 and later: 0 absent, 1 synchronising, 2 locked, 3 error;
//             0 on the HDL-32E, which has no such byte)
//   203..205  reserved
//   206..     the last NMEA $GPRMC sentence from the GPS receiver, NUL-padded (72 bytes on
//             the HDL-32E, up to 128 on the VLP-16); all zero when no receiver is attached
// Bytes in, struct out (STYLE.md habit 2): explicit byte order, every offset checked.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

#include "terraind/hal/nmea.hpp"

namespace terraind::hal {

inline constexpr std::size_t kPositionPacketBytes = 512;
inline constexpr std::uint16_t kPositionPort = 8308;
/// Microseconds in one hour: the GPS timestamp counts from 0 to this (exclusive).
inline constexpr std::uint32_t kMicrosecondsPerHour = 3'600'000'000U;

enum class PpsStatus : std::uint8_t { Absent = 0, Synchronizing = 1, Locked = 2, Error = 3, Unknown = 4 };

enum class PositionStatus : std::uint8_t {
  Ok,              ///< timestamp decoded; see has_nmea / nmea_status for the sentence
  WrongSize,       ///< the payload is not 512 bytes
  BadTimestamp,    ///< the timestamp is not below one hour of microseconds
};

struct PositionPacket {
  std::uint32_t gps_timestamp_us = 0;   ///< microseconds past the top of the hour
  std::uint8_t pps_raw = 0;
  PpsStatus pps = PpsStatus::Absent;
  /// A sentence is present when the NMEA area starts with '$'. A packet without one (the
  /// VLP-16 captures, a sensor without GPS) is still Ok.
  bool has_nmea = false;
  nmea::Status nmea_status = nmea::Status::Malformed;  ///< meaningful when has_nmea
  nmea::Sentence nmea;                                ///< decoded sentence (RMC expected)
  std::array<char, nmea::kMaxSentenceBytes + 1> nmea_text{};  ///< as sent, NUL-terminated
  std::size_t nmea_size = 0;
  const char* error = "";                             ///< static text when not Ok
};

/// Parses one position packet payload. `out` is fully overwritten.
[[nodiscard]] PositionStatus parse_position_packet(const std::uint8_t* data, std::size_t size,
                                                   PositionPacket& out);

/// Counters of a position packet stream.
struct PositionCounters {
  std::uint64_t packets = 0;         ///< decoded (PositionStatus::Ok)
  std::uint64_t wrong_size = 0;
  std::uint64_t bad_timestamp = 0;
  std::uint64_t without_nmea = 0;    ///< Ok, but no sentence in the packet
  nmea::Counters nmea;               ///< the embedded sentences, by outcome
  void count(PositionStatus s, const PositionPacket& p);
};

/// Seconds past the hour of an RMC time (minute * 60 + second + fraction), for comparing
/// the sentence with the packet's own timestamp.
[[nodiscard]] double seconds_past_hour(const nmea::UtcTime& t);

/// Days from 1970-01-01 to a proleptic Gregorian date (negative before 1970).
[[nodiscard]] std::int64_t days_from_civil(int year, unsigned month, unsigned day);

/// The packet's timestamp as UTC, ns since the Unix epoch: the hour comes from the embedded
/// RMC's date and time, the position within it from the packet's own µs-past-hour counter
/// (which the sensor locks to the receiver's PPS). A counter that has wrapped into the next
/// hour while the sentence still names the previous one (or the reverse) is put in the right
/// hour. Empty when the packet has no valid, dated RMC sentence (a VLP-16 without GPS).
[[nodiscard]] std::optional<std::int64_t> position_utc_ns(const PositionPacket& p);

}  // namespace terraind::hal
