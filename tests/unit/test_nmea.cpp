// NMEA 0183 parser against real receiver logs, checked against gpsd's own decoding.
//
// ../shared/data/gnss-nmea/X.log is raw receiver output from gpsd's regression suite;
// X.log.chk is what gpsd printed while reading it: each sentence echoed, followed by the
// JSON reports it caused. The TPV report after an RMC or GGA sentence carries gpsd's time,
// latitude, longitude and fix mode, an independent reference for this parser.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "terraind/hal/nmea.hpp"
#include "test_data.hpp"

namespace nmea = terraind::hal::nmea;

namespace {

std::vector<std::string> read_lines(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  EXPECT_TRUE(in.good()) << "cannot open " << p;
  std::vector<std::string> out;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    out.push_back(line);
  }
  return out;
}

nmea::Status parse(const std::string& s, nmea::Sentence& out) {
  return nmea::parse_sentence(reinterpret_cast<const std::uint8_t*>(s.data()), s.size(), out);
}

/// Raw value of a key in a flat JSON object line (gpsd's TPV reports are flat).
std::optional<std::string> json_value(const std::string& line, const std::string& key) {
  const std::string k = "\"" + key + "\":";
  const auto at = line.find(k);
  if (at == std::string::npos) return std::nullopt;
  std::size_t b = at + k.size();
  std::size_t e = b;
  if (line[b] == '"') {
    e = line.find('"', b + 1);
    return line.substr(b + 1, e - b - 1);
  }
  while (e < line.size() && line[e] != ',' && line[e] != '}') ++e;
  return line.substr(b, e - b);
}

struct Comparison {
  int sentences = 0;   ///< RMC/GGA sentences with a TPV report after them
  int times = 0;
  int positions = 0;
  int modes = 0;
};

/// Walks X.log and X.log.chk together and compares every RMC/GGA with gpsd's next TPV.
Comparison compare_with_gpsd(const std::string& name) {
  const auto log = read_lines(terraind::test::data("gnss-nmea/" + name));
  const auto chk = read_lines(terraind::test::data("gnss-nmea/" + name + ".chk"));
  Comparison c;
  std::vector<std::string> sentences;
  for (const auto& l : log) {
    if (!l.empty() && l[0] != '#') sentences.push_back(l);
  }
  std::size_t k = 0;  // index into sentences
  for (std::size_t i = 0; i < chk.size(); ++i) {
    if (chk[i].empty() || chk[i][0] == '{') continue;
    // gpsd echoes every sentence of the log in order: the two files stay aligned.
    EXPECT_LT(k, sentences.size()) << name;
    if (k >= sentences.size()) return c;
    EXPECT_EQ(chk[i], sentences[k]) << name << ": logs out of step";
    const std::string& s = sentences[k++];
    nmea::Sentence out;
    const nmea::Status st = parse(s, out);
    if (out.kind == nmea::Formatter::Other) continue;
    EXPECT_EQ(st, nmea::Status::Ok) << name << ": " << s << ": " << out.error;
    if (st != nmea::Status::Ok) continue;
    // gpsd reports (TPV) once per cycle, after the cycle's last sentence; a cycle's RMC
    // and GGA carry the same time. The reference is the first TPV after this sentence,
    // used only when it belongs to the same second (a new cycle starts otherwise).
    const bool rmc = out.kind == nmea::Formatter::Rmc;
    const nmea::UtcTime& t = rmc ? out.rmc.time : out.gga.time;
    if (!t.present) continue;
    std::optional<std::string> tpv;
    for (std::size_t j = i + 1; j < chk.size(); ++j) {
      if (chk[j].rfind("{\"class\":\"TPV\"", 0) == 0) {
        tpv = chk[j];
        break;
      }
    }
    if (!tpv) continue;
    auto gt = json_value(*tpv, "time");
    if (!gt || gt->size() < 20) continue;
    const int hh = std::stoi(gt->substr(11, 2));
    const int mm = std::stoi(gt->substr(14, 2));
    const double ss = std::stod(gt->substr(17, gt->size() - 18));
    if (hh != t.hour || mm != t.minute || static_cast<int>(ss) != t.second) continue;
    ++c.sentences;
    const bool has_pos = rmc ? out.rmc.has_position : out.gga.has_position;
    const double lat = rmc ? out.rmc.lat_deg : out.gga.lat_deg;
    const double lon = rmc ? out.rmc.lon_deg : out.gga.lon_deg;
    // Time of day: gpsd writes "YYYY-MM-DDThh:mm:ss.sssZ"; its date part comes from its
    // own week-rollover logic, so only the time of day is compared (the second matched
    // above, here the fraction).
    EXPECT_NEAR(t.second + t.nanosecond * 1e-9, ss, 5e-4) << name << ": " << s;
    ++c.times;
    // Position: gpsd prints 9 decimals.
    auto glat = json_value(*tpv, "lat");
    auto glon = json_value(*tpv, "lon");
    if (glat && glon && has_pos) {
      EXPECT_NEAR(lat, std::stod(*glat), 1e-8) << name << ": " << s;
      EXPECT_NEAR(lon, std::stod(*glon), 1e-8) << name << ": " << s;
      ++c.positions;
    }
    // Fix mode (1 none, 2 2D, 3 3D): an RMC's status A means a fix, V none; a GGA of
    // quality 0 means no fix (for quality > 0 gpsd's mode also depends on GSA/altitude).
    if (auto gm = json_value(*tpv, "mode")) {
      const int mode = std::stoi(*gm);
      if (rmc) {
        EXPECT_EQ(out.rmc.valid, mode >= 2) << name << ": " << s << " gpsd mode " << mode;
        ++c.modes;
      } else if (out.gga.quality == 0) {
        EXPECT_EQ(mode, 1) << name << ": " << s;
        ++c.modes;
      }
    }
  }
  EXPECT_EQ(k, sentences.size()) << name << ": gpsd's echo ends early";
  return c;
}

/// "$" + body + "*hh" with the body's XOR checksum, to build inputs with bad fields.
std::string with_checksum(const std::string& body) {
  unsigned x = 0;
  for (char ch : body) x ^= static_cast<unsigned char>(ch);
  const char* hex = "0123456789ABCDEF";
  return "$" + body + "*" + hex[(x >> 4U) & 0xFU] + hex[x & 0xFU];
}

nmea::Counters count_log(const std::string& name) {
  nmea::Counters counters;
  for (const auto& l : read_lines(terraind::test::data("gnss-nmea/" + name))) {
    if (l.empty() || l[0] == '#') continue;
    nmea::Sentence out;
    counters.count(parse(l, out));
  }
  return counters;
}

}  // namespace

TEST(Nmea, MatchesGpsdOnNavilockNl2008u) {
  const Comparison c = compare_with_gpsd("nl2008u.log");
  EXPECT_GE(c.times, 15);
  EXPECT_GE(c.positions, 15);
  EXPECT_GE(c.modes, 9);
}

TEST(Nmea, MatchesGpsdOnSeveralReceivers) {
  // u-blox 5, MediaTek, SiRF IV (BU-353S4), SkyTraq with DGPS, Telit, u-blox ZED-F9P,
  // Navika, SiRFstar V, Navilock NL-551E.
  for (const char* name : {"ublox-lea-5h.log", "mt3339.log", "bu353s4.log", "skytraq-dgps.log",
                           "telit-he910.log", "ublox-zed-f9p-nmea.log", "navika-100-fix.log",
                           "sirfstarv-nmea.log", "nl551e.log"}) {
    const Comparison c = compare_with_gpsd(name);
    std::cout << name << ": " << c.sentences << " sentences compared, " << c.positions
              << " positions, " << c.modes << " fix modes\n";
    EXPECT_GE(c.sentences, 10) << name;
    EXPECT_GE(c.times, 10) << name;
    EXPECT_GE(c.modes, 5) << name;
  }
}

TEST(Nmea, DecodesRmcAndGgaFieldByField) {
  // The first fix of nl2008u.log, values worked out by hand from the text.
  nmea::Sentence out;
  ASSERT_EQ(parse("$GNRMC,091232.000,A,4813.0535,N,00824.8697,E,0.00,0.00,101015,,,A,V*06\r\n", out),
            nmea::Status::Ok)
      << out.error;
  EXPECT_STREQ(out.talker.data(), "GN");
  EXPECT_STREQ(out.formatter.data(), "RMC");
  ASSERT_EQ(out.kind, nmea::Formatter::Rmc);
  EXPECT_TRUE(out.rmc.time.present);
  EXPECT_EQ(out.rmc.time.ns_of_day(), ((9LL * 60 + 12) * 60 + 32) * 1'000'000'000LL);
  EXPECT_TRUE(out.rmc.valid);
  EXPECT_NEAR(out.rmc.lat_deg, 48.0 + 13.0535 / 60.0, 1e-12);
  EXPECT_NEAR(out.rmc.lon_deg, 8.0 + 24.8697 / 60.0, 1e-12);
  EXPECT_TRUE(out.rmc.has_speed);
  EXPECT_EQ(out.rmc.speed_mps, 0.0);
  ASSERT_TRUE(out.rmc.has_date);
  EXPECT_EQ(out.rmc.year, 2015);
  EXPECT_EQ(out.rmc.month, 10);
  EXPECT_EQ(out.rmc.day, 10);
  EXPECT_FALSE(out.rmc.has_magvar);
  EXPECT_EQ(out.rmc.mode, 'A');

  ASSERT_EQ(parse("$GNGGA,091232.000,4813.0535,N,00824.8697,E,1,12,0.7,765.8,M,47.4,M,,0000*45", out),
            nmea::Status::Ok)
      << out.error;
  ASSERT_EQ(out.kind, nmea::Formatter::Gga);
  EXPECT_EQ(out.gga.quality, 1);
  EXPECT_EQ(out.gga.satellites, 12);
  EXPECT_DOUBLE_EQ(out.gga.hdop, 0.7);
  EXPECT_DOUBLE_EQ(out.gga.altitude_msl_m, 765.8);
  EXPECT_DOUBLE_EQ(out.gga.geoid_separation_m, 47.4);

  // Southern / western hemispheres, speed in knots, magnetic variation west.
  ASSERT_EQ(parse("$GPRMC,214350,V,4023.8600,N,00339.1630,W,10.8,0.0,140605,2.5,W,S*21", out),
            nmea::Status::Ok)
      << out.error;
  EXPECT_FALSE(out.rmc.valid);
  EXPECT_NEAR(out.rmc.lon_deg, -(3.0 + 39.1630 / 60.0), 1e-12);
  EXPECT_NEAR(out.rmc.speed_mps, 10.8 * 1852.0 / 3600.0, 1e-12);
  EXPECT_DOUBLE_EQ(out.rmc.magvar_deg, -2.5);
  EXPECT_EQ(out.rmc.year, 2005);
}

TEST(Nmea, CountsTheBrokenSentencesOfRealLogs) {
  // Found by reading the logs: garmin-geko201.log line 223 "$GPBOD,,T,,M,,*" has a '*'
  // without digits; sl869.log line 9 is a $GPTXT cut before its checksum; ublox-8.log
  // has a line of binary noise (line 10) and ends in an RMC cut mid-field.
  const auto garmin = count_log("garmin-geko201.log");
  EXPECT_EQ(garmin.malformed, 1U);
  EXPECT_EQ(garmin.bad_checksum, 0U);
  EXPECT_EQ(garmin.ok + garmin.unsupported, 212U);
  const auto sl869 = count_log("sl869.log");
  EXPECT_EQ(sl869.no_checksum, 1U);
  EXPECT_EQ(sl869.ok + sl869.unsupported, 165U);
  const auto ublox = count_log("ublox-8.log");
  EXPECT_EQ(ublox.no_checksum, 1U);
  EXPECT_EQ(ublox.malformed, 1U);
  EXPECT_EQ(ublox.ok + ublox.unsupported, 1007U);
  // Every RMC and GGA sentence of a clean log decodes.
  const auto nl = count_log("nl2008u.log");
  EXPECT_EQ(nl.ok, 18U);  // 9 RMC + 9 GGA
  EXPECT_EQ(nl.malformed + nl.bad_checksum + nl.no_checksum, 0U);
}

TEST(Nmea, DetectsEveryCorruptedCharacter) {
  const std::string good =
      "$GNGGA,091232.000,4813.0535,N,00824.8697,E,1,12,0.7,765.8,M,47.4,M,,0000*45";
  nmea::Sentence out;
  ASSERT_EQ(parse(good, out), nmea::Status::Ok);
  // Any single changed character between '$' and '*' breaks the XOR checksum.
  for (std::size_t i = 1; i < good.size() - 3; ++i) {
    std::string bad = good;
    bad[i] = static_cast<char>(bad[i] ^ 0x01);
    const nmea::Status st = parse(bad, out);
    EXPECT_TRUE(st == nmea::Status::BadChecksum || st == nmea::Status::Malformed) << bad;
  }
  // Cut at every length: never Ok, never a read past the end (ASan build).
  for (std::size_t n = 0; n + 1 < good.size(); ++n) {
    std::vector<std::uint8_t> cut(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(n));
    EXPECT_NE(nmea::parse_sentence(cut.data(), cut.size(), out), nmea::Status::Ok) << n;
  }
  // Field errors are named.
  EXPECT_EQ(parse(with_checksum("GPRMC,256199,A,4813.0535,N,00824.8697,E,0.00,0.00,101015,,,A"),
                  out),
            nmea::Status::Malformed);
  EXPECT_NE(std::string(out.error).find("time"), std::string::npos) << out.error;
  EXPECT_EQ(parse(with_checksum("GPGGA,091232.000,4813.0535,N,00824.8697,E"), out),
            nmea::Status::Malformed);  // too few fields
  EXPECT_EQ(parse(with_checksum("GPGGA,091232.000,4813.0535,S,00824.8697,X,1,,,,,,,,"), out),
            nmea::Status::Malformed);
  EXPECT_NE(std::string(out.error).find("longitude"), std::string::npos) << out.error;
  EXPECT_EQ(parse(with_checksum("GPGGA,091232.000,4873.0535,N,00824.8697,E,1,,,,,,,,"), out),
            nmea::Status::Malformed);  // 73 minutes
  EXPECT_EQ(parse(with_checksum("GPGGA,091232.000,4813.0535,S,00824.8697,W,1,,,,,,,,"), out),
            nmea::Status::Ok);
  EXPECT_LT(out.gga.lat_deg, 0.0);
  EXPECT_LT(out.gga.lon_deg, 0.0);
  EXPECT_EQ(parse("$GPGGA,1,2*00", out), nmea::Status::BadChecksum);
  EXPECT_EQ(parse("$GPGGA,1,2", out), nmea::Status::NoChecksum);
  EXPECT_EQ(parse("GPGGA,1,2*00", out), nmea::Status::Malformed);
}

TEST(Nmea, LineAssemblerSplitsARawStream) {
  // The whole of ublox-8.log as one byte stream (as from a serial port): gpsd comments
  // hold no '$', binary noise and the cut last sentence must not disturb the others.
  const auto path = terraind::test::data("gnss-nmea/ublox-8.log");
  std::ifstream in(path, std::ios::binary);
  ASSERT_TRUE(in.good());
  std::string bytes(static_cast<std::size_t>(std::filesystem::file_size(path)), '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(in.good());
  nmea::LineAssembler a;
  nmea::Counters counters;
  std::uint64_t rmc = 0;
  for (char ch : bytes) {
    if (a.push(static_cast<std::uint8_t>(ch))) {
      nmea::Sentence out;
      const nmea::Status st = nmea::parse_sentence(a.data(), a.size(), out);
      counters.count(st);
      if (st == nmea::Status::Ok && out.kind == nmea::Formatter::Rmc) ++rmc;
    }
  }
  // Line 10's binary noise ends in a whole, valid $GNRMC: read line by line it is one
  // malformed line, but the stream splitter restarts at its '$' and recovers it.
  EXPECT_EQ(counters.ok + counters.unsupported, 1008U);
  EXPECT_EQ(rmc, 72U);  // 73 lines hold an RMC; the last one is cut
  EXPECT_EQ(a.overlong(), 0U);
  // An overlong line is dropped and counted, and the next sentence still comes through.
  nmea::LineAssembler b;
  for (int i = 0; i < 300; ++i) (void)b.push('$');
  const std::string next = "\n$GPGGA,,,,,,0,,,,M,,M,,*66\r\n";
  int lines = 0;
  for (char ch : std::string(1, '$') + std::string(200, 'A') + next) {
    if (b.push(static_cast<std::uint8_t>(ch))) {
      ++lines;
      nmea::Sentence out;
      EXPECT_EQ(nmea::parse_sentence(b.data(), b.size(), out), nmea::Status::Ok);
    }
  }
  EXPECT_EQ(lines, 1);
  EXPECT_EQ(b.overlong(), 1U);
}
