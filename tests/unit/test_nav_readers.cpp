// The EKF's serial inputs (daemon/nav_readers.hpp): the Xsens and NMEA decoders on the real
// recordings of ../shared/data, the clock anchor, and a reader thread carrying a real capture
// from a pseudo-terminal into its ring.
#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iterator>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "pty_test_util.hpp"
#include "terraind/config/config.hpp"
#include "terraind/daemon/nav_readers.hpp"
#include "terraind/hal/serial_port.hpp"
#include "terraind/pipeline/egomotion/geodetic.hpp"
#include "terraind/pipeline/egomotion/navigator.hpp"
#include "test_data.hpp"

namespace ego = terraind::egomotion;
namespace td = terraind::daemon;
using terraind::NavSensorMetrics;
using terraind::test::Pty;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::vector<std::uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << path;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string data(const std::string& rel) { return std::string(TERRAIND_DATA_DIR) + "/" + rel; }

struct Collect final : td::NavSink {
  std::vector<ego::NavMeasurement> all;
  void put(const ego::NavMeasurement& m) override { all.push_back(m); }
  [[nodiscard]] std::vector<ego::NavMeasurement> of(ego::NavKind k) const {
    std::vector<ego::NavMeasurement> out;
    for (const auto& m : all) {
      if (m.kind == k) out.push_back(m);
    }
    return out;
  }
};

/// Feeds `bytes` in `chunk`-byte reads, each "arriving" `gap_ns` after the last: the bursts a
/// USB-serial adapter delivers, with no regard for where messages begin.
template <typename Decoder>
void feed(Decoder& d, const std::vector<std::uint8_t>& bytes, std::size_t chunk, std::int64_t gap_ns, Collect& out,
          NavSensorMetrics& m, std::int64_t t0 = 1'000'000'000'000) {
  std::int64_t t = t0;
  for (std::size_t i = 0; i < bytes.size(); i += chunk) {
    d.feed(std::span<const std::uint8_t>(bytes.data() + i, std::min(chunk, bytes.size() - i)), t, out, m);
    t += gap_ns;
  }
}

double wrap(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

}  // namespace

TEST(NavReaders, ClockAnchorKeepsTheDeviceStepsAndFollowsTheLeastDelayedArrival) {
  ego::ClockAnchor a(1000, 1e-4, 50);  // a device clock wrapping every 1000 ns; 50 ns out of order at most
  // Device steps of 10; arrivals with a delay of 5 to 40 (the least: 5).
  const std::array<std::int64_t, 6> delay{40, 5, 30, 20, 35, 10};
  std::int64_t prev = 0;
  for (int k = 0; k < 6; ++k) {
    const std::int64_t dev = (990 + 10 * k) % 1000;  // wraps after the second
    const std::int64_t host = a.host_time(dev, 100'000 + 10 * k + delay[static_cast<std::size_t>(k)]);
    EXPECT_LE(host, 100'000 + 10 * k + delay[static_cast<std::size_t>(k)]) << "never after arrival";
    if (k >= 2) {
      EXPECT_EQ(host - prev, 10) << k;  // the device's step, once the least delay is seen
    }
    prev = host;
  }
  EXPECT_EQ(prev, 100'000 + 50 + 5);  // device time + the least delay seen
  // A sample made 30 ns before the last (out of order): mapped there, the anchor unchanged.
  EXPECT_EQ(a.host_time(10, 100'100), prev - 30);
  EXPECT_EQ(a.host_time(50, 100'070), prev + 10);
  EXPECT_EQ(a.restarts(), 0U);
  (void)a.host_time(940, 200'000);  // 110 back (890 on, more than half a period): a reset
  EXPECT_EQ(a.restarts(), 1U);
}

TEST(NavReaders, ImuDecoderTurnsARealXsensCaptureIntoRatesAttitudeAndFixes) {
  const auto bytes = read_bytes(data("imu-xsens-mtdata2/1/output.bin"));
  terraind::config::ImuConfig c;
  c.gnss = true;
  td::ImuDecoder d(c);
  Collect out;
  NavSensorMetrics m;
  // 150 bytes every 20 ms: bursts of one to two messages, arriving no faster than the device
  // made them (100 Hz, about 110 bytes a message).
  feed(d, bytes, 150, 20'000'000, out, m);
  EXPECT_EQ(m.messages.get(), 100U);
  EXPECT_EQ(m.bad.get(), 0U);
  EXPECT_EQ(m.bytes.get(), bytes.size());
  const auto rates = out.of(ego::NavKind::Rates), att = out.of(ego::NavKind::Attitude), fix = out.of(ego::NavKind::Fix);
  EXPECT_EQ(rates.size(), 96U);
  ASSERT_EQ(att.size(), 95U);  // the checks below read the first of each
  ASSERT_EQ(fix.size(), 76U);
  // The device samples at 100 Hz (some samples lack a rate of turn: steps of 2 or 13
  // samples); its steps survive the bursty 20 ms arrivals, to 0.1 % (the anchor's drift
  // allowance, and a least delay found later).
  for (std::size_t k = 1; k < rates.size(); ++k) {
    const std::int64_t step = rates[k].t_ns - rates[k - 1].t_ns;
    const std::int64_t ticks = (step + 5'000'000) / 10'000'000;
    EXPECT_GE(ticks, 1) << k;
    EXPECT_NEAR(static_cast<double>(step), 1e7 * static_cast<double>(ticks), 1e4 * static_cast<double>(ticks)) << k;
  }
  // ENU Euler angles in NWU: roll and pitch as given, the yaw a quarter turn less (first
  // message: -99.4618, 0.1331, -179.1906 deg).
  EXPECT_NEAR(att.front().v[0], -99.4618 * kDeg, 1e-4);
  EXPECT_NEAR(att.front().v[1], 0.1331 * kDeg, 1e-4);
  EXPECT_NEAR(att.front().v[2], wrap((-179.1906 - 90.0) * kDeg), 1e-4);
  EXPECT_DOUBLE_EQ(att.front().sigma, 0.5 * kDeg);
  EXPECT_EQ(att.front().sigma2, 0.0);  // sigma_yaw_deg 0: the yaw is not used
  EXPECT_NEAR(fix.front().v[0], 57.6794, 1e-3);
  EXPECT_NEAR(fix.front().v[1], 11.8826, 1e-3);
}

TEST(NavReaders, ImuMountingTurnsTheUnitsAxesIntoTheVehicles) {
  // The unit of capture 1 stands on its side (roll -99.46 deg, pitch 0.13 deg). Told so, the
  // vehicle it is mounted on is level, and its rates come out in the vehicle's axes.
  const auto bytes = read_bytes(data("imu-xsens-mtdata2/1/output.bin"));
  terraind::config::ImuConfig c;
  c.mount_rpy_deg = {-99.4618, 0.1331, 0.0};
  td::ImuDecoder d(c);
  Collect out;
  NavSensorMetrics m;
  feed(d, bytes, 64, 1'000'000, out, m);
  const auto att = out.of(ego::NavKind::Attitude);
  ASSERT_FALSE(att.empty());
  EXPECT_NEAR(att.front().v[0], 0.0, 1e-4);
  EXPECT_NEAR(att.front().v[1], 0.0, 1e-4);
  EXPECT_NEAR(att.front().v[2], wrap((-179.1906 - 90.0) * kDeg), 1e-4);  // the heading stays
  // Without the mounting the same unit reads 99 deg of roll.
  td::ImuDecoder plain{terraind::config::ImuConfig{}};
  Collect out2;
  feed(plain, bytes, 64, 1'000'000, out2, m);
  const auto rates = out.of(ego::NavKind::Rates), raw = out2.of(ego::NavKind::Rates);
  ASSERT_EQ(rates.size(), raw.size());
  // A turn about x by the roll (the pitch of 0.13 deg mixes in 0.2 % of the other axes).
  const double r = -99.4618 * kDeg;
  for (std::size_t k = 0; k < rates.size(); ++k) {
    EXPECT_NEAR(rates[k].v[0], raw[k].v[0], 3e-5);
    EXPECT_NEAR(rates[k].v[1], std::cos(r) * raw[k].v[1] - std::sin(r) * raw[k].v[2], 3e-5);
    EXPECT_NEAR(rates[k].v[2], std::sin(r) * raw[k].v[1] + std::cos(r) * raw[k].v[2], 3e-5);
  }
}

TEST(NavReaders, ImuDecoderCountsACorruptedMessageAndKeepsTheRest) {
  auto bytes = read_bytes(data("imu-xsens-mtdata2/2/output.bin"));
  bytes[bytes.size() / 2] ^= 0x5A;  // inside a message: its checksum fails
  td::ImuDecoder d{terraind::config::ImuConfig{}};
  Collect out;
  NavSensorMetrics m;
  feed(d, bytes, 200, 2'000'000, out, m);
  EXPECT_EQ(m.bad.get(), 1U);
  EXPECT_EQ(m.messages.get(), 99U);
}

TEST(NavReaders, GpsDecoderTurnsARealDgpsDriveIntoFixesSpeedsAndCourses) {
  const auto bytes = read_bytes(data("gnss-nmea/rst39.log"));
  terraind::config::GpsConfig c;
  c.uere_m = 2.0;
  td::GpsDecoder d(c);
  Collect out;
  NavSensorMetrics m;
  feed(d, bytes, 300, 200'000'000, out, m);  // about 4 sentences a read, no faster than made
  const auto fix = out.of(ego::NavKind::Fix), speed = out.of(ego::NavKind::Speed), course = out.of(ego::NavKind::Course);
  ASSERT_GE(fix.size(), 30U);  // the checks below read the first of each
  ASSERT_EQ(speed.size(), 4U);
  ASSERT_EQ(course.size(), 4U);  // all at 4.3-4.8 m/s, above min_course_speed_mps
  EXPECT_EQ(m.bad.get(), 0U);
  // GGA at 10 Hz: the fixes' time of day steps by 100 ms whatever the arrivals.
  for (std::size_t k = 1; k < fix.size(); ++k) {
    EXPECT_NEAR(static_cast<double>(fix[k].t_ns - fix[k - 1].t_ns), 1e8, 1e4) << k;
  }
  EXPECT_NEAR(fix.front().v[0], 42.0 + 5.733715 / 60.0, 1e-9);
  EXPECT_NEAR(fix.front().v[1], -(88.0 + 2.040978 / 60.0), 1e-9);
  EXPECT_DOUBLE_EQ(fix.front().sigma, 2.0 * 1.0);  // uere x HDOP 1.0
  EXPECT_NEAR(speed.front().v[0], 9.415 * 1852.0 / 3600.0, 1e-9);
  EXPECT_NEAR(course.front().v[0], -21.404 * kDeg, 1e-9);  // clockwise from north -> NWU yaw
  // each course goes in just before the speed of its sentence, which takes its direction
  // (egomotion::Navigator: driving backwards)
  int pairs = 0;
  for (std::size_t k = 0; k + 1 < out.all.size(); ++k) {
    if (out.all[k].kind != ego::NavKind::Course) continue;
    EXPECT_EQ(out.all[k + 1].kind, ego::NavKind::Speed) << k;
    EXPECT_EQ(out.all[k + 1].t_ns, out.all[k].t_ns) << k;
    ++pairs;
  }
  EXPECT_EQ(pairs, 4);
}

TEST(NavReaders, GpsDecoderRefusesASimulatorsFixes) {
  // A Garmin Geko in its simulator mode: RMC status V, GGA quality 8. Nothing of it is a
  // measurement; every sentence is counted.
  const auto bytes = read_bytes(data("gnss-nmea/garmin-geko201.log"));
  td::GpsDecoder d{terraind::config::GpsConfig{}};
  Collect out;
  NavSensorMetrics m;
  feed(d, bytes, 128, 10'000'000, out, m);
  EXPECT_TRUE(out.all.empty());
  EXPECT_GE(m.messages.get(), 36U);  // 18 RMC + 18 GGA
  EXPECT_EQ(m.unused.get() + m.bad.get() >= m.messages.get(), true);
}

TEST(NavReaders, ReaderThreadCarriesARealCaptureFromAPtyIntoItsRing) {
  Pty pty;
  REQUIRE_PTY(pty);
  const auto bytes = read_bytes(data("imu-xsens-mtdata2/3/output.bin"));
  terraind::hal::TtyConfig t;
  t.device = pty.slave();
  t.baud = 115200;
  auto port = std::make_unique<terraind::hal::TtySerialPort>(t);
  const terraind::config::Config cfg = terraind::config::load_string("", "test", ".");
  td::NavRing ring(64);  // fewer slots than the capture's measurements: the rest is counted
  NavSensorMetrics m;
  terraind::RtLog log(16, terraind::LogLevel::Info);
  {
    td::NavReader reader(std::move(port), terraind::NavSensor::Imu, cfg, ring, m, log);
    for (std::size_t i = 0; i < bytes.size(); i += 128) {
      pty.write_all(bytes.data() + i, std::min<std::size_t>(128, bytes.size() - i));
      std::this_thread::sleep_for(std::chrono::microseconds(300));
    }
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (m.bytes.get() < bytes.size() && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }  // stops and joins
  EXPECT_EQ(m.bytes.get(), bytes.size());
  EXPECT_EQ(m.messages.get(), 100U);
  EXPECT_EQ(m.measurements.get(), 64U);
  EXPECT_EQ(m.measurements.get() + m.ring_full.get(), 96U + 95U);  // rates + attitude
  ego::NavMeasurement first;
  ASSERT_TRUE(ring.try_pop(first));
  EXPECT_EQ(first.kind, ego::NavKind::Rates);
}

TEST(NavReaders, ImuDecoderTakesTheQuaternionWhereTheUnitSendsNoEulerAngles) {
  // Capture 5 (an MTi set up for quaternion and rotation matrix output, no Euler angles, no
  // rates): the attitude comes from the quaternion, and equals the one the unit's own rotation
  // matrix of the same message gives (ENU, read column by column).
  const auto bytes = read_bytes(data("imu-xsens-mtdata2/5/output.bin"));
  td::ImuDecoder d{terraind::config::ImuConfig{}};
  Collect out;
  NavSensorMetrics m;
  feed(d, bytes, 128, 10'000'000, out, m);
  const auto att = out.of(ego::NavKind::Attitude);
  EXPECT_EQ(att.size(), 92U);
  EXPECT_TRUE(out.of(ego::NavKind::Rates).empty());
  // The matrices, parsed on their own.
  terraind::hal::xbus::Framer f;
  std::vector<Eigen::Vector3d> from_matrix;
  std::size_t done = 0;
  while (done < bytes.size()) {
    done += f.write(bytes.data() + done, bytes.size() - done);
    terraind::hal::xbus::Message msg;
    while (f.next(msg)) {
      terraind::hal::xbus::MtData2 md;
      if (terraind::hal::xbus::parse_mtdata2(msg.payload, md).status != terraind::hal::xbus::Status::Ok) continue;
      if (!md.rotation_matrix.present || !md.quaternion.present) continue;
      Eigen::Matrix3d r;
      for (int row = 0; row < 3; ++row) {
        for (int col = 0; col < 3; ++col) r(row, col) = md.rotation_matrix.v[static_cast<std::size_t>(3 * col + row)];
      }
      Eigen::Matrix3d nwu_from_enu;
      nwu_from_enu << 0, 1, 0, -1, 0, 0, 0, 0, 1;
      from_matrix.push_back(ego::euler_from_rotation(nwu_from_enu * r));
    }
  }
  ASSERT_EQ(from_matrix.size(), att.size());
  for (std::size_t k = 0; k < att.size(); ++k) {
    EXPECT_NEAR(wrap(att[k].v[0] - from_matrix[k].x()), 0.0, 1e-4) << k;
    EXPECT_NEAR(att[k].v[1] - from_matrix[k].y(), 0.0, 1e-4) << k;
    EXPECT_NEAR(wrap(att[k].v[2] - from_matrix[k].z()), 0.0, 1e-4) << k;
  }
}
