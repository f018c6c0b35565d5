// Every real capture in ../shared/data/velodyne/pcap decoded with its calibration through
// the pcap source, the decoder and scan assembly. Expected frame counts and points per
// revolution were counted independently, byte by byte from the captures (docs/ingestion.md,
// "Reference counts"); geometry is checked against the calibration and the scene.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <memory>
#include <numbers>

#include "terraind/hal/pcap_source.hpp"
#include "terraind/hal/velodyne/calibration.hpp"
#include "terraind/hal/velodyne/decoder.hpp"
#include "terraind/hal/velodyne/sensor_detect.hpp"
#include "terraind/pipeline/scan_assembler.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "terrain_test_util.hpp"
#include "test_data.hpp"
#include "velodyne_test_util.hpp"

namespace vd = terraind::hal::velodyne;
using terraind::Point;
using terraind::Scan;
using terraind::test::data;

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

struct Frame {
  std::vector<Point> points;
  std::uint32_t blocks = 0;
  bool partial = false;
  double span_s = 0.0;
  std::uint32_t lost = 0;
};

struct Decoded {
  std::vector<Frame> frames;
  vd::DecodeStats decode;
  terraind::hal::SourceStats source;
  terraind::ScanStats scan;
  vd::Calibration cal;
};

Decoded decode_capture(const std::string& pcap, const std::string& calib, vd::SensorModel m) {
  Decoded out;
  out.cal = vd::load_calibration(data("velodyne/calibration/" + calib), m);
  terraind::hal::PcapSource src({.file = data("velodyne/pcap/" + pcap), .dst_port = 2368});
  vd::PacketDecoder dec(m, out.cal);
  terraind::ScanAssembler asm_;
  Scan scan = asm_.make_scan();
  auto d = std::make_unique<terraind::hal::Datagram>();
  auto pkt = std::make_unique<terraind::DecodedPacket>();
  auto keep = [&](const Scan& s) {
    out.frames.push_back({s.points, s.blocks, s.partial(), s.time_span_s(), s.lost_packets});
  };
  while (src.next(*d, 0) == terraind::hal::ReadStatus::Ok) {
    if (dec.decode(d->bytes.data(), d->size, d->arrival_ns, *pkt) != vd::DecodeStatus::Ok) continue;
    if (asm_.add(*pkt, scan)) keep(scan);
  }
  if (asm_.flush(scan)) keep(scan);
  out.decode = dec.stats();
  out.source = src.stats();
  out.scan = asm_.stats();
  return out;
}

struct Expect {
  const char* pcap;
  const char* calib;
  vd::SensorModel model;
  std::size_t frames, full;
  std::uint32_t blocks_lo, blocks_hi;  // blocks per full revolution
  std::size_t frame0_points, frame1_points;
  double block_us;                     // firing period of one block (span check)
};

// Counted from the raw bytes (block azimuth wraps, non-zero distance records), not by this code.
const Expect kCaptures[] = {
    {"hdl32e-monterey.pcap", "HDL-32.db.xml", vd::SensorModel::Hdl32e, 19, 17, 1842, 1844, 27649, 49426, 46.08},
    {"hdl32e-example.pcap", "32db.yaml", vd::SensorModel::Hdl32e, 7, 5, 1851, 1852, 16295, 43908, 46.08},
    {"hdl32e-short.pcap", "32db.yaml", vd::SensorModel::Hdl32e, 2, 0, 0, 0, 19962, 10634, 46.08},
    {"vlp16-90deg.pcap", "VLP-16.db.xml", vd::SensorModel::Vlp16, 52, 50, 452, 453, 5736, 13850, 110.592},
    {"vlp16-short.pcap", "VLP16db.yaml", vd::SensorModel::Vlp16, 2, 0, 0, 0, 5602, 13977, 110.592},
    {"hdl64e-atwall.pcap", "hdl64e-atwall.db.xml", vd::SensorModel::Hdl64e, 3, 1, 3163, 3163, 15434, 89105, 32.0},
};

}  // namespace

TEST(VelodyneCaptures, FrameCountsAndPointsPerRevolution) {
  for (const auto& e : kCaptures) {
    SCOPED_TRACE(e.pcap);
    const Decoded d = decode_capture(e.pcap, e.calib, e.model);
    ASSERT_EQ(d.frames.size(), e.frames);
    std::size_t full = 0, points = 0, blocks = 0;
    for (std::size_t i = 0; i < d.frames.size(); ++i) {
      const Frame& f = d.frames[i];
      points += f.points.size();
      blocks += f.blocks;
      EXPECT_EQ(f.partial, i == 0 || i + 1 == d.frames.size()) << "frame " << i;
      EXPECT_EQ(f.lost, 0U);
      if (!f.partial) {
        ++full;
        EXPECT_GE(f.blocks, e.blocks_lo) << "frame " << i;
        EXPECT_LE(f.blocks, e.blocks_hi) << "frame " << i;
        // Firing time of the frame: one block period per firing (upper/lower blocks of the
        // original 64E fire one after another). GPS-timed sensors: within two blocks; the
        // original 64E is timed from packet arrival and its nominal 32 us block: within 1%.
        const double want = f.blocks * e.block_us * 1e-6;
        const double tol = e.model == vd::SensorModel::Hdl64e ? 0.01 * want : 2 * e.block_us * 1e-6;
        EXPECT_NEAR(f.span_s, want, tol) << "frame " << i;
      }
    }
    EXPECT_EQ(full, e.full);
    EXPECT_EQ(d.frames[0].points.size(), e.frame0_points);
    EXPECT_EQ(d.frames[1].points.size(), e.frame1_points);
    // Nothing vanishes: every return of every valid block is a point or a counted zero.
    EXPECT_EQ(points + d.decode.zero_distance, blocks * 32U);
    EXPECT_EQ(d.decode.points, points);
    EXPECT_EQ(d.decode.bad_block_id + d.decode.bad_azimuth + d.decode.short_datagrams +
                  d.decode.long_datagrams,
              0U);
    EXPECT_EQ(d.scan.late_or_duplicate, 0U);
    EXPECT_EQ(d.scan.azimuth_resyncs, 0U);  // no real capture here restarts
  }
}

TEST(VelodyneCaptures, Hdl64eAtWallOneRevolutionAndTruncatedRecord) {
  const Decoded d = decode_capture("hdl64e-atwall.pcap", "hdl64e-atwall.db.xml", vd::SensorModel::Hdl64e);
  ASSERT_EQ(d.frames.size(), 3U);
  EXPECT_FALSE(d.frames[1].partial);
  EXPECT_NEAR(static_cast<double>(d.frames[1].points.size()), 89'000.0, 1'000.0);
  EXPECT_EQ(d.source.truncated_records, 1U);
  EXPECT_EQ(d.source.datagrams, 306U);
  // Both halves of the sensor are in the revolution: lasers 0-31 and 32-63.
  std::array<std::size_t, 64> per_laser{};
  for (const auto& p : d.frames[1].points) ++per_laser.at(p.laser);
  for (std::size_t l = 0; l < 64; ++l) EXPECT_GT(per_laser[l], 0U) << "laser " << l;
  // The lower block fires a third as often as the upper (pattern lower, upper, upper, upper).
  std::size_t upper = 0, lower = 0;
  for (std::size_t l = 0; l < 32; ++l) upper += per_laser[l];
  for (std::size_t l = 32; l < 64; ++l) lower += per_laser[l];
  EXPECT_GT(upper, 2 * lower);
}

TEST(VelodyneCaptures, ElevationAnglesMatchTheCalibration) {
  for (const auto& e : kCaptures) {
    SCOPED_TRACE(e.pcap);
    const Decoded d = decode_capture(e.pcap, e.calib, e.model);
    const Frame& f = d.frames[1];
    std::size_t checked = 0;
    for (const auto& p : f.points) {
      const auto& l = d.cal.lasers.at(p.laser);
      const double xy = std::hypot(p.x_m, p.y_m);
      if (l.vert_offset_m == 0.0 && l.horiz_offset_m == 0.0) {
        const double elev = std::atan2(p.z_m, xy) * kRadToDeg;
        ASSERT_NEAR(elev, l.vert_correction_rad * kRadToDeg, 0.01) << "laser " << int(p.laser);
      } else {
        // Beam origin offset vo along the beam normal: -xy' sin v + z cos v = vo, with xy' the
        // distance from the rotation axis less the horizontal offset (docs/ingestion.md).
        const double xyc = std::sqrt(std::max(0.0, xy * xy - l.horiz_offset_m * l.horiz_offset_m));
        const double v = l.vert_correction_rad;
        const double n = -xyc * std::sin(v) + p.z_m * std::cos(v);
        // Two-point corrections move x and y by different amounts: a few cm on the normal.
        ASSERT_NEAR(n, l.vert_offset_m, 0.05) << "laser " << int(p.laser);
      }
      ++checked;
    }
    EXPECT_EQ(checked, f.points.size());
  }
}

TEST(VelodyneCaptures, AzimuthMonotoneInsideARevolution) {
  for (const auto& e : kCaptures) {
    SCOPED_TRACE(e.pcap);
    const Decoded d = decode_capture(e.pcap, e.calib, e.model);
    for (std::size_t fi = 0; fi < d.frames.size(); ++fi) {
      const Frame& f = d.frames[fi];
      // Per laser, the point azimuth only moves forward and sweeps less than one turn.
      std::array<int, 64> last{};
      last.fill(-1);
      std::array<long, 64> sweep{};
      for (const auto& p : f.points) {
        const int l = p.laser;
        if (last[static_cast<std::size_t>(l)] >= 0) {
          const int step = (p.azimuth_cdeg - last[static_cast<std::size_t>(l)] + 36000) % 36000;
          ASSERT_LT(step, 18000) << "frame " << fi << " laser " << l;
          sweep[static_cast<std::size_t>(l)] += step;
        }
        last[static_cast<std::size_t>(l)] = p.azimuth_cdeg;
        ASSERT_LT(p.azimuth_cdeg, 36000);
      }
      // Less than one turn, plus the VLP-16's half step of its last block's second sequence.
      for (long s : sweep) EXPECT_LE(s, 36000 + 60);
      // Firing times grow with the azimuth.
      for (std::size_t i = 1; i < f.points.size(); ++i) {
        if (f.points[i].laser == f.points[i - 1].laser && f.points[i].return_index == f.points[i - 1].return_index) {
          ASSERT_GE(f.points[i].stamp_ns, f.points[i - 1].stamp_ns);
        }
      }
    }
  }
}

TEST(VelodyneCaptures, GroundPlaneBelowTheCarMountedHdl32e) {
  // The HDL-32E captures come from a car: the lowest lasers (-30.67 .. -26.67 deg) hit the
  // road within a few metres. Least-squares plane z = a x + b y + c through those returns.
  for (const char* pcap : {"hdl32e-monterey.pcap", "hdl32e-example.pcap"}) {
    SCOPED_TRACE(pcap);
    const Decoded d = decode_capture(pcap, "HDL-32.db.xml", vd::SensorModel::Hdl32e);
    const Frame& f = d.frames[1];
    // Returns of the lowest four lasers (0, 2, 4, 6) within 10 m: the road, plus some of
    // the car and kerbs. Fit, drop returns more than 0.1 m off the plane, fit again.
    std::vector<std::array<double, 3>> pts;
    for (const auto& p : f.points) {
      if (p.laser > 6 || (p.laser % 2) != 0) continue;
      if (std::hypot(p.x_m, p.y_m) > 10.0) continue;
      pts.push_back({p.x_m, p.y_m, p.z_m});
    }
    ASSERT_GT(pts.size(), 2000U);
    double sol[3] = {0.0, 0.0, 0.0};
    std::vector<double> zs;
    for (int iter = 0; iter < 4; ++iter) {
      double sxx = 0, sxy = 0, syy = 0, sx = 0, sy = 0, n = 0, sxz = 0, syz = 0, sz = 0;
      zs.clear();
      for (const auto& q : pts) {
        const double x = q[0], y = q[1], z = q[2];
        if (iter > 0 && std::abs(z - (sol[0] * x + sol[1] * y + sol[2])) > (iter == 1 ? 0.3 : 0.1)) continue;
        sxx += x * x; sxy += x * y; syy += y * y; sx += x; sy += y; n += 1;
        sxz += x * z; syz += y * z; sz += z;
        zs.push_back(z);
      }
      ASSERT_GT(n, 1000.0);
      // Solve the 3x3 normal equations by Cramer's rule.
      const double A[3][3] = {{sxx, sxy, sx}, {sxy, syy, sy}, {sx, sy, n}};
      const double B[3] = {sxz, syz, sz};
      auto det3 = [](const double m[3][3]) {
        return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
               m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
               m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
      };
      const double D = det3(A);
      for (int k = 0; k < 3; ++k) {
        double M[3][3];
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) M[r][c] = (c == k) ? B[r] : A[r][c];
        sol[k] = det3(M) / D;
      }
    }
    // Most of those returns lie on the plane.
    EXPECT_GT(static_cast<double>(zs.size()), 0.6 * static_cast<double>(pts.size()));
    const double tilt_deg = std::atan(std::hypot(sol[0], sol[1])) * kRadToDeg;
    // Measured (docs/ingestion.md): monterey 1.4 deg, 2.24 m; example 3.7 deg, 2.10 m.
    EXPECT_LT(tilt_deg, 5.0);            // near-horizontal (mount and road slope)
    EXPECT_GT(sol[2], -2.5);             // about 2.1-2.25 m below the sensor
    EXPECT_LT(sol[2], -1.9);
    std::nth_element(zs.begin(), zs.begin() + static_cast<std::ptrdiff_t>(zs.size() / 2), zs.end());
    EXPECT_NEAR(zs[zs.size() / 2], sol[2], 0.15);
  }
}

TEST(VelodyneCaptures, SensorRecognition) {
  struct Case {
    const char* pcap;
    std::size_t cal_lasers;
    vd::SensorModel want;
  };
  const Case cases[] = {
      {"hdl32e-monterey.pcap", 32, vd::SensorModel::Hdl32e},
      {"hdl32e-monterey.pcap", 0, vd::SensorModel::Hdl32e},  // the packet rate decides
      {"hdl32e-short.pcap", 32, vd::SensorModel::Hdl32e},
      {"vlp16-90deg.pcap", 16, vd::SensorModel::Vlp16},
      {"vlp16-90deg.pcap", 0, vd::SensorModel::Vlp16},       // product byte says 0x21
      {"vlp16-short.pcap", 16, vd::SensorModel::Vlp16},
      {"hdl64e-atwall.pcap", 64, vd::SensorModel::Hdl64e},
      {"vlp16-90deg.pcap", 32, vd::SensorModel::Unknown},    // calibration disagrees
      {"hdl64e-atwall.pcap", 16, vd::SensorModel::Unknown},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(std::string(c.pcap) + " with " + std::to_string(c.cal_lasers) + " lasers");
    vd::SensorDetector det;
    det.set_calibration_lasers(c.cal_lasers);
    for (const auto& p : terraind::test::read_payloads(data(std::string("velodyne/pcap/") + c.pcap))) {
      det.add_packet(p.bytes.data(), p.bytes.size(), p.arrival_ns);
    }
    const auto r = det.result();
    EXPECT_EQ(r.model, c.want) << r.reason;
    if (c.want == vd::SensorModel::Unknown) {
      EXPECT_NE(r.reason.find("disagrees"), std::string::npos);
    }
    if (c.want == vd::SensorModel::Vlp16) {
      EXPECT_NE(r.reason.find("0x21"), std::string::npos);
    }
  }
  // Product byte 0x21 alone, with no rate and no calibration, is not enough.
  vd::SensorDetector det;
  const auto one = terraind::test::read_payloads(data("velodyne/pcap/vlp16-short.pcap"));
  det.add_packet(one[0].bytes.data(), one[0].bytes.size(), one[0].arrival_ns);
  EXPECT_EQ(det.result().model, vd::SensorModel::Unknown);
  EXPECT_NE(det.result().reason.find("not enough"), std::string::npos);
}

// Decoded packets drop their zero returns, so no fixed index stride joins a laser's returns:
// the scan lines follow the points' laser indices instead. On the car-mounted HDL-32E the
// road around the car is smooth along the rings and level across them.
TEST(VelodyneCaptures, DecodedScansHaveScanLinesByLaser) {
  namespace tt = terraind::terrain;
  const Decoded d = decode_capture("hdl32e-monterey.pcap", "HDL-32.db.xml", vd::SensorModel::Hdl32e);
  const Frame& f = d.frames[1];
  tt::ClassifierConfig cfg;
  cfg.geometry = terraind::GridGeometry::from_size(40.0, 0.51282);
  cfg.threads = 1;
  const tt::Model m = terraind::test::extraction_model({tt::Feature::ScanlineRoughness, tt::Feature::RingSlope});
  tt::TerrainClassifier c(cfg, m);
  c.compute_features(f.points);
  ASSERT_TRUE(c.scanlines_by_laser());
  EXPECT_EQ(c.ring_count(), 32);
  const int n = cfg.geometry.cells;
  std::vector<float> scan, ring;
  int cells = 0, measured = 0;
  for (int cell = 0; cell < n * n; ++cell) {
    if (c.cell_count(cell) < 5) continue;
    const double x = cfg.geometry.center_m(cell % n), y = cfg.geometry.center_m(cell / n);
    ++cells;
    measured += c.feature_measured(cell, tt::Feature::ScanlineRoughness) ? 1 : 0;
    if (std::hypot(x, y) < 4.0 || std::hypot(x, y) > 9.0 || std::abs(y) > 3.0) continue;
    if (c.feature_measured(cell, tt::Feature::ScanlineRoughness)) {
      scan.push_back(std::exp(c.all_features(cell)[static_cast<std::size_t>(tt::Feature::ScanlineRoughness)]) - 0.0005F);
    }
    if (c.feature_measured(cell, tt::Feature::RingSlope)) {
      ring.push_back(c.all_features(cell)[static_cast<std::size_t>(tt::Feature::RingSlope)]);
    }
  }
  std::sort(scan.begin(), scan.end());
  std::sort(ring.begin(), ring.end());
  // measured: 1510 of 1554 cells; road 4-9 m ahead: median 1.5 mm along the rings, ring slope
  // median 0.013 (kerbs and the cars beside raise the upper decile to 0.26)
  EXPECT_GT(measured, cells * 9 / 10);
  ASSERT_GT(scan.size(), 100U);
  ASSERT_GT(ring.size(), 100U);
  EXPECT_LT(scan[scan.size() / 2], 0.004F);
  EXPECT_LT(std::abs(ring[ring.size() / 2]), 0.05F);
  // the HDL-64E's revolution (the parked car at a wall): all 64 lasers
  const Decoded wall = decode_capture("hdl64e-atwall.pcap", "hdl64e-atwall.db.xml", vd::SensorModel::Hdl64e);
  c.compute_features(wall.frames[1].points);
  EXPECT_TRUE(c.scanlines_by_laser());
  EXPECT_EQ(c.ring_count(), 64);
  // Without their laser indices the same points have no stride: no scan lines at all.
  for (const std::vector<Point>* pts : {&f.points, &wall.frames[1].points}) {
    std::vector<Point> anonymous = *pts;
    for (Point& p : anonymous) p.laser = 0;
    c.compute_features(anonymous);
    EXPECT_FALSE(c.has_scan_lines());
  }
}
