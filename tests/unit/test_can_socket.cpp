// Local-socket CAN back-end and the test ECU: datagram layout, loopback only, and a real-time
// run on 127.0.0.1 where the ECU checks every frame (CRC, alive counter, period) while the
// lidar feed stops and comes back.
#include <gtest/gtest.h>

#include <time.h>

#include "terraind/hal/can_bus.hpp"
#include "terraind/hal/vehicle_link.hpp"
#include "terraind/pipeline/vehicle/safety.hpp"
#include "tools/test_ecu.hpp"

using namespace terraind;

namespace {
std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
void sleep_until(std::int64_t t) {
  timespec ts{static_cast<time_t>(t / 1000000000LL), static_cast<long>(t % 1000000000LL)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
  }
}
}  // namespace

TEST(CanSocket, DatagramLayoutRoundTrip) {
  hal::CanFrame f;
  f.id = 0x100;
  f.dlc = 8;
  f.data = {1, 2, 3, 4, 5, 6, 7, 8};
  f.stamp_ns = 0x0102030405060708LL;
  std::uint8_t b[hal::kCanDatagramBytes];
  ASSERT_EQ(hal::encode_can_datagram(f, b), 28U);
  EXPECT_EQ(std::string(reinterpret_cast<char*>(b), 4), "TCAN");
  EXPECT_EQ(b[4], 1);
  EXPECT_EQ(b[6], 8);
  EXPECT_EQ(b[8], 0x00);
  EXPECT_EQ(b[9], 0x01);  // id little-endian
  EXPECT_EQ(b[12], 0x08);
  EXPECT_EQ(b[19], 0x01);  // stamp little-endian
  EXPECT_EQ(b[20], 1);
  EXPECT_EQ(b[27], 8);
  hal::CanFrame g;
  ASSERT_EQ(hal::decode_can_datagram(b, 28, g), hal::CanDatagramStatus::Ok);
  EXPECT_EQ(g.id, f.id);
  EXPECT_EQ(g.stamp_ns, f.stamp_ns);
  EXPECT_EQ(g.data, f.data);
  EXPECT_EQ(hal::decode_can_datagram(b, 27, g), hal::CanDatagramStatus::WrongSize);
  b[6] = 9;
  EXPECT_EQ(hal::decode_can_datagram(b, 28, g), hal::CanDatagramStatus::BadDlc);
  b[6] = 8;
  b[0] = 'X';
  EXPECT_EQ(hal::decode_can_datagram(b, 28, g), hal::CanDatagramStatus::BadMagic);
}

TEST(CanSocket, LoopbackOnlyAndMissingReceiverIsCounted) {
  EXPECT_THROW((void)hal::open_can_socket("192.168.1.10:29536"), hal::CanOpenError);
  EXPECT_THROW((void)hal::open_can_socket("127.0.0.1:0"), hal::CanOpenError);
  std::uint16_t port = 0;
  {
    hal::CanSocketReceiver probe(0);  // find a free port, then close it
    port = probe.port();
  }
  auto bus = hal::open_can_socket("127.0.0.1:" + std::to_string(port));
  hal::CanFrame f;
  f.id = 0x100;
  f.dlc = 8;
  int errors = 0;
  for (int i = 0; i < 5; ++i) errors += bus->send(f) == -1 ? 1 : 0;
  EXPECT_GE(errors, 1) << "ECONNREFUSED from the closed port must show";
  EXPECT_EQ(bus->stats().send_errors, static_cast<std::uint64_t>(errors));
  EXPECT_GE(bus->stats().no_ack, 1U);
}

TEST(CanSocket, EcuSeesValidFramesStopWithinTwoPeriodsOfTimeoutAndResume) {
  test::TestEcu ecu;
  auto bus = hal::open_can_socket("127.0.0.1:" + std::to_string(ecu.port()));
  const vehicle::SafetyParams sp{.lidar_timeout_s = 0.15, .plan_timeout_s = 0.15, .max_consecutive_misses = 3,
                                 .resume_after_s = 0.3};
  vehicle::VehicleController controller({.safety = sp});
  hal::VehicleLink link(*bus, nullptr, controller);

  constexpr std::int64_t kPeriod = 50'000'000;  // 20 Hz, like an HDL-32E
  constexpr int kPeriods = 50;
  const int feed_stop = 20;   // last scan in period 20
  const int feed_back = 32;
  const std::int64_t t0 = mono_ns() + kPeriod;
  std::int64_t stop_sent_ns = 0;
  std::int64_t back_ns = 0;
  for (int k = 0; k < kPeriods; ++k) {
    const std::int64_t t = t0 + k * kPeriod;
    sleep_until(t);
    const std::int64_t now = mono_ns();
    if (k <= feed_stop || k >= feed_back) {
      controller.on_scan(now);
      controller.on_plan(now, {.ok = true, .speed_mps = 1.5, .steering_deg = -4.0, .template_index = 3}, false);
    }
    if (k == feed_stop) stop_sent_ns = now;
    if (k == feed_back) back_ns = now;
    (void)link.tick(now);
  }
  // let the last datagrams arrive
  const std::int64_t deadline = mono_ns() + 500'000'000;
  while (ecu.report().drive_frames < kPeriods && mono_ns() < deadline) sleep_until(mono_ns() + 5'000'000);
  ecu.stop();
  const auto rep = ecu.report();
  const auto frames = ecu.frames();
  ASSERT_EQ(rep.drive_frames, static_cast<std::uint64_t>(kPeriods));
  EXPECT_EQ(rep.status_frames, static_cast<std::uint64_t>(kPeriods));
  EXPECT_EQ(rep.bad_crc, 0U);
  EXPECT_EQ(rep.counter_jumps, 0U);
  EXPECT_EQ(rep.malformed, 0U);
  // steady period: the mean within 10 %, no gap near a missing frame (this VM's timer jitter
  // reaches tens of ms, so single intervals get a wide band)
  EXPECT_NEAR(rep.mean_period_ms, 50.0, 5.0);
  EXPECT_LT(rep.max_period_ms, 2.0 * 50.0 + 40.0);

  const std::int64_t timeout_ns = static_cast<std::int64_t>(sp.lidar_timeout_s * 1e9);
  const test::EcuFrame* first_stop = nullptr;
  for (const auto& f : frames) {
    if (f.arrival_ns > stop_sent_ns && f.cmd.mode != vehicle::DriveMode::Drive) {
      first_stop = &f;
      break;
    }
  }
  ASSERT_NE(first_stop, nullptr);
  EXPECT_LE(first_stop->arrival_ns - stop_sent_ns, timeout_ns + 2 * kPeriod);
  EXPECT_EQ(first_stop->cmd.speed_mps, 0.0);
  EXPECT_TRUE(first_stop->status.reasons & vehicle::kReasonLidarStale);
  // driving again only after resume_after_s of fresh data
  for (const auto& f : frames) {
    if (f.arrival_ns > first_stop->arrival_ns && f.arrival_ns < back_ns + static_cast<std::int64_t>(sp.resume_after_s * 1e9) - 5'000'000) {
      EXPECT_NE(f.cmd.mode, vehicle::DriveMode::Drive) << (f.arrival_ns - back_ns) / 1000000 << " ms after data returned";
    }
  }
  EXPECT_EQ(frames.back().cmd.mode, vehicle::DriveMode::Drive);
  EXPECT_DOUBLE_EQ(frames.back().cmd.steering_deg, -4.0);
}
