// The EKF's guess against the ICP on real data: the HDL-32E capture hdl32e-example.pcap was
// recorded on a car driving at about 15 m/s with a GPS receiver on the sensor, whose $GPRMC
// sentences the position packets carry. The EKF fed with that speed, course and position
// predicts the motion between revolutions; the ICP on the same revolutions measures it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "terraind/hal/pcap_source.hpp"
#include "terraind/hal/velodyne/calibration.hpp"
#include "terraind/hal/velodyne/decoder.hpp"
#include "terraind/hal/velodyne_position.hpp"
#include "terraind/pipeline/egomotion/geodetic.hpp"
#include "terraind/pipeline/egomotion/navigator.hpp"
#include "terraind/pipeline/egomotion/scan_matcher.hpp"
#include "terraind/pipeline/scan_assembler.hpp"
#include "test_data.hpp"

namespace ego = terraind::egomotion;
namespace vd = terraind::hal::velodyne;
namespace hal = terraind::hal;
using terraind::test::data;

namespace {

struct Revolution {
  std::vector<terraind::Point> points;
  std::int64_t stamp_ns = 0;  ///< arrival of the packet that completed it
  bool partial = false;
};

struct GpsSample {
  std::int64_t t_ns = 0;  ///< arrival of the first position packet carrying the sentence
  hal::nmea::Rmc rmc;
};

}  // namespace

TEST(EgomotionGpsIcp, TheEkfsMotionFromTheSensorsOwnGpsAgreesWithTheIcp) {
  const std::string pcap = data("velodyne/pcap/hdl32e-example.pcap");
  // Revolutions, stamped as the daemon's front end stamps them.
  std::vector<Revolution> revs;
  {
    const vd::Calibration cal = vd::load_calibration(data("velodyne/calibration/HDL-32.db.xml"), vd::SensorModel::Hdl32e);
    hal::PcapSource src({.file = pcap, .dst_port = 2368});
    vd::PacketDecoder dec(vd::SensorModel::Hdl32e, cal);
    terraind::ScanAssembler assembler;
    terraind::Scan scan = assembler.make_scan();
    auto d = std::make_unique<hal::Datagram>();
    auto pkt = std::make_unique<terraind::DecodedPacket>();
    while (src.next(*d, 0) == hal::ReadStatus::Ok) {
      if (dec.decode(d->bytes.data(), d->size, d->arrival_ns, *pkt) != vd::DecodeStatus::Ok) continue;
      if (assembler.add(*pkt, scan)) revs.push_back({scan.points, d->arrival_ns, scan.partial()});
    }
  }
  // The GPS sentences, each where it first appears (the packets repeat it until the next).
  std::vector<GpsSample> gps;
  {
    hal::PcapSource src({.file = pcap, .dst_port = hal::kPositionPort});
    auto d = std::make_unique<hal::Datagram>();
    auto p = std::make_unique<hal::PositionPacket>();
    std::string last;
    while (src.next(*d, 0) == hal::ReadStatus::Ok) {
      if (hal::parse_position_packet(d->bytes.data(), d->size, *p) != hal::PositionStatus::Ok || !p->has_nmea) continue;
      const std::string text(p->nmea_text.data(), p->nmea_size);
      if (text == last || p->nmea_status != hal::nmea::Status::Ok || p->nmea.kind != hal::nmea::Formatter::Rmc) continue;
      last = text;
      gps.push_back({d->arrival_ns, p->nmea.rmc});
    }
  }
  ASSERT_GE(revs.size(), 6U);
  ASSERT_GE(gps.size(), 1U);
  EXPECT_NEAR(gps.front().rmc.speed_mps, 28.8 * 1852.0 / 3600.0, 1e-6);  // 14.8 m/s

  // The sensor's mounting on that car is not known; its yaw is found below from the ICP.
  ego::NavigatorConfig nc;
  ego::Navigator nav(nc);
  ego::ScanMatcherConfig mc;
  mc.virtual_scan.sensor_height_m = 2.1;  // the road plane 2.1 m below (docs/ingestion.md)
  ego::ScanMatcher plain(mc, 200000), guided(mc, 200000);
  std::size_t next_gps = 0;
  int pairs = 0;
  double sum_ratio = 0.0;
  int plain_iterations = 0, guided_iterations = 0;
  int first_plain = 0, first_guided = 0;
  double worst_angle = 0.0;
  for (const Revolution& r : revs) {
    if (r.partial) continue;
    while (next_gps < gps.size() && gps[next_gps].t_ns <= r.stamp_ns) {
      const GpsSample& g = gps[next_gps++];
      ASSERT_EQ(nav.feed({ego::NavKind::Speed, g.t_ns, {g.rmc.speed_mps, 0, 0}, 0.3, 0}), ego::EkfStatus::Accepted);
      ASSERT_EQ(nav.feed({ego::NavKind::Course, g.t_ns, {ego::nwu_yaw_from_course_deg(g.rmc.course_deg), 0, 0},
                          3.0 * std::numbers::pi / 180.0, 0}),
                ego::EkfStatus::Accepted);
      // Its position too: a fix pulls the filter's pose by metres (the second by about 4.6 m),
      // which must not show in the motion between revolutions.
      ASSERT_EQ(nav.feed({ego::NavKind::Fix, g.t_ns, {g.rmc.lat_deg, g.rmc.lon_deg, NAN}, 6.0, 0}), ego::EkfStatus::Accepted);
    }
    ego::Pose2d guess;
    const bool told = nav.motion_to_scan(r.stamp_ns, guess);
    const ego::MotionEstimate a = plain.match(r.points);
    const ego::MotionEstimate b = guided.match(r.points, told ? &guess : nullptr);
    if (!told || a.status != ego::MotionStatus::Ok) continue;
    ASSERT_EQ(b.status, ego::MotionStatus::Ok);
    ++pairs;
    const double icp = std::hypot(a.previous_from_current.x_m, a.previous_from_current.y_m);
    const double ekf = std::hypot(guess.x_m, guess.y_m);
    sum_ratio += ekf / icp;
    plain_iterations += a.icp.iterations;
    guided_iterations += b.icp.iterations;
    if (pairs == 1) {
      first_plain = a.icp.iterations;
      first_guided = b.icp.iterations;
    }
    // The direction: the sensor sits straight on the car (the ICP's motion is along its x),
    // and the guess, with the mounting yaw 0, points the same way.
    const double angle = std::abs(std::remainder(std::atan2(guess.y_m, guess.x_m) -
                                                     std::atan2(a.previous_from_current.y_m, a.previous_from_current.x_m),
                                                 2.0 * std::numbers::pi));
    worst_angle = std::max(worst_angle, angle);
    // Both registrations land on the same motion.
    EXPECT_NEAR(a.previous_from_current.x_m, b.previous_from_current.x_m, 0.05);
    EXPECT_NEAR(a.previous_from_current.y_m, b.previous_from_current.y_m, 0.05);
    std::printf("revolution at %.3f s: ICP %.3f m (%.3f, %.3f), EKF %.3f m (%.3f, %.3f); ICP iterations %d plain, %d guided\n",
                static_cast<double>(r.stamp_ns % 1'000'000'000'000) * 1e-9, icp, a.previous_from_current.x_m,
                a.previous_from_current.y_m, ekf, guess.x_m, guess.y_m, a.icp.iterations, b.icp.iterations);
  }
  ASSERT_GE(pairs, 3);
  // The GPS speed over the revolution's time is the ICP's distance, to 6 % (measured: the EKF
  // says 1.26-1.31 m, the ICP 1.31-1.39 m, a mean ratio of 0.94), in the same direction.
  EXPECT_NEAR(sum_ratio / pairs, 1.0, 0.1);
  EXPECT_LT(worst_angle, 3.0 * std::numbers::pi / 180.0);
  // The first registration: from no motion (plain) against from the EKF's (measured 29 / 16).
  EXPECT_LT(first_guided, first_plain);
  std::printf("pairs %d, EKF / ICP distance %.3f, iterations plain %d guided %d\n", pairs, sum_ratio / pairs,
              plain_iterations, guided_iterations);
}
