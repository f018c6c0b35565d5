// Packet decoding on hand-made packets: the HDL-64E S2/S3 layout with GPS time and status
// cycle (expected points computed by hand from the manual's equations), return modes,
// the VLP-16's interpolated azimuth, the hour wrap, and malformed packets.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "terraind/hal/velodyne/decoder.hpp"
#include "test_data.hpp"
#include "velodyne_test_util.hpp"

namespace vd = terraind::hal::velodyne;
using terraind::DecodedPacket;
using terraind::test::PacketBuilder;

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

/// 64 neutral lasers with a few configured by hand for the S2/S3 packet below.
vd::Calibration hand_calibration() {
  vd::Calibration c;
  c.lasers.resize(64);
  c.source = "hand";
  auto& l33 = c.lasers[33];  // lower block, second return record
  l33.rot_correction_rad = 2.0 * kDeg;
  l33.vert_correction_rad = -10.0 * kDeg;
  l33.dist_correction_m = 1.0;
  l33.vert_offset_m = 0.2;
  l33.horiz_offset_m = 0.025;
  auto& l1 = c.lasers[1];  // two-point distance correction
  l1.dist_correction_m = 1.2;
  l1.two_pt_correction = true;
  l1.dist_correction_x_m = 1.25;
  l1.dist_correction_y_m = 1.15;
  auto& l2 = c.lasers[2];  // focal intensity correction
  l2.focal_distance_m = 15.0;
  l2.focal_slope = 0.5;
  l2.min_intensity = 10;
  l2.max_intensity = 200;
  auto& l3 = c.lasers[3];  // clamped up to min_intensity
  l3.min_intensity = 30;
  return c;
}

const terraind::Point* find_laser(const DecodedPacket& p, int laser, std::size_t block) {
  const auto& b = p.blocks[block];
  for (std::size_t i = b.first_point; i < b.first_point + b.point_count; ++i) {
    if (p.points[i].laser == laser) return &p.points[i];
  }
  return nullptr;
}
}  // namespace

TEST(VelodyneDecoder, HandComputedHdl64eS2Packet) {
  PacketBuilder pb;
  // S2/S3 pairing: upper (0xEEFF) and lower (0xDDFF) blocks at the same azimuth.
  for (std::size_t i = 0; i < 12; i += 2) {
    const auto az = static_cast<std::uint16_t>(9000 + 450 * (i / 2) * 0);
    pb.block(i, 0xEEFF, az).block(i + 1, 0xDDFF, az);
  }
  pb.block(2, 0xEEFF, 4500).block(3, 0xDDFF, 4500);
  pb.ret(0, 0, 5000, 100);   // laser 0: 10.000 m at 90 deg
  pb.ret(1, 1, 2500, 7);     // laser 33: 5.000 m raw + 1.0 m correction at 90 deg
  pb.ret(2, 1, 10000, 20);   // laser 1: 20.000 m raw, two-point correction, at 45 deg
  pb.ret(2, 2, 30000, 50);   // laser 2: 60 m, focal correction
  pb.ret(2, 3, 1000, 5);     // laser 3: intensity 5 clamped to 30
  pb.trailer(1'234'567, 'T', 42);  // GPS time 1.234567 s past the hour; temperature 42 C

  vd::PacketDecoder dec(vd::SensorModel::Hdl64e, hand_calibration());
  auto pkt = std::make_unique<DecodedPacket>();
  ASSERT_EQ(dec.decode(pb.b.data(), pb.b.size(), 999, *pkt), vd::DecodeStatus::Ok);
  EXPECT_EQ(pkt->point_count, 5U);
  EXPECT_EQ(dec.stats().zero_distance, 12U * 32U - 5U);
  EXPECT_EQ(dec.unit_status().temperature_c, 42);
  EXPECT_EQ(dec.last_return_mode(), vd::ReturnMode::Strongest);  // pairs at distinct azimuths
  // The GPS time is written after the packet's last firing: six pairs of 48 us before it.
  constexpr std::int64_t t0 = 1'234'567'000LL - 6 * 48'000LL;
  EXPECT_EQ(pkt->stamp_ns, t0);

  // Expected values worked out by hand from the equations in docs/ingestion.md:
  // laser 0: d = 10 m, azimuth 90 deg (to the right): x = 0, y = -10, z = 0.
  const auto* p0 = find_laser(*pkt, 0, 0);
  ASSERT_NE(p0, nullptr);
  EXPECT_NEAR(p0->x_m, 0.0, 1e-5);
  EXPECT_NEAR(p0->y_m, -10.0, 1e-5);
  EXPECT_NEAR(p0->z_m, 0.0, 1e-6);
  EXPECT_FLOAT_EQ(p0->intensity, 100.0F);
  EXPECT_EQ(p0->azimuth_cdeg, 9000);
  EXPECT_EQ(p0->stamp_ns, t0);
  // laser 33: d = 6 m, azimuth 90 - 2 = 88 deg, vert -10 deg, offsets 0.2 / 0.025 m:
  // xy = 6 cos10 + 0.2 sin10 = 5.943576; x = xy cos88 + 0.025 sin88 = 0.232413,
  // y = -(xy sin88 - 0.025 cos88) = -5.939083, z = -6 sin10 + 0.2 cos10 = -0.844928.
  const auto* p33 = find_laser(*pkt, 33, 1);
  ASSERT_NE(p33, nullptr);
  EXPECT_NEAR(p33->x_m, 0.232413, 2e-5);
  EXPECT_NEAR(p33->y_m, -5.939083, 2e-5);
  EXPECT_NEAR(p33->z_m, -0.844928, 2e-5);
  EXPECT_EQ(p33->azimuth_cdeg, 8800);
  // Upper and lower blocks of a pair fire together; record 1 fires 1.26 us after record 0.
  EXPECT_EQ(p33->stamp_ns, t0 + 1'260);
  // laser 1 at 45 deg, 21.2 m: |x|,|y| of the uncorrected point 14.99 m, so the two-point
  // corrections interpolate to x: 1.2182 m, y: 1.1784 m -> (14.975290, -15.006357, 0).
  const auto* p1 = find_laser(*pkt, 1, 2);
  ASSERT_NE(p1, nullptr);
  EXPECT_NEAR(p1->x_m, 14.975290, 5e-5);
  EXPECT_NEAR(p1->y_m, -15.006357, 5e-5);
  EXPECT_NEAR(p1->z_m, 0.0, 1e-6);
  EXPECT_EQ(p1->stamp_ns, t0 + 48'000 + 1'260);  // second pair
  // laser 2: 50 + 0.5 |256 (1 - 15/131)^2 - 256 (1 - 30000/65535)^2| = 112.7316
  const auto* p2 = find_laser(*pkt, 2, 2);
  ASSERT_NE(p2, nullptr);
  EXPECT_NEAR(p2->intensity, 112.7316, 1e-3);
  EXPECT_NEAR(p2->x_m, 60.0 * std::cos(45 * kDeg), 1e-4);
  EXPECT_EQ(p2->stamp_ns, t0 + 48'000 + 2'460);
  const auto* p3 = find_laser(*pkt, 3, 2);
  ASSERT_NE(p3, nullptr);
  EXPECT_FLOAT_EQ(p3->intensity, 30.0F);
  EXPECT_EQ(p3->stamp_ns, t0 + 48'000 + 3'660);  // last of the first group of four
}

TEST(VelodyneDecoder, HandComputedHdl64eS3DualReturnPacket) {
  // S3 "both": three firings of four blocks at one azimuth each: upper strongest, lower
  // strongest, upper last, lower last. Status pair 0xF9 = 2 ("both") in this very packet.
  PacketBuilder pb;
  const std::uint16_t az[3] = {9000, 9021, 9042};
  for (std::size_t f = 0; f < 3; ++f) {
    pb.block(4 * f, 0xEEFF, az[f]).block(4 * f + 1, 0xDDFF, az[f]);
    pb.block(4 * f + 2, 0xEEFF, az[f]).block(4 * f + 3, 0xDDFF, az[f]);
  }
  pb.ret(0, 0, 5000, 100).ret(2, 0, 6000, 40);  // laser 0: strongest 10 m, last 12 m
  pb.ret(1, 1, 2500, 7).ret(3, 1, 2500, 7);     // laser 33: one echo, sent twice
  pb.ret(4, 5, 2000, 9).ret(6, 5, 2500, 3);     // laser 5: strongest 4 m, last 5 m
  pb.ret(11, 31, 1000, 50);                     // laser 63: last return only, 2 m
  pb.trailer(1'000'000, 0xF9, 2);

  vd::PacketDecoder dec(vd::SensorModel::Hdl64e, hand_calibration());
  auto pkt = std::make_unique<DecodedPacket>();
  ASSERT_EQ(dec.decode(pb.b.data(), pb.b.size(), 0, *pkt), vd::DecodeStatus::Ok);
  EXPECT_EQ(dec.last_return_mode(), vd::ReturnMode::Dual);
  EXPECT_TRUE(dec.unit_status().return_mode_known);
  EXPECT_EQ(dec.stats().hdl64_mode_from_layout, 0U);  // the status named the mode
  EXPECT_TRUE(pkt->dual_return);
  EXPECT_EQ(pkt->point_count, 6U);
  EXPECT_EQ(dec.stats().dual_duplicates, 1U);
  // Three firings of 57.6 us end at the GPS time.
  constexpr std::int64_t t0 = 1'000'000'000LL - 3 * 57'600LL;
  EXPECT_EQ(pkt->stamp_ns, t0);
  for (std::size_t b = 0; b < 12; ++b) {
    EXPECT_EQ(pkt->blocks[b].return_index, (b % 4) < 2 ? 1 : 0) << b;
    EXPECT_EQ(pkt->blocks[b].stamp_ns, t0 + static_cast<std::int64_t>(b / 4) * 57'600) << b;
  }
  // Laser 0 at 90 deg: strongest (index 1) at 10 m, last (index 0) at 12 m, same firing.
  const auto* s0 = find_laser(*pkt, 0, 0);
  const auto* l0 = find_laser(*pkt, 0, 2);
  ASSERT_NE(s0, nullptr);
  ASSERT_NE(l0, nullptr);
  EXPECT_EQ(s0->return_index, 1);
  EXPECT_EQ(l0->return_index, 0);
  EXPECT_NEAR(s0->x_m, 0.0, 1e-5);
  EXPECT_NEAR(s0->y_m, -10.0, 1e-5);
  EXPECT_NEAR(l0->y_m, -12.0, 1e-5);
  EXPECT_NEAR(l0->z_m, 0.0, 1e-6);
  EXPECT_FLOAT_EQ(s0->intensity, 100.0F);
  EXPECT_FLOAT_EQ(l0->intensity, 40.0F);
  EXPECT_EQ(s0->stamp_ns, t0);
  EXPECT_EQ(l0->stamp_ns, t0);
  // Laser 33: the repeated echo is one point, kept as the last return; same geometry as in
  // the S2 packet above: (0.232413, -5.939083, -0.844928), record 1 fires 1.3 us in.
  EXPECT_EQ(pkt->blocks[1].point_count, 0U);
  const auto* l33 = find_laser(*pkt, 33, 3);
  ASSERT_NE(l33, nullptr);
  EXPECT_EQ(l33->return_index, 0);
  EXPECT_NEAR(l33->x_m, 0.232413, 2e-5);
  EXPECT_NEAR(l33->y_m, -5.939083, 2e-5);
  EXPECT_NEAR(l33->z_m, -0.844928, 2e-5);
  EXPECT_EQ(l33->stamp_ns, t0 + 1'300);
  // Laser 5 (neutral) at 90.21 deg: x = d cos(90.21) = -0.0036652 d, y = -d sin(90.21)
  // = -0.9999933 d; record 5 fires 7.2 + 1.3 us into the second firing.
  const auto* s5 = find_laser(*pkt, 5, 4);
  const auto* l5 = find_laser(*pkt, 5, 6);
  ASSERT_NE(s5, nullptr);
  ASSERT_NE(l5, nullptr);
  EXPECT_NEAR(s5->x_m, -0.014661, 2e-5);
  EXPECT_NEAR(s5->y_m, -3.999973, 2e-5);
  EXPECT_NEAR(l5->x_m, -0.018326, 2e-5);
  EXPECT_NEAR(l5->y_m, -4.999966, 2e-5);
  EXPECT_EQ(s5->azimuth_cdeg, 9021);
  EXPECT_EQ(s5->stamp_ns, t0 + 57'600 + 8'500);
  EXPECT_EQ(l5->stamp_ns, s5->stamp_ns);
  // Laser 63 at 90.42 deg, 2 m: x = -0.014661, y = -1.999946; record 31 fires
  // 7 x 7.2 + 3.7 us into the third firing.
  const auto* l63 = find_laser(*pkt, 63, 11);
  ASSERT_NE(l63, nullptr);
  EXPECT_EQ(l63->return_index, 0);
  EXPECT_NEAR(l63->x_m, -0.014661, 2e-5);
  EXPECT_NEAR(l63->y_m, -1.999946, 2e-5);
  EXPECT_EQ(l63->stamp_ns, t0 + 2 * 57'600 + 54'100);
}

TEST(VelodyneDecoder, Hdl64eReturnModeFromLayoutConfigAndStatus) {
  // A dual-layout packet and a single-layout one, both without the 0xF9 status.
  PacketBuilder dual, single;
  for (std::size_t f = 0; f < 3; ++f) {
    const auto a = static_cast<std::uint16_t>(100 + 21 * f);
    dual.block(4 * f, 0xEEFF, a).block(4 * f + 1, 0xDDFF, a);
    dual.block(4 * f + 2, 0xEEFF, a).block(4 * f + 3, 0xDDFF, a);
  }
  for (std::size_t p = 0; p < 6; ++p) {
    const auto a = static_cast<std::uint16_t>(100 + 17 * p);
    single.block(2 * p, 0xEEFF, a).block(2 * p + 1, 0xDDFF, a);
  }
  for (std::size_t b = 0; b < 12; ++b) {
    dual.ret(b, 0, static_cast<std::uint16_t>(1000 + b), 9);
    single.ret(b, 0, static_cast<std::uint16_t>(1000 + b), 9);
  }
  dual.trailer(10'000, 'T', 30);
  single.trailer(10'288, 'T', 30);
  auto pkt = std::make_unique<DecodedPacket>();
  {
    vd::PacketDecoder dec(vd::SensorModel::Hdl64e, hand_calibration());
    ASSERT_EQ(dec.decode(dual.b.data(), dual.b.size(), 0, *pkt), vd::DecodeStatus::Ok);
    EXPECT_EQ(dec.last_return_mode(), vd::ReturnMode::Dual);
    EXPECT_EQ(pkt->blocks[4].stamp_ns - pkt->blocks[0].stamp_ns, 57'600);
    ASSERT_EQ(dec.decode(single.b.data(), single.b.size(), 0, *pkt), vd::DecodeStatus::Ok);
    EXPECT_EQ(dec.last_return_mode(), vd::ReturnMode::Strongest);
    EXPECT_EQ(pkt->blocks[2].stamp_ns - pkt->blocks[0].stamp_ns, 48'000);
    EXPECT_EQ(dec.stats().hdl64_mode_from_layout, 2U);
    // Once the unit has said "strongest" (0xF9 = 0), the status decides, not the layout.
    dual.trailer(10'576, 0xF9, 0);
    ASSERT_EQ(dec.decode(dual.b.data(), dual.b.size(), 0, *pkt), vd::DecodeStatus::Ok);
    EXPECT_EQ(dec.last_return_mode(), vd::ReturnMode::Strongest);
    EXPECT_FALSE(pkt->dual_return);
    EXPECT_EQ(pkt->point_count, 12U);
    EXPECT_EQ(dec.stats().hdl64_mode_from_layout, 2U);
  }
  {
    vd::DecoderConfig cfg;
    cfg.hdl64_return_mode = vd::Hdl64ReturnMode::Last;
    vd::PacketDecoder dec(vd::SensorModel::Hdl64e, hand_calibration(), cfg);
    dual.trailer(10'000, 0xF9, 2);  // the configuration wins over the unit
    ASSERT_EQ(dec.decode(dual.b.data(), dual.b.size(), 0, *pkt), vd::DecodeStatus::Ok);
    EXPECT_EQ(dec.last_return_mode(), vd::ReturnMode::Last);
    EXPECT_EQ(pkt->points[0].return_index, 0);
  }
  EXPECT_EQ(vd::parse_hdl64_return_mode("dual"), vd::Hdl64ReturnMode::Dual);
  EXPECT_EQ(vd::parse_hdl64_return_mode("auto"), vd::Hdl64ReturnMode::Auto);
  EXPECT_FALSE(vd::parse_hdl64_return_mode("both").has_value());
}

TEST(VelodyneDecoder, Hdl64eStatusCycle) {
  vd::PacketDecoder dec(vd::SensorModel::Hdl64e, hand_calibration());
  auto pkt = std::make_unique<DecodedPacket>();
  const std::pair<std::uint8_t, std::uint8_t> cycle[] = {
      {'H', 13}, {'M', 59}, {'S', 58}, {'D', 14}, {'N', 12}, {'Y', 26}, {'G', 'A'},
      {'T', 37}, {'V', 0x53}, {'1', 0x11}, {'7', 0x77}, {'Z', 1}};
  std::uint32_t us = 100;
  for (const auto& [t, v] : cycle) {
    PacketBuilder pb;
    for (std::size_t i = 0; i < 12; i += 2) pb.block(i, 0xEEFF, 100).block(i + 1, 0xDDFF, 100);
    pb.ret(0, 0, 1000, 1).trailer(us, t, v);
    us += 288;
    ASSERT_EQ(dec.decode(pb.b.data(), pb.b.size(), 0, *pkt), vd::DecodeStatus::Ok);
  }
  const auto& s = dec.unit_status();
  EXPECT_EQ(s.gps_hours, 13);
  EXPECT_EQ(s.gps_minutes, 59);
  EXPECT_EQ(s.gps_seconds, 58);
  EXPECT_EQ(s.gps_day, 14);
  EXPECT_EQ(s.gps_month, 12);
  EXPECT_EQ(s.gps_year, 26);
  EXPECT_EQ(s.gps_status, 'A');
  EXPECT_EQ(s.temperature_c, 37);
  EXPECT_EQ(s.firmware_version, 0x53);
  EXPECT_EQ(s.calibration_bytes[0], 1U);
  EXPECT_EQ(s.last_calibration_value[6], 0x77);
  EXPECT_EQ(s.unknown_status_types, 1U);
  EXPECT_EQ(s.status_bytes, 12U);
}

TEST(VelodyneDecoder, LegacyHdl64eTrailerIsNotATime) {
  // Original HDL-64E pattern lower, upper, upper, upper: no GPS time in the trailer, so the
  // packet is stamped from its arrival (12 blocks of 32 us before it).
  PacketBuilder pb;
  for (std::size_t i = 0; i < 12; ++i) {
    pb.block(i, (i % 4 == 0) ? 0xDDFF : 0xEEFF, static_cast<std::uint16_t>(1000 + 9 * i));
  }
  pb.ret(0, 0, 1000, 1).ret(1, 0, 1000, 1).trailer(0x6544204F, 'g', 'C');
  vd::PacketDecoder dec(vd::SensorModel::Hdl64e, hand_calibration());
  auto pkt = std::make_unique<DecodedPacket>();
  ASSERT_EQ(dec.decode(pb.b.data(), pb.b.size(), 10'000'000, *pkt), vd::DecodeStatus::Ok);
  EXPECT_EQ(pkt->stamp_ns, 10'000'000 - 12 * 32'000);
  EXPECT_EQ(pkt->points[0].laser, 32);  // block 0 is a lower block
  EXPECT_EQ(pkt->points[1].laser, 0);
  EXPECT_EQ(pkt->blocks[1].stamp_ns - pkt->blocks[0].stamp_ns, 32'000);
  EXPECT_EQ(dec.unit_status().status_bytes, 0U);
}

TEST(VelodyneDecoder, ReturnModesFromFactoryBytes) {
  const auto cal = vd::default_calibration(vd::SensorModel::Hdl32e);
  vd::PacketDecoder dec(vd::SensorModel::Hdl32e, cal);
  auto pkt = std::make_unique<DecodedPacket>();
  for (std::uint8_t mode : {vd::kFactoryStrongest, vd::kFactoryLast, vd::kFactoryDual}) {
    PacketBuilder pb;
    for (std::size_t i = 0; i < 12; ++i) {
      const auto az = static_cast<std::uint16_t>(mode == vd::kFactoryDual ? 100 + 20 * (i / 2)
                                                                             : 100 + 20 * i);
      pb.block(i, 0xEEFF, az).ret(i, 4, static_cast<std::uint16_t>(1000 + 10 * i), 9);
    }
    if (mode == vd::kFactoryDual) pb.ret(11, 4, 1100, 9);  // last pair: one echo, sent twice
    pb.trailer(5000, mode, vd::kProductHdl32e);
    ASSERT_EQ(dec.decode(pb.b.data(), pb.b.size(), 0, *pkt), vd::DecodeStatus::Ok);
    ASSERT_EQ(pkt->point_count, mode == vd::kFactoryDual ? 11U : 12U);
    if (mode == vd::kFactoryDual) {
      EXPECT_EQ(dec.stats().dual_duplicates, 1U);
      EXPECT_EQ(pkt->blocks[11].point_count, 0U);
      EXPECT_EQ(pkt->blocks[10].point_count, 1U);
      EXPECT_EQ(dec.last_return_mode(), vd::ReturnMode::Dual);
      EXPECT_TRUE(pkt->dual_return);
      EXPECT_EQ(pkt->points[0].return_index, 0);
      EXPECT_EQ(pkt->points[1].return_index, 1);
      // Both returns of a pair come from the same firing.
      EXPECT_EQ(pkt->points[0].stamp_ns, pkt->points[1].stamp_ns);
      EXPECT_EQ(pkt->points[2].stamp_ns - pkt->points[0].stamp_ns, 46'080);
    } else {
      EXPECT_EQ(dec.last_return_mode(),
                mode == vd::kFactoryLast ? vd::ReturnMode::Last : vd::ReturnMode::Strongest);
      EXPECT_EQ(pkt->points[1].return_index, 0);
      // HDL-32E: 46.08 us per block, laser 4 fires 4 x 1.152 us into it.
      EXPECT_EQ(pkt->points[1].stamp_ns - pkt->points[0].stamp_ns, 46'080);
      EXPECT_EQ(pkt->points[0].stamp_ns, 5'000'000 + 4 * 1'152);
    }
  }
}

TEST(VelodyneDecoder, Vlp16SecondFiringSequenceInterpolated) {
  const auto cal = vd::default_calibration(vd::SensorModel::Vlp16);
  vd::PacketDecoder dec(vd::SensorModel::Vlp16, cal);
  auto pkt = std::make_unique<DecodedPacket>();
  PacketBuilder pb;
  for (std::size_t i = 0; i < 12; ++i) {
    pb.block(i, 0xEEFF, static_cast<std::uint16_t>(35900 + 40 * i - (i >= 3 ? 36000 : 0)));
    pb.ret(i, 0, 5000, 1).ret(i, 16, 5000, 1);  // laser 0 of both firing sequences
  }
  pb.trailer(1000, vd::kFactoryStrongest, vd::kProductVlp16);
  ASSERT_EQ(dec.decode(pb.b.data(), pb.b.size(), 0, *pkt), vd::DecodeStatus::Ok);
  ASSERT_EQ(pkt->point_count, 24U);
  // Block 0 at 359.00 deg; next block 359.40: second sequence at 359.20 deg.
  EXPECT_EQ(pkt->points[0].azimuth_cdeg, 35900);
  EXPECT_EQ(pkt->points[1].azimuth_cdeg, 35920);
  // Across the wrap: block 2 at 359.80, block 3 at 0.20 -> 0.00 deg.
  EXPECT_EQ(pkt->points[5].azimuth_cdeg, 0);
  // Last block: the step from the previous block is used.
  EXPECT_EQ(pkt->points[23].azimuth_cdeg, pkt->points[22].azimuth_cdeg + 20);
  EXPECT_EQ(pkt->points[0].laser, 0);
  EXPECT_EQ(pkt->points[1].laser, 0);
  // The second sequence fires 55.296 us after the first; blocks are 110.592 us apart.
  EXPECT_EQ(pkt->points[1].stamp_ns - pkt->points[0].stamp_ns, 55'296);
  EXPECT_EQ(pkt->points[2].stamp_ns - pkt->points[0].stamp_ns, 110'592);
  // The firing time does not move the point: both sit at 10 m on their own azimuths.
  EXPECT_NEAR(std::hypot(pkt->points[1].x_m, pkt->points[1].y_m), 10.0 * std::cos(15 * kDeg), 1e-4);
}

TEST(VelodyneDecoder, HourClockWrapsAtTheTopOfTheHour) {
  vd::HourClock c;
  EXPECT_EQ(c.to_ns(3'599'999'000U), 3'599'999'000'000LL);
  EXPECT_EQ(c.to_ns(500U), 3'600'000'500'000LL);           // wrapped: next hour
  EXPECT_EQ(c.to_ns(3'599'999'800U), 3'599'999'800'000LL);  // late packet of the old hour
  EXPECT_EQ(c.to_ns(1'500U), 3'600'001'500'000LL);
}

TEST(VelodyneDecoder, AnOutOfRangeGpsTimeStaysOnTheSensorsClock) {
  // HDL-32E packets 553 us apart on the sensor's clock, arriving on a host clock far from
  // it; the second carries a time beyond the hour. It is counted and stamped from the first
  // packet's time plus the arrival gap, not with the host time.
  const auto cal = vd::default_calibration(vd::SensorModel::Hdl32e);
  vd::PacketDecoder dec(vd::SensorModel::Hdl32e, cal);
  auto pkt = std::make_unique<DecodedPacket>();
  const auto packet = [](std::uint32_t gps_us) {
    PacketBuilder pb;
    for (std::size_t i = 0; i < 12; ++i) {
      pb.block(i, 0xEEFF, static_cast<std::uint16_t>(1000 + 20 * i)).ret(i, 0, 5000, 1);
    }
    pb.trailer(gps_us, vd::kFactoryStrongest, vd::kProductHdl32e);
    return pb;
  };
  constexpr std::int64_t kHost = 1'700'000'000'000'000'000LL;
  PacketBuilder good = packet(2'000'000U);
  ASSERT_EQ(dec.decode(good.b.data(), good.b.size(), kHost, *pkt), vd::DecodeStatus::Ok);
  EXPECT_EQ(pkt->stamp_ns, 2'000'000'000LL);
  PacketBuilder bad = packet(0xFFFFFFFFU);
  ASSERT_EQ(dec.decode(bad.b.data(), bad.b.size(), kHost + 553'000, *pkt), vd::DecodeStatus::Ok);
  EXPECT_EQ(dec.stats().bad_gps_time, 1U);
  EXPECT_EQ(pkt->stamp_ns, 2'000'553'000LL);
  EXPECT_EQ(pkt->points[0].stamp_ns, 2'000'553'000LL);
  // A host clock that steps back does not move the stamp back.
  ASSERT_EQ(dec.decode(bad.b.data(), bad.b.size(), kHost - 5'000'000, *pkt), vd::DecodeStatus::Ok);
  EXPECT_EQ(pkt->stamp_ns, 2'000'000'000LL);
  PacketBuilder next = packet(2'001'106U);
  ASSERT_EQ(dec.decode(next.b.data(), next.b.size(), kHost + 1'106'000, *pkt), vd::DecodeStatus::Ok);
  EXPECT_EQ(pkt->stamp_ns, 2'001'106'000LL);
  EXPECT_EQ(dec.stats().bad_gps_time, 2U);
  // With no good time yet there is no sensor clock to stay on: the arrival stamps it.
  vd::PacketDecoder fresh(vd::SensorModel::Hdl32e, cal);
  ASSERT_EQ(fresh.decode(bad.b.data(), bad.b.size(), kHost, *pkt), vd::DecodeStatus::Ok);
  EXPECT_EQ(pkt->stamp_ns, kHost);
}

TEST(VelodyneDecoder, AnyRotationalCorrectionKeepsTheAzimuthInATurn) {
  // A hand-built calibration is not checked by a loader: corrections of a turn and more
  // still give point azimuths in 0..35999, the same as their equivalent within half a turn.
  for (const double rot_deg : {400.0, -400.0, 720.5, 179.0, -181.0}) {
    vd::Calibration cal = vd::default_calibration(vd::SensorModel::Hdl32e);
    cal.lasers[0].rot_correction_rad = rot_deg * kDeg;
    vd::PacketDecoder dec(vd::SensorModel::Hdl32e, cal);
    auto pkt = std::make_unique<DecodedPacket>();
    PacketBuilder pb;
    for (std::size_t i = 0; i < 12; ++i) pb.block(i, 0xEEFF, static_cast<std::uint16_t>(35000 + 80 * i)).ret(i, 0, 5000, 1);
    pb.trailer(1000, vd::kFactoryStrongest, vd::kProductHdl32e);
    ASSERT_EQ(dec.decode(pb.b.data(), pb.b.size(), 0, *pkt), vd::DecodeStatus::Ok);
    ASSERT_EQ(pkt->point_count, 12U);
    for (std::size_t i = 0; i < 12; ++i) {
      const int az = pkt->points[i].azimuth_cdeg;
      ASSERT_GE(az, 0) << rot_deg;
      ASSERT_LT(az, 36000) << rot_deg;
      const long want = ((35000L + 80L * static_cast<long>(i) - std::lround(rot_deg * 100.0)) % 36000 + 36000) % 36000;
      EXPECT_EQ(az, want) << rot_deg << " block " << i;
    }
  }
}

TEST(VelodyneDecoder, MalformedPacketsAreCountedByReason) {
  const auto cal = vd::default_calibration(vd::SensorModel::Hdl32e);
  vd::PacketDecoder dec(vd::SensorModel::Hdl32e, cal);
  auto pkt = std::make_unique<DecodedPacket>();
  PacketBuilder pb;
  for (std::size_t i = 0; i < 12; ++i) pb.block(i, 0xEEFF, static_cast<std::uint16_t>(100 * i)).ret(i, 0, 1000, 1);
  std::vector<std::uint8_t> longer(pb.b.begin(), pb.b.end());
  longer.push_back(0);
  EXPECT_EQ(dec.decode(pb.b.data(), 1205, 0, *pkt), vd::DecodeStatus::ShortDatagram);
  EXPECT_EQ(dec.decode(pb.b.data(), 0, 0, *pkt), vd::DecodeStatus::ShortDatagram);
  EXPECT_EQ(dec.decode(nullptr, 1206, 0, *pkt), vd::DecodeStatus::ShortDatagram);
  EXPECT_EQ(dec.decode(longer.data(), longer.size(), 0, *pkt), vd::DecodeStatus::LongDatagram);
  EXPECT_EQ(pkt->point_count, 0U);
  // Wrong id on block 3, a lower-block id on an HDL-32E, azimuths 36001 and 65535,
  // and 36000 which is 0.
  pb.block(3, 0x1234, 300).block(4, 0xDDFF, 400).block(5, 0xEEFF, 36001);
  pb.block(6, 0xEEFF, 65535).block(7, 0xEEFF, 36000);
  ASSERT_EQ(dec.decode(pb.b.data(), pb.b.size(), 0, *pkt), vd::DecodeStatus::Ok);
  EXPECT_EQ(dec.stats().short_datagrams, 3U);
  EXPECT_EQ(dec.stats().long_datagrams, 1U);
  EXPECT_EQ(dec.stats().bad_block_id, 2U);
  EXPECT_EQ(dec.stats().bad_azimuth, 2U);
  EXPECT_EQ(pkt->point_count, 8U);  // 12 blocks, 4 rejected
  EXPECT_FALSE(pkt->blocks[3].valid);
  EXPECT_FALSE(pkt->blocks[5].valid);
  EXPECT_EQ(pkt->blocks[3].point_count, 0U);
  EXPECT_TRUE(pkt->blocks[7].valid);
  EXPECT_EQ(pkt->blocks[7].azimuth_cdeg, 0);
  for (std::size_t i = 0; i < pkt->point_count; ++i) EXPECT_LT(pkt->points[i].azimuth_cdeg, 36000);
  // Every block bad: nothing decoded, counted.
  PacketBuilder junk;
  for (std::size_t i = 0; i < 12; ++i) junk.block(i, 0xABCD, 100);
  EXPECT_EQ(dec.decode(junk.b.data(), junk.b.size(), 0, *pkt), vd::DecodeStatus::NoValidBlock);
  EXPECT_EQ(dec.stats().no_valid_block, 1U);
  EXPECT_EQ(dec.stats().bad_block_id, 14U);
}

TEST(VelodyneDecoder, RejectsCalibrationWithTooFewLasers) {
  EXPECT_THROW(vd::PacketDecoder(vd::SensorModel::Hdl64e,
                                 vd::default_calibration(vd::SensorModel::Hdl32e)),
               vd::CalibrationError);
}
