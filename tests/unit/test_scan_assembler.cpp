// Scan assembly on synthetic decoded packets: split at blocks past the cut angle, gaps,
// late and duplicate packets, capacity, the last partial revolution.
#include <gtest/gtest.h>

#include <memory>

#include "terraind/pipeline/scan_assembler.hpp"

using terraind::DecodedPacket;
using terraind::Scan;
using terraind::ScanAssembler;
using terraind::ScanAssemblerConfig;

namespace {
/// 12 blocks `step` apart from `az0`, one point per block; `pair` repeats each azimuth twice.
void make_packet(DecodedPacket& p, std::uint32_t az0, std::uint32_t step, bool pair = false) {
  p.clear();
  p.block_count = 12;
  for (std::size_t i = 0; i < 12; ++i) {
    auto& b = p.blocks[i];
    const std::uint32_t k = pair ? static_cast<std::uint32_t>(i / 2) : static_cast<std::uint32_t>(i);
    b.azimuth_cdeg = static_cast<std::uint16_t>((az0 + k * step) % 36000);
    b.valid = true;
    b.first_point = static_cast<std::uint16_t>(p.point_count);
    b.point_count = 1;
    auto& pt = p.points[p.point_count++];
    pt.azimuth_cdeg = b.azimuth_cdeg;
    pt.stamp_ns = static_cast<std::int64_t>(az0 + k * step) * 1000;
    pt.x_m = static_cast<float>(b.azimuth_cdeg);
  }
}
}  // namespace

TEST(ScanAssembler, SplitsAtTheFirstBlockPastTheCut) {
  ScanAssembler a;
  Scan s = a.make_scan();
  auto p = std::make_unique<DecodedPacket>();
  std::vector<std::pair<std::size_t, bool>> done;  // points, partial
  std::vector<float> first_x;
  // Start at 300 deg, 20 cdeg per block, 240 cdeg per packet, three turns.
  std::uint32_t az = 30000;
  for (int i = 0; i < 450; ++i, az += 240) {
    make_packet(*p, az % 36000, 20);
    if (a.add(*p, s)) {
      done.emplace_back(s.points.size(), s.partial());
      first_x.push_back(s.points.front().x_m);
      EXPECT_EQ(s.index, done.size() - 1);
      // Every block of the finished scan lies before the wrap.
      EXPECT_GT(s.points.back().x_m, 35000.0F);
    }
  }
  ASSERT_TRUE(a.flush(s));
  done.emplace_back(s.points.size(), s.partial());
  ASSERT_EQ(done.size(), 4U);
  EXPECT_TRUE(done[0].second);               // began mid-turn
  EXPECT_EQ(done[0].first, 6000U / 20U);     // 300..360 deg
  EXPECT_FALSE(done[1].second);
  EXPECT_EQ(done[1].first, 36000U / 20U);    // exactly one block per 20 cdeg
  EXPECT_FALSE(done[2].second);
  EXPECT_EQ(done[2].first, 1800U);
  EXPECT_TRUE(done[3].second);               // the rest at the end
  EXPECT_EQ(done[0].first + done[1].first + done[2].first + done[3].first, 450U * 12U);
  EXPECT_EQ(first_x[0], 30000.0F);
  EXPECT_EQ(a.stats().scans, 4U);
  EXPECT_EQ(a.stats().lost_packets, 0U);
  EXPECT_EQ(a.stats().late_or_duplicate, 0U);
}

TEST(ScanAssembler, ConfigurableCutAngle) {
  ScanAssembler a({.cut_angle_deg = 90.0});
  Scan s = a.make_scan();
  auto p = std::make_unique<DecodedPacket>();
  std::uint32_t az = 0;
  int ready = 0;
  for (int i = 0; i < 200; ++i, az += 240) {
    make_packet(*p, az % 36000, 20);
    if (a.add(*p, s)) {
      ++ready;
      EXPECT_LT(s.points.back().x_m, 9000.0F);
      EXPECT_GE(s.points.back().x_m, 8980.0F);
    }
  }
  EXPECT_EQ(ready, 2);  // 200 x 240 cdeg from 0: past 90 deg at 9000 and 45000 cdeg
  ASSERT_TRUE(a.flush(s));
  EXPECT_EQ(s.index, 2U);
  // The blocks from 90 deg on opened the last revolution.
  EXPECT_EQ(s.points.front().x_m, 9000.0F);
  EXPECT_TRUE(s.starts_at_cut);
}

TEST(ScanAssembler, CountsGapsLateAndDuplicatePackets) {
  ScanAssembler a;
  Scan s = a.make_scan();
  auto p = std::make_unique<DecodedPacket>();
  auto q = std::make_unique<DecodedPacket>();
  std::uint32_t az = 100;
  for (int i = 0; i < 20; ++i, az += 240) {
    make_packet(*p, az, 20);
    EXPECT_FALSE(a.add(*p, s));
  }
  EXPECT_FALSE(a.add(*p, s));  // the same packet again
  make_packet(*q, az - 3 * 240, 20);
  EXPECT_FALSE(a.add(*q, s));  // overtaken on the way
  EXPECT_EQ(a.stats().late_or_duplicate, 2U);
  const std::size_t before = s.points.size();
  EXPECT_EQ(before, 20U * 12U);
  az += 3 * 240;  // three packets lost
  make_packet(*p, az, 20);
  EXPECT_FALSE(a.add(*p, s));
  EXPECT_EQ(s.lost_packets, 3U);
  EXPECT_EQ(a.stats().lost_packets, 3U);
  // Invalid blocks carry no points and do not count for ordering.
  make_packet(*p, az + 240, 20);
  for (auto& b : p->blocks) b.valid = false;
  EXPECT_FALSE(a.add(*p, s));
  EXPECT_EQ(a.stats().empty_packets, 1U);
  EXPECT_EQ(s.points.size(), before + 12U);
}

TEST(ScanAssembler, DualReturnPairsAndCapacity) {
  ScanAssembler a({.max_points = 1000});
  Scan s = a.make_scan();
  const auto cap = s.points.capacity();
  auto p = std::make_unique<DecodedPacket>();
  std::uint32_t az = 0;
  for (int i = 0; i < 300; ++i, az += 120) {
    make_packet(*p, az % 36000, 20, true);
    (void)a.add(*p, s);
  }
  EXPECT_EQ(a.stats().azimuth_backsteps, 0U);  // equal azimuths of a pair are no step back
  EXPECT_GT(a.stats().overflow_points, 0U);
  EXPECT_EQ(s.points.capacity(), cap);         // never grew
  EXPECT_LE(s.points.size(), 1000U);
}

// A sensor that restarts mid-turn: its azimuth goes back 90 degrees and carries on from there.
// Eight packets in a row behind the last one, in order among themselves, and the assembler
// follows the stream: the revolution in progress ends before the eighth (partial), the next
// begins with it (partial too), and the turns after it are whole again. Without this, every
// packet up to the old azimuth (a quarter turn here, up to half a turn) was dropped as late.
TEST(ScanAssembler, FollowsTheStreamWhenTheAzimuthGoesBack) {
  ScanAssembler a;
  Scan s = a.make_scan();
  auto p = std::make_unique<DecodedPacket>();
  std::vector<Scan> done;
  auto feed = [&](std::uint32_t az) {
    make_packet(*p, az % 36000, 20);
    if (a.add(*p, s)) done.push_back(s);
  };
  std::uint32_t az = 0;
  for (int i = 0; i < 200; ++i, az += 240) feed(az);  // 48,000 cdeg: one turn and a third
  ASSERT_EQ(done.size(), 1U);
  const std::size_t before_jump = a.stats().packets;
  az -= 240 + 9000;  // the next packet 90 degrees behind the last one
  for (int i = 0; i < 400; ++i, az += 240) feed(az);
  EXPECT_EQ(a.stats().azimuth_resyncs, 1U);
  EXPECT_EQ(a.stats().late_or_duplicate, ScanAssembler::kResyncPackets - 1);
  ASSERT_GE(done.size(), 3U);
  // done[1]: from the cut to the jump, ended there (not at the cut).
  EXPECT_TRUE(done[1].starts_at_cut);
  EXPECT_FALSE(done[1].ends_at_cut);
  EXPECT_TRUE(done[1].partial());
  EXPECT_EQ(done[1].points.size(), (200U - 150U) * 12U);  // packets 150-199 of the first stretch
  // done[2]: from the eighth packet behind up to the next cut, partial; then whole turns.
  EXPECT_FALSE(done[2].starts_at_cut);
  EXPECT_TRUE(done[2].ends_at_cut);
  EXPECT_EQ(done[2].points.front().x_m,
            static_cast<float>((48000U - 240U - 9000U + (ScanAssembler::kResyncPackets - 1) * 240U) % 36000U));
  for (std::size_t k = 3; k < done.size(); ++k) {
    EXPECT_FALSE(done[k].partial()) << k;
    EXPECT_EQ(done[k].points.size(), 36000U / 20U) << k;
  }
  // Every block of every packet taken is in a revolution (the late ones were dropped).
  ASSERT_TRUE(a.flush(s));
  done.push_back(s);
  std::size_t points = 0;
  for (const Scan& d : done) points += d.points.size();
  EXPECT_EQ(points, (200U + 400U - (ScanAssembler::kResyncPackets - 1)) * 12U);
  EXPECT_EQ(a.stats().packets, before_jump + 400U);
  EXPECT_EQ(a.stats().lost_packets, 0U);
}

// Repeats and stragglers are dropped and never taken for a jump: the same packet again and
// again (no order among them), and a few packets overtaken on the way.
TEST(ScanAssembler, RepeatsAndStragglersNeverResync) {
  ScanAssembler a;
  Scan s = a.make_scan();
  auto p = std::make_unique<DecodedPacket>();
  std::uint32_t az = 100;
  for (int i = 0; i < 20; ++i, az += 240) {
    make_packet(*p, az, 20);
    (void)a.add(*p, s);
  }
  for (int k = 0; k < 30; ++k) EXPECT_FALSE(a.add(*p, s));  // the last packet, 30 more times
  for (std::uint32_t k = 1; k < ScanAssembler::kResyncPackets; ++k) {  // 7 old ones, in order
    make_packet(*p, az - 240 * (10 - k), 20);
    EXPECT_FALSE(a.add(*p, s));
  }
  make_packet(*p, az, 20);  // and the stream goes on
  EXPECT_FALSE(a.add(*p, s));
  EXPECT_EQ(a.stats().late_or_duplicate, 30U + ScanAssembler::kResyncPackets - 1);
  EXPECT_EQ(a.stats().azimuth_resyncs, 0U);
  EXPECT_EQ(s.points.size(), 21U * 12U);
  EXPECT_EQ(s.lost_packets, 0U);
}
