// Xbus framing and MTData2 decoding against real Xsens MTi output.
//
// ../shared/data/imu-xsens-mtdata2/N/ holds five captures of 100 MTData2 messages each
// (output.bin, as the device sent them), the same messages one hex line each
// (messages.golden), the values an independent decoder read from them (output.golden: one
// block per message, one "Name(Frame,Precision):" line per item followed by its values), and
// the output configuration the device ran with (outputconfig.bin / .golden). The five differ in
// number format (Float32, FP12.20, FP16.32, Float64) and in the quantities configured.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "terraind/hal/xbus.hpp"
#include "test_data.hpp"

namespace xbus = terraind::hal::xbus;

namespace {

std::vector<std::string> read_lines(const std::filesystem::path& p) {
  std::ifstream in(p);
  EXPECT_TRUE(in.good()) << "cannot open " << p;
  std::vector<std::string> out;
  std::string line;
  while (std::getline(in, line)) out.push_back(line);
  return out;
}

std::filesystem::path capture(int n) {
  return terraind::test::data("imu-xsens-mtdata2/" + std::to_string(n));
}

struct Frame {
  std::uint8_t mid = 0;
  std::vector<std::uint8_t> payload;
  std::size_t wire_bytes = 0;
};

/// Feeds `bytes` through a Framer `chunk` bytes at a time and collects what comes out.
std::vector<Frame> frames_of(const std::vector<std::uint8_t>& bytes, std::size_t chunk, xbus::Framer& f) {
  std::vector<Frame> out;
  const std::uint8_t* p = bytes.data();
  std::size_t n = bytes.size();
  while (n > 0) {
    const std::size_t k = f.write(p, std::min(n, chunk));
    p += k;
    n -= k;
    xbus::Message m;
    while (f.next(m)) out.push_back({m.mid, {m.payload.begin(), m.payload.end()}, m.wire_bytes});
  }
  return out;
}

std::string hex(const std::uint8_t* p, std::size_t n) {
  std::string s;
  char b[3];
  for (std::size_t i = 0; i < n; ++i) {
    std::snprintf(b, sizeof b, "%02x", p[i]);
    s += b;
  }
  return s;
}

using KeyValues = std::vector<std::pair<std::string, double>>;

/// One item as the reference decoder printed it.
struct GoldenItem {
  std::string header;  ///< "Acceleration(Float32)"
  KeyValues values;
};

/// "2019-01-20T13:47:24.1219Z" as the fields of the UTCTime item.
KeyValues utc_fields(const std::string& s) {
  int y = 0, mo = 0, d = 0, h = 0, mi = 0, se = 0;
  EXPECT_EQ(std::sscanf(s.c_str(), "%4d-%2d-%2dT%2d:%2d:%2d", &y, &mo, &d, &h, &mi, &se), 6) << s;
  double ns = 0.0;
  const auto dot = s.find('.');
  if (dot != std::string::npos) {
    std::string frac = s.substr(dot + 1, s.size() - dot - 2);
    frac.resize(9, '0');
    ns = std::stod(frac);
  }
  return {{"year", y}, {"month", mo}, {"day", d}, {"hour", h}, {"minute", mi}, {"second", se}, {"ns", ns}};
}

std::vector<std::vector<GoldenItem>> read_golden(const std::filesystem::path& p) {
  std::vector<std::vector<GoldenItem>> messages(1);
  for (const std::string& line : read_lines(p)) {
    if (line.empty()) {
      if (!messages.back().empty()) messages.emplace_back();
      continue;
    }
    if (line[0] != ' ') {
      messages.back().push_back({line.substr(0, line.size() - 1), {}});
      continue;
    }
    EXPECT_FALSE(messages.back().empty()) << line;
    GoldenItem& item = messages.back().back();
    const std::string v = line.substr(2);
    const std::string name = item.header.substr(0, item.header.find('('));
    if (name == "UTCTime") {
      item.values = utc_fields(v);
    } else if (name == "StatusWord" || name == "StatusByte") {
      item.values.emplace_back("", static_cast<double>(std::stoull(v, nullptr, 2)));
    } else if (const auto colon = v.find(':'); colon != std::string::npos) {
      item.values.emplace_back(v.substr(0, colon), std::stod(v.substr(colon + 1)));
    } else {
      item.values.emplace_back("", std::stod(v));
    }
  }
  if (messages.back().empty()) messages.pop_back();
  return messages;
}

/// The header the reference decoder prints for an identifier: the frame for orientation and
/// velocity, the number format for every floating-point quantity.
std::string header_of(std::uint16_t xdi) {
  const std::uint16_t type = xbus::type_of(xdi);
  const bool floating = type != 0x1010 && type != 0x1020 && type != 0x1060 && type != 0x1070 &&
                        type != 0x3010 && type != 0x7010 && type != 0x7020 && type != 0xE010 && type != 0xE020;
  const bool framed = (type & 0xFF00U) == 0x2000 || (type & 0xFF00U) == 0xD000;
  std::string h = xbus::xdi_name(xdi);
  if (!floating) return h;
  h += "(";
  if (framed) h += std::string(xbus::frame_name(xbus::frame_of(xdi))) + ",";
  return h + xbus::precision_name(xbus::precision_of(xdi)) + ")";
}

template <std::size_t N>
KeyValues vec(const xbus::Values<N>& v, std::vector<std::string> keys) {
  EXPECT_TRUE(v.present);
  KeyValues out;
  for (std::size_t i = 0; i < N; ++i) out.emplace_back(keys[i], v.v[i]);
  return out;
}

/// What the decoder made of the item with identifier `xdi`, in the reference's terms.
KeyValues decoded(std::uint16_t xdi, const xbus::MtData2& m) {
  const std::vector<std::string> xyz{"X", "Y", "Z"}, q{"Q0", "Q1", "Q2", "Q3"};
  switch (static_cast<xbus::Xdi>(xbus::type_of(xdi))) {
    case xbus::Xdi::PacketCounter: return {{"", m.packet_counter}};
    case xbus::Xdi::SampleTimeFine: return {{"", m.sample_time_fine}};
    case xbus::Xdi::SampleTimeCoarse: return {{"", m.sample_time_coarse}};
    case xbus::Xdi::StatusByte: return {{"", m.status_byte}};
    case xbus::Xdi::StatusWord: return {{"", m.status_word}};
    case xbus::Xdi::BaroPressure: return {{"", m.baro_pressure_pa}};
    case xbus::Xdi::UtcTime:
      return {{"year", m.utc.year}, {"month", m.utc.month}, {"day", m.utc.day}, {"hour", m.utc.hour},
              {"minute", m.utc.minute}, {"second", m.utc.second}, {"ns", m.utc.nanosecond}};
    case xbus::Xdi::Temperature: return vec(m.temperature, {""});
    case xbus::Xdi::AltitudeEllipsoid: return vec(m.altitude_ellipsoid, {""});
    case xbus::Xdi::LatLon: return vec(m.lat_lon, {"Lat", "Lon"});
    case xbus::Xdi::Quaternion: return vec(m.quaternion, q);
    case xbus::Xdi::DeltaQ: return vec(m.delta_q, q);
    case xbus::Xdi::RotationMatrix: return vec(m.rotation_matrix, {"A", "B", "C", "D", "E", "F", "G", "H", "I"});
    case xbus::Xdi::EulerAngles: return vec(m.euler_angles, xyz);
    case xbus::Xdi::DeltaV: return vec(m.delta_v, xyz);
    case xbus::Xdi::Acceleration: return vec(m.acceleration, xyz);
    case xbus::Xdi::FreeAcceleration: return vec(m.free_acceleration, xyz);
    case xbus::Xdi::AccelerationHR: return vec(m.acceleration_hr, xyz);
    case xbus::Xdi::RateOfTurn: return vec(m.rate_of_turn, xyz);
    case xbus::Xdi::RateOfTurnHR: return vec(m.rate_of_turn_hr, xyz);
    case xbus::Xdi::MagneticField: return vec(m.magnetic_field, xyz);
    case xbus::Xdi::PositionEcef: return vec(m.position_ecef, xyz);
    case xbus::Xdi::VelocityXyz: return vec(m.velocity, xyz);
    case xbus::Xdi::GnssPvtData: {
      const xbus::GnssPvt& g = m.gnss_pvt;
      EXPECT_TRUE(g.present);
      return {{"ITOW", g.itow_ms}, {"Year", g.year}, {"Month", g.month}, {"Day", g.day}, {"Hour", g.hour},
              {"Min", g.minute}, {"Sec", g.second}, {"Valid", g.valid}, {"TAcc", g.time_accuracy_ns},
              {"Nano", g.nano}, {"FixType", g.fix_type}, {"Flags", g.flags}, {"NumSV", g.num_sv},
              {"Reserved1", g.reserved1}, {"Lon", g.lon_1e7deg}, {"Lat", g.lat_1e7deg}, {"Height", g.height_mm},
              {"HMSL", g.height_msl_mm}, {"HAcc", g.h_accuracy_mm}, {"VAcc", g.v_accuracy_mm},
              {"VelN", g.vel_n_mmps}, {"VelE", g.vel_e_mmps}, {"VelD", g.vel_d_mmps},
              {"GSpeed", g.ground_speed_mmps}, {"HeadMot", g.heading_motion_1e5deg},
              {"SAcc", g.speed_accuracy_mmps}, {"HeadAcc", g.heading_accuracy_1e5deg},
              {"HeadVeh", g.heading_vehicle_1e5deg}, {"GDOP", g.gdop}, {"PDOP", g.pdop}, {"TDOP", g.tdop},
              {"VDOP", g.vdop}, {"HDOP", g.hdop}, {"NDOP", g.ndop}, {"EDOP", g.edop}};
    }
    case xbus::Xdi::GnssSatInfo: {
      const xbus::GnssSatInfo& s = m.gnss_sat_info;
      EXPECT_TRUE(s.present);
      return {{"ITOW", s.itow_ms}, {"NumSVS", s.num_svs}, {"Res1", s.reserved[0]}, {"Res2", s.reserved[1]},
              {"Res3", s.reserved[2]}};
    }
  }
  ADD_FAILURE() << "no reference form for identifier " << xdi;
  return {};
}

}  // namespace

TEST(Xbus, DecodesFiveRealCapturesAsTheReferenceDecoderDid) {
  std::size_t items = 0, vector_values = 0;
  for (int n = 1; n <= 5; ++n) {
    SCOPED_TRACE("capture " + std::to_string(n));
    xbus::Framer framer;
    const auto frames = frames_of(terraind::test::read_bytes(capture(n) / "output.bin"), 4096, framer);
    const auto golden = read_golden(capture(n) / "output.golden");
    ASSERT_EQ(frames.size(), 100U);
    ASSERT_EQ(golden.size(), frames.size());
    EXPECT_EQ(framer.counters().messages, 100U);
    EXPECT_EQ(framer.counters().bad_checksum, 0U);
    EXPECT_EQ(framer.counters().skipped_bytes, 0U);
    EXPECT_EQ(framer.pending(), 0U);
    for (std::size_t k = 0; k < frames.size(); ++k) {
      SCOPED_TRACE("message " + std::to_string(k));
      ASSERT_EQ(frames[k].mid, static_cast<std::uint8_t>(xbus::Mid::MtData2));
      xbus::MtData2 m;
      const xbus::ParseResult r = xbus::parse_mtdata2(frames[k].payload, m);
      ASSERT_EQ(r.status, xbus::Status::Ok) << r.error << " (identifier " << r.bad_xdi << ")";
      EXPECT_EQ(m.unknown_items, 0U);
      ASSERT_EQ(m.item_count, golden[k].size());
      for (std::size_t i = 0; i < m.item_count; ++i) {
        const std::uint16_t xdi = m.order[i];
        EXPECT_EQ(header_of(xdi), golden[k][i].header);
        // Exact: every format converts to double without rounding, and the reference
        // printed each value with the digits that round-trip.
        EXPECT_EQ(decoded(xdi, m), golden[k][i].values) << golden[k][i].header;
        if (golden[k][i].values.size() > 1 && golden[k][i].values[0].first == "X") ++vector_values;
        ++items;
      }
    }
  }
  EXPECT_GT(items, 4000U);
  EXPECT_GT(vector_values, 1500U);
}

TEST(Xbus, ReencodedMessagesAreTheDeviceBytes) {
  // messages.golden: the device's messages, preamble to checksum, one hex line each. Encoding
  // what the framer handed out must give them back, checksum included.
  for (int n = 1; n <= 5; ++n) {
    SCOPED_TRACE("capture " + std::to_string(n));
    xbus::Framer framer;
    const auto frames = frames_of(terraind::test::read_bytes(capture(n) / "output.bin"), 1, framer);
    const auto lines = read_lines(capture(n) / "messages.golden");
    ASSERT_EQ(frames.size(), lines.size());
    std::array<std::uint8_t, xbus::kMaxMessage> buf{};
    for (std::size_t k = 0; k < frames.size(); ++k) {
      const std::size_t len = xbus::encode(frames[k].mid, frames[k].payload, buf);
      ASSERT_GT(len, 0U);
      EXPECT_EQ(hex(buf.data(), len), lines[k]) << "message " << k;
    }
  }
}

TEST(Xbus, MessagesHoldOnlyWhatTheOutputConfigurationAsks) {
  for (int n = 1; n <= 5; ++n) {
    SCOPED_TRACE("capture " + std::to_string(n));
    xbus::OutputConfiguration cfg;
    const auto bytes = terraind::test::read_bytes(capture(n) / "outputconfig.bin");
    ASSERT_EQ(xbus::parse_output_configuration(bytes, cfg).status, xbus::Status::Ok);
    const auto lines = read_lines(capture(n) / "outputconfig.golden");
    ASSERT_EQ(lines.size(), 2 * cfg.count);
    for (std::size_t i = 0; i < cfg.count; ++i) {
      EXPECT_EQ(header_of(cfg.settings[i].xdi) + ":", lines[2 * i]);
      const std::string rate = cfg.settings[i].rate_hz == xbus::kRateMax
                                   ? "Max" : std::to_string(cfg.settings[i].rate_hz) + " Hz";
      EXPECT_EQ("  " + rate, lines[2 * i + 1]);
    }
    xbus::Framer framer;
    std::size_t pvt = 0;
    for (const Frame& f : frames_of(terraind::test::read_bytes(capture(n) / "output.bin"), 333, framer)) {
      xbus::MtData2 m;
      ASSERT_EQ(xbus::parse_mtdata2(f.payload, m).status, xbus::Status::Ok);
      for (std::size_t i = 0; i < m.item_count; ++i) {
        bool configured = false;
        for (std::size_t j = 0; j < cfg.count; ++j) configured |= cfg.settings[j].xdi == m.order[i];
        EXPECT_TRUE(configured) << header_of(m.order[i]);
      }
      pvt += m.gnss_pvt.present ? 1 : 0;
    }
    // GNSS PVT at 4 Hz within 100 messages at 100 Hz: about one in 25.
    EXPECT_GE(pvt, 3U);
    EXPECT_LE(pvt, 5U);
  }
  // 13 entries and a stray byte: not a whole number of pairs.
  auto odd = terraind::test::read_bytes(capture(1) / "outputconfig.bin");
  odd.push_back(0);
  xbus::OutputConfiguration cfg;
  const xbus::ParseResult r = xbus::parse_output_configuration(odd, cfg);
  EXPECT_EQ(r.status, xbus::Status::Malformed);
  EXPECT_NE(std::string(r.error).find("pairs"), std::string::npos) << r.error;
}

TEST(Xbus, FramerResynchronisesAfterCorruptionAndCountsEveryLoss) {
  const auto clean = terraind::test::read_bytes(capture(1) / "output.bin");
  xbus::Framer ref;
  const auto good = frames_of(clean, 4096, ref);
  ASSERT_EQ(good.size(), 100U);
  // Offsets of the messages in the stream.
  std::vector<std::size_t> at{0};
  for (const Frame& f : good) at.push_back(at.back() + f.wire_bytes);
  ASSERT_EQ(at.back(), clean.size());

  {  // a flipped payload bit: that message alone is lost
    auto bytes = clean;
    bytes[at[10] + 20] ^= 0x04;
    xbus::Framer f;
    const auto got = frames_of(bytes, 97, f);
    EXPECT_EQ(got.size(), 99U);
    EXPECT_EQ(f.counters().bad_checksum, 1U);
    EXPECT_EQ(f.counters().skipped_bytes, at[11] - at[10]);
    EXPECT_EQ(got[10].payload, good[11].payload);
  }
  {  // a length byte corrupted upwards: the message would swallow its successors, but the
     // failed checksum gives up its preamble only and the next message is found again
    auto bytes = clean;
    bytes[at[20] + 3] = 0xF0;
    xbus::Framer f;
    const auto got = frames_of(bytes, 4096, f);
    EXPECT_EQ(got.size(), 99U);
    EXPECT_GE(f.counters().bad_checksum, 1U);
    EXPECT_EQ(got[20].payload, good[21].payload);
    EXPECT_EQ(got.back().payload, good.back().payload);
  }
  {  // noise between messages, a false start among it, and an oversize extended length
    std::vector<std::uint8_t> bytes(clean.begin(), clean.begin() + static_cast<std::ptrdiff_t>(at[50]));
    const std::vector<std::uint8_t> noise{0x00, 0x13, 0xFA, 0x00, 0xFA, 0xFF, 0x36, 0xFF, 0x10, 0x00, 0x55};
    bytes.insert(bytes.end(), noise.begin(), noise.end());
    bytes.insert(bytes.end(), clean.begin() + static_cast<std::ptrdiff_t>(at[50]), clean.end());
    xbus::Framer f;
    const auto got = frames_of(bytes, 1, f);
    ASSERT_EQ(got.size(), 100U);
    EXPECT_EQ(f.counters().oversize, 1U);
    EXPECT_EQ(f.counters().skipped_bytes, noise.size());
    EXPECT_EQ(got[50].payload, good[50].payload);
  }
  {  // cut mid-message: the part waits, nothing is handed out or counted as lost
    const std::vector<std::uint8_t> bytes(clean.begin(), clean.begin() + static_cast<std::ptrdiff_t>(at[3] + 9));
    xbus::Framer f;
    EXPECT_EQ(frames_of(bytes, 4096, f).size(), 3U);
    EXPECT_EQ(f.pending(), 9U);
    EXPECT_EQ(f.counters().skipped_bytes, 0U);
  }
}

TEST(Xbus, ExtendedLengthMessagesRoundTrip) {
  // 300 bytes of items: past 254, so LEN 0xFF and two length bytes. 100 unknown items of
  // 0 bytes (identifier 0xA0F0) are skipped and counted, not refused.
  std::vector<std::uint8_t> payload;
  for (int i = 0; i < 100; ++i) payload.insert(payload.end(), {0xA0, 0xF0, 0x00});
  std::array<std::uint8_t, xbus::kMaxMessage> buf{};
  const std::size_t len = xbus::encode(0x36, payload, buf);
  ASSERT_EQ(len, 300U + 7U);
  EXPECT_EQ(buf[3], 0xFF);
  EXPECT_EQ(buf[4], 0x01);
  EXPECT_EQ(buf[5], 0x2C);
  xbus::Framer f;
  const std::vector<std::uint8_t> bytes(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(len));
  const auto got = frames_of(bytes, 64, f);
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(got[0].payload, payload);
  xbus::MtData2 m;
  ASSERT_EQ(xbus::parse_mtdata2(got[0].payload, m).status, xbus::Status::Ok);
  EXPECT_EQ(m.item_count, 100U);
  EXPECT_EQ(m.unknown_items, 100U);
  EXPECT_EQ(xbus::encode(0x36, std::vector<std::uint8_t>(xbus::kMaxPayload + 1), buf), 0U);
}

TEST(Xbus, FixedPointFormatsAndMalformedItems) {
  // Acceleration in FP12.20 (-1.0, 0.5, 2^-20) and in FP16.32 (-0.5, 3.25, -2^-32).
  const std::vector<std::uint8_t> p1220{0x40, 0x21, 12, 0xFF, 0xF0, 0x00, 0x00, 0x00, 0x08, 0x00, 0x00,
                                        0x00, 0x00, 0x00, 0x01};
  xbus::MtData2 m;
  ASSERT_EQ(xbus::parse_mtdata2(p1220, m).status, xbus::Status::Ok);
  EXPECT_EQ(m.acceleration.v[0], -1.0);
  EXPECT_EQ(m.acceleration.v[1], 0.5);
  EXPECT_EQ(m.acceleration.v[2], 1.0 / 1048576.0);
  EXPECT_EQ(xbus::precision_of(m.acceleration.xdi), xbus::Precision::Fp1220);
  const std::vector<std::uint8_t> p1632{0x40, 0x22, 18, 0x80, 0x00, 0x00, 0x00, 0xFF, 0xFF, 0x40, 0x00, 0x00,
                                        0x00, 0x00, 0x03, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
  ASSERT_EQ(xbus::parse_mtdata2(p1632, m).status, xbus::Status::Ok);
  EXPECT_EQ(m.acceleration.v[0], -0.5);
  EXPECT_EQ(m.acceleration.v[1], 3.25);
  EXPECT_EQ(m.acceleration.v[2], -1.0 / 4294967296.0);
  // Velocity in north-east-down, Float64.
  std::vector<std::uint8_t> ned{0xD0, 0x17, 24};
  for (double v : {1.5, -2.0, 0.25}) {
    const auto bits = std::bit_cast<std::uint64_t>(v);
    for (int s = 56; s >= 0; s -= 8) ned.push_back(static_cast<std::uint8_t>(bits >> s));
  }
  ASSERT_EQ(xbus::parse_mtdata2(ned, m).status, xbus::Status::Ok);
  EXPECT_EQ(xbus::frame_of(m.velocity.xdi), xbus::Frame::NorthEastDown);
  EXPECT_EQ(m.velocity.v[1], -2.0);

  // Float32 acceleration announced with 8 bytes: the size does not fit the identifier.
  const std::vector<std::uint8_t> wrong{0x10, 0x20, 2, 0x01, 0x02, 0x40, 0x20, 8, 0, 0, 0, 0, 0, 0, 0, 0};
  xbus::ParseResult r = xbus::parse_mtdata2(wrong, m);
  EXPECT_EQ(r.status, xbus::Status::Malformed);
  EXPECT_EQ(r.bad_xdi, 0x4020);
  EXPECT_NE(std::string(r.error).find("size"), std::string::npos) << r.error;
  EXPECT_TRUE(m.has_packet_counter);  // the items before the bad one are kept
  EXPECT_EQ(m.packet_counter, 0x0102);
  // An item running past the payload, and trailing bytes too short for an item header.
  r = xbus::parse_mtdata2(std::vector<std::uint8_t>{0x10, 0x20, 4, 0x01, 0x02}, m);
  EXPECT_EQ(r.status, xbus::Status::Malformed);
  EXPECT_NE(std::string(r.error).find("past"), std::string::npos) << r.error;
  r = xbus::parse_mtdata2(std::vector<std::uint8_t>{0x10, 0x20}, m);
  EXPECT_EQ(r.status, xbus::Status::Malformed);
  // A GNSS satellite list whose count disagrees with its length.
  r = xbus::parse_mtdata2(std::vector<std::uint8_t>{0x70, 0x20, 12, 0, 0, 0, 1, 2, 0, 0, 0, 1, 2, 3, 4}, m);
  EXPECT_EQ(r.status, xbus::Status::Malformed);
  EXPECT_EQ(r.bad_xdi, 0x7020);
}

TEST(Xbus, RotationMatrixIsSentColumnByColumn) {
  // Capture 5 holds the orientation twice per message, as a quaternion and as a rotation
  // matrix: the matrix built from the quaternion equals a..i read column by column.
  xbus::Framer framer;
  std::size_t both = 0;
  for (const Frame& f : frames_of(terraind::test::read_bytes(capture(5) / "output.bin"), 4096, framer)) {
    xbus::MtData2 m;
    ASSERT_EQ(xbus::parse_mtdata2(f.payload, m).status, xbus::Status::Ok);
    if (!m.quaternion.present || !m.rotation_matrix.present) continue;
    const auto& q = m.quaternion.v;
    const double r[3][3] = {
        {1 - 2 * (q[2] * q[2] + q[3] * q[3]), 2 * (q[1] * q[2] - q[0] * q[3]), 2 * (q[1] * q[3] + q[0] * q[2])},
        {2 * (q[1] * q[2] + q[0] * q[3]), 1 - 2 * (q[1] * q[1] + q[3] * q[3]), 2 * (q[2] * q[3] - q[0] * q[1])},
        {2 * (q[1] * q[3] - q[0] * q[2]), 2 * (q[2] * q[3] + q[0] * q[1]), 1 - 2 * (q[1] * q[1] + q[2] * q[2])}};
    for (int row = 0; row < 3; ++row) {
      for (int col = 0; col < 3; ++col) {
        EXPECT_NEAR(m.rotation_matrix.v[static_cast<std::size_t>(3 * col + row)], r[row][col], 1e-5)
            << "row " << row << " col " << col;
      }
    }
    ++both;
  }
  EXPECT_GT(both, 50U);
}
