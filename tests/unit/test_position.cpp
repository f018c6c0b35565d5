// Velodyne position packets out of the real captures in ../shared/data/velodyne/pcap.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "capture_frames.hpp"
#include "terraind/hal/velodyne_position.hpp"
#include "test_data.hpp"

using terraind::hal::kMicrosecondsPerHour;
using terraind::hal::parse_position_packet;
using terraind::hal::PositionCounters;
using terraind::hal::PositionPacket;
using terraind::hal::PositionStatus;
namespace nmea = terraind::hal::nmea;

namespace {

/// A data packet's own GPS timestamp: the 4 bytes before its 2 factory bytes.
std::uint32_t data_packet_us(const std::vector<std::uint8_t>& p) {
  return static_cast<std::uint32_t>(p[1200]) | (static_cast<std::uint32_t>(p[1201]) << 8U) |
         (static_cast<std::uint32_t>(p[1202]) << 16U) | (static_cast<std::uint32_t>(p[1203]) << 24U);
}

/// Difference a - b of two µs-past-hour stamps, taking the top-of-hour wrap into account.
std::int64_t hour_diff_us(std::uint32_t a, std::uint32_t b) {
  std::int64_t d = static_cast<std::int64_t>(a) - static_cast<std::int64_t>(b);
  const auto h = static_cast<std::int64_t>(kMicrosecondsPerHour);
  if (d > h / 2) d -= h;
  if (d < -h / 2) d += h;
  return d;
}

struct CaptureCheck {
  int position_packets = 0;
  int with_rmc = 0;
  PositionCounters counters;
};

/// Parses every position packet of a capture and checks each against the data packets
/// around it: the sensor stamps both from the same clock, so a position packet's
/// timestamp lies within a few milliseconds of the data packet before it.
CaptureCheck check_capture(const char* name, bool expect_rmc, int year, int month, int day) {
  CaptureCheck c;
  const auto frames = terraind::test::read_udp_datagrams(
      terraind::test::data(std::string("velodyne/pcap/") + name));
  bool have_data = false;
  std::uint32_t last_data_us = 0;
  std::uint32_t last_pos_us = 0;
  bool have_pos = false;
  for (const auto& f : frames) {
    if (f.dst_port == 2368 && f.payload.size() == 1206) {
      last_data_us = data_packet_us(f.payload);
      have_data = true;
      continue;
    }
    if (f.dst_port != terraind::hal::kPositionPort) continue;
    ++c.position_packets;
    PositionPacket p;
    const PositionStatus st = parse_position_packet(f.payload.data(), f.payload.size(), p);
    c.counters.count(st, p);
    EXPECT_EQ(st, PositionStatus::Ok) << name << ": " << p.error;
    if (st != PositionStatus::Ok) continue;
    if (have_data) {
      EXPECT_LT(std::abs(hour_diff_us(p.gps_timestamp_us, last_data_us)), 5000)
          << name << ": position " << p.gps_timestamp_us << " vs data " << last_data_us;
    }
    if (have_pos) {
      // About 14-18 packets per second, strictly increasing (modulo the hour).
      const auto d = hour_diff_us(p.gps_timestamp_us, last_pos_us);
      EXPECT_GT(d, 0) << name;
      EXPECT_LT(d, 200000) << name;
    }
    last_pos_us = p.gps_timestamp_us;
    have_pos = true;

    EXPECT_EQ(p.has_nmea, expect_rmc) << name;
    if (!p.has_nmea) continue;
    EXPECT_EQ(p.nmea_status, nmea::Status::Ok) << name << ": " << p.nmea_text.data() << ": "
                                               << p.nmea.error;
    EXPECT_EQ(p.nmea.kind, nmea::Formatter::Rmc) << p.nmea_text.data();
    if (p.nmea_status != nmea::Status::Ok || p.nmea.kind != nmea::Formatter::Rmc) continue;
    const nmea::Rmc& r = p.nmea.rmc;
    ++c.with_rmc;
    EXPECT_TRUE(r.valid) << p.nmea_text.data();
    // The HDL-32E captures were recorded around Monterey Bay, California.
    EXPECT_NEAR(r.lat_deg, 37.1, 0.1) << p.nmea_text.data();
    EXPECT_NEAR(r.lon_deg, -121.65, 0.1) << p.nmea_text.data();
    EXPECT_TRUE(r.has_speed);
    EXPECT_LT(r.speed_mps, 40.0);
    EXPECT_EQ(r.year, year);
    EXPECT_EQ(r.month, month);
    EXPECT_EQ(r.day, day);
    // The sentence carries the last whole UTC second; the packet's timestamp counts on
    // from it, so it lies 0-2 s after the sentence's minute and second.
    const double sentence_s = terraind::hal::seconds_past_hour(r.time);
    double lag_s = p.gps_timestamp_us * 1e-6 - sentence_s;
    if (lag_s < -1800.0) lag_s += 3600.0;
    EXPECT_GE(lag_s, 0.0) << p.nmea_text.data() << " at " << p.gps_timestamp_us << " us";
    EXPECT_LT(lag_s, 2.0) << p.nmea_text.data() << " at " << p.gps_timestamp_us << " us";
  }
  return c;
}

}  // namespace

TEST(VelodynePosition, Hdl32eCapturesCarryRmcMatchingTheirTimestamps) {
  // Counts of position packets from ../shared/data/PROVENANCE.md.
  auto shortc = check_capture("hdl32e-short.pcap", true, 2012, 12, 11);
  EXPECT_EQ(shortc.position_packets, 9);
  EXPECT_EQ(shortc.with_rmc, 9);
  auto monterey = check_capture("hdl32e-monterey.pcap", true, 2012, 12, 11);
  EXPECT_EQ(monterey.position_packets, 299);
  EXPECT_EQ(monterey.with_rmc, 299);
  EXPECT_EQ(monterey.counters.nmea.ok, 299U);
  auto example = check_capture("hdl32e-example.pcap", true, 2012, 12, 11);
  EXPECT_EQ(example.position_packets, 100);
  EXPECT_EQ(example.counters.nmea.ok, 100U);
}

TEST(VelodynePosition, FirstPacketOfHdl32eShortByHand) {
  const auto frames = terraind::test::read_udp_datagrams(
      terraind::test::data("velodyne/pcap/hdl32e-short.pcap"));
  for (const auto& f : frames) {
    if (f.dst_port != 8308) continue;
    PositionPacket p;
    ASSERT_EQ(parse_position_packet(f.payload.data(), f.payload.size(), p), PositionStatus::Ok);
    // Bytes 198..201 are 70 c8 86 a5: 0xa586c870 = 2777073776 us = 46 min 17.07 s.
    EXPECT_EQ(p.gps_timestamp_us, 0xa586c870U);
    EXPECT_STREQ(p.nmea_text.data(),
                 "$GPRMC,214616,A,3708.3443,N,12139.4299,W,009.7,040.6,111212,013.8,E,D*0E");
    EXPECT_EQ(p.nmea.rmc.time.hour, 21);
    EXPECT_EQ(p.nmea.rmc.time.minute, 46);
    EXPECT_EQ(p.nmea.rmc.time.second, 16);
    EXPECT_NEAR(p.nmea.rmc.lat_deg, 37.0 + 8.3443 / 60.0, 1e-12);
    EXPECT_NEAR(p.nmea.rmc.lon_deg, -(121.0 + 39.4299 / 60.0), 1e-12);
    EXPECT_NEAR(p.nmea.rmc.speed_mps, 9.7 * 1852.0 / 3600.0, 1e-12);
    EXPECT_DOUBLE_EQ(p.nmea.rmc.course_deg, 40.6);
    EXPECT_DOUBLE_EQ(p.nmea.rmc.magvar_deg, 13.8);
    EXPECT_EQ(p.nmea.rmc.mode, 'D');
    return;
  }
  FAIL() << "no position packet";
}

TEST(VelodynePosition, UtcFromTheSentenceHourAndThePacketCounter) {
  EXPECT_EQ(terraind::hal::days_from_civil(1970, 1, 1), 0);
  EXPECT_EQ(terraind::hal::days_from_civil(2000, 3, 1), 11017);
  EXPECT_EQ(terraind::hal::days_from_civil(2012, 12, 11), 15685);
  EXPECT_EQ(terraind::hal::days_from_civil(1969, 12, 31), -1);
  // The capturing host's clock agreed with GPS time to about a second: each HDL-32E
  // position packet's UTC lies within 2 s of its pcap capture stamp.
  for (const char* name : {"hdl32e-short.pcap", "hdl32e-monterey.pcap", "hdl32e-example.pcap"}) {
    const auto frames = terraind::test::read_udp_datagrams(
        terraind::test::data(std::string("velodyne/pcap/") + name));
    int n = 0;
    for (const auto& f : frames) {
      if (f.dst_port != 8308) continue;
      PositionPacket p;
      ASSERT_EQ(parse_position_packet(f.payload.data(), f.payload.size(), p), PositionStatus::Ok);
      const auto utc = terraind::hal::position_utc_ns(p);
      ASSERT_TRUE(utc.has_value()) << name;
      EXPECT_LT(std::abs(*utc - f.stamp_ns), 2'000'000'000LL) << name << " " << p.nmea_text.data();
      ++n;
    }
    EXPECT_GT(n, 0) << name;
  }
  // Across the top of the hour: sentence 21:59:59, counter already 0.4 s into 22:00.
  nmea::Sentence s;
  const std::string rmc = "$GPRMC,215959,A,3708.3443,N,12139.4299,W,009.7,040.6,111212,013.8,E,D*0B";
  PositionPacket p;
  p.has_nmea = true;
  p.nmea_status = nmea::parse_sentence(reinterpret_cast<const std::uint8_t*>(rmc.data()), rmc.size(), p.nmea);
  ASSERT_EQ(p.nmea_status, nmea::Status::Ok) << p.nmea.error;
  p.gps_timestamp_us = 400'000;
  const std::int64_t day_s = 15685LL * 86400;
  EXPECT_EQ(terraind::hal::position_utc_ns(p), (day_s + 22 * 3600) * 1'000'000'000LL + 400'000'000LL);
  p.gps_timestamp_us = 3'599'900'000U;  // the counter still in 21:59
  EXPECT_EQ(terraind::hal::position_utc_ns(p), (day_s + 21 * 3600) * 1'000'000'000LL + 3'599'900'000'000LL);
  // VLP-16 packets have no sentence: no UTC.
  PositionPacket none;
  EXPECT_FALSE(terraind::hal::position_utc_ns(none).has_value());
}

TEST(VelodynePosition, Vlp16CapturesCarryOnlyATimestamp) {
  auto s = check_capture("vlp16-short.pcap", false, 0, 0, 0);
  EXPECT_EQ(s.position_packets, 16);
  EXPECT_EQ(s.counters.without_nmea, 16U);
  auto l = check_capture("vlp16-90deg.pcap", false, 0, 0, 0);
  EXPECT_EQ(l.position_packets, 367);
  EXPECT_EQ(l.counters.packets, 367U);
  EXPECT_EQ(l.counters.without_nmea, 367U);
}

TEST(VelodynePosition, RejectsAndCountsBadPackets) {
  const auto frames = terraind::test::read_udp_datagrams(
      terraind::test::data("velodyne/pcap/hdl32e-short.pcap"));
  std::vector<std::uint8_t> good;
  for (const auto& f : frames) {
    if (f.dst_port == 8308) {
      good = f.payload;
      break;
    }
  }
  ASSERT_EQ(good.size(), 512U);
  PositionCounters counters;
  PositionPacket p;
  // Short and long payloads.
  for (std::size_t n : {0UL, 1UL, 205UL, 511UL}) {
    const auto st = parse_position_packet(good.data(), n, p);
    EXPECT_EQ(st, PositionStatus::WrongSize) << n;
    counters.count(st, p);
  }
  std::vector<std::uint8_t> longer = good;
  longer.push_back(0);
  counters.count(parse_position_packet(longer.data(), longer.size(), p), p);
  EXPECT_EQ(counters.wrong_size, 5U);
  // A timestamp past the hour.
  auto bad_ts = good;
  bad_ts[198] = 0x00;
  bad_ts[199] = 0x0E;
  bad_ts[200] = 0x27;
  bad_ts[201] = 0xD6;  // 0xD6270E00 = 3,592,883,712 us: just below one hour
  EXPECT_EQ(parse_position_packet(bad_ts.data(), bad_ts.size(), p), PositionStatus::Ok);
  bad_ts[201] = 0xD7;  // 0xD7270E00 = 3,609,660,928 us > 3600 s
  const auto st = parse_position_packet(bad_ts.data(), bad_ts.size(), p);
  EXPECT_EQ(st, PositionStatus::BadTimestamp);
  counters.count(st, p);
  EXPECT_EQ(counters.bad_timestamp, 1U);
  // A corrupted sentence: the packet is fine, the sentence is counted as a bad checksum.
  auto bad_nmea = good;
  bad_nmea[206 + 10] = '9';  // "$GPRMC,214616" -> "$GPRMC,219616"... checksum no longer fits
  ASSERT_EQ(parse_position_packet(bad_nmea.data(), bad_nmea.size(), p), PositionStatus::Ok);
  EXPECT_TRUE(p.has_nmea);
  EXPECT_EQ(p.nmea_status, nmea::Status::BadChecksum);
  counters.count(PositionStatus::Ok, p);
  EXPECT_EQ(counters.nmea.bad_checksum, 1U);
  // A sentence filling the whole area without a terminator is bounded, not overrun.
  auto full = good;
  std::memset(full.data() + 207, 'A', full.size() - 207);
  ASSERT_EQ(parse_position_packet(full.data(), full.size(), p), PositionStatus::Ok);
  EXPECT_EQ(p.nmea_size, nmea::kMaxSentenceBytes);
  EXPECT_NE(p.nmea_status, nmea::Status::Ok);
}
