// Local-socket CAN back-end and the test ECU: datagram layout, loopback only, and a real-time
// run on 127.0.0.1 where the ECU checks every frame (CRC, alive counter, period) while the
// lidar feed stops and comes back.
#include <gtest/gtest.h>

#include <time.h>
#include <unistd.h>

#include <array>
#include <cstdlib>

#include "terraind/hal/can_bus.hpp"
#include "terraind/hal/vehicle_link.hpp"
#include "terraind/pipeline/vehicle/safety.hpp"
#include "tools/test_ecu.hpp"
#include "udp_test_sender.hpp"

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

// The controller's reports come back to the bus's user as error frames (SocketCAN: bus-off,
// error-passive in data[1], tx timeouts, missing acks), with the same class bits on the socket
// back-end: each is counted by kind; a VehicleLink drains them every tick, and a bus-off or
// an error-passive report sets the bus-error reason in that tick's Status frame.
TEST(CanSocket, ErrorFramesFromTheBusAreCountedAndReported) {
  hal::CanSocketReceiver ecu(0);
  auto bus = hal::open_can_socket("127.0.0.1:" + std::to_string(ecu.port()));
  hal::CanFrame f;
  f.id = 0x100;
  f.dlc = 8;
  ASSERT_EQ(bus->send(f), 1);
  hal::CanFrame got;
  ASSERT_EQ(ecu.receive(got, 1'000'000'000), 1);  // the ECU now knows where the bus is
  auto error_frame = [](std::uint32_t cls, std::uint8_t crtl) {
    hal::CanFrame e;
    e.error = true;
    e.id = cls;
    e.dlc = 8;
    e.data[1] = crtl;
    return e;
  };
  ASSERT_EQ(ecu.send_back(error_frame(hal::kCanErrBusOff, 0)), 1);
  ASSERT_EQ(ecu.send_back(error_frame(hal::kCanErrCrtl, hal::kCanErrCrtlTxPassive)), 1);
  ASSERT_EQ(ecu.send_back(error_frame(hal::kCanErrTxTimeout | hal::kCanErrAck, 0)), 1);
  ASSERT_EQ(ecu.send_back(error_frame(hal::kCanErrCrtl, 0)), 1);  // a controller report without a state
  hal::CanFrame data;
  data.id = 0x321;
  data.dlc = 2;
  ASSERT_EQ(ecu.send_back(data), 1);
  int frames = 0;
  for (int i = 0; i < 100 && frames < 5; ++i) frames += bus->receive(got, 20'000'000) == 1 ? 1 : 0;
  EXPECT_EQ(frames, 5);
  const hal::CanBusStats& s = bus->stats();
  EXPECT_EQ(s.error_frames, 4U);
  EXPECT_EQ(s.bus_off, 1U);
  EXPECT_EQ(s.error_passive, 1U);
  EXPECT_EQ(s.tx_timeouts, 1U);
  EXPECT_EQ(s.no_ack, 1U);
  EXPECT_EQ(s.received, 1U);
  EXPECT_EQ(s.receive_errors, 0U);
  EXPECT_EQ(bus->receive(got, 0), 0);  // nothing more

  // through a VehicleLink: no report, no reason; a bus-off report, the reason in that tick
  vehicle::VehicleController controller({});
  hal::VehicleLink link(*bus, nullptr, controller);
  std::int64_t now = 1'000'000'000;
  EXPECT_EQ(link.tick(now).status.reasons & vehicle::kReasonBusError, 0);
  for (int i = 0; i < 2; ++i) ASSERT_EQ(ecu.receive(got, 1'000'000'000), 1);  // its two frames
  ASSERT_EQ(ecu.send_back(error_frame(hal::kCanErrBusOff, 0)), 1);
  bool reported = false;
  for (int i = 0; i < 50 && !reported; ++i) {
    now += 100'000'000;
    reported = (link.tick(now).status.reasons & vehicle::kReasonBusError) != 0;
    if (!reported) usleep(10'000);
  }
  EXPECT_TRUE(reported);
  EXPECT_EQ(link.bus_stats().bus_off, 2U);
  now += 100'000'000;
  EXPECT_EQ(link.tick(now).status.reasons & vehicle::kReasonBusError, 0);  // said once per report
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
  // Per tick: the controller's clock (`now`), how late the loop woke for it and how long the
  // tick took (the scheduler's share, measured: on an idle machine well under 1 ms), and the
  // wall clock just before and after the tick (the socket back-end stamps each frame with the
  // wall clock as it sends).
  std::array<std::int64_t, kPeriods> now_ns{}, late_ns{}, busy_ns{}, wall_before_ns{}, wall_after_ns{};
  const std::int64_t t0 = mono_ns() + kPeriod;
  for (int k = 0; k < kPeriods; ++k) {
    const std::int64_t t = t0 + k * kPeriod;
    sleep_until(t);
    const std::int64_t now = mono_ns();
    const auto i = static_cast<std::size_t>(k);
    now_ns[i] = now;
    late_ns[i] = now - t;
    wall_before_ns[i] = test::realtime_ns();
    if (k <= feed_stop || k >= feed_back) {
      controller.on_scan(now);
      controller.on_plan(now, {.ok = true, .speed_mps = 1.5, .steering_deg = -4.0, .template_index = 3}, false);
    }
    (void)link.tick(now);
    wall_after_ns[i] = test::realtime_ns();
    busy_ns[i] = mono_ns() - t;
  }
  // Let the last datagrams arrive: a condition with a generous deadline, not a fixed wait.
  const std::int64_t deadline = mono_ns() + 10'000'000'000;
  while ((ecu.report().drive_frames < kPeriods || ecu.report().status_frames < kPeriods) &&
         mono_ns() < deadline) {
    sleep_until(mono_ns() + 5'000'000);
  }
  ecu.stop();
  const auto rep = ecu.report();
  const auto frames = ecu.frames();
  ASSERT_EQ(rep.drive_frames, static_cast<std::uint64_t>(kPeriods));
  EXPECT_EQ(rep.status_frames, static_cast<std::uint64_t>(kPeriods));
  EXPECT_EQ(rep.bad_crc, 0U);
  EXPECT_EQ(rep.counter_jumps, 0U);
  EXPECT_EQ(rep.malformed, 0U);
  // One sender socket, loopback: the ECU gets the frames in send order, so frame k is the one
  // tick k sent (its counter says so), and it was sent during that tick (its stamp), never
  // held back or sent twice.
  for (std::size_t k = 0; k < frames.size(); ++k) {
    ASSERT_EQ(frames[k].cmd.alive_counter, k % 16) << k;
    EXPECT_GE(frames[k].stamp_ns, wall_before_ns[k]) << k;
    EXPECT_LE(frames[k].stamp_ns, wall_after_ns[k]) << k;
    EXPECT_GE(frames[k].arrival_ns, now_ns[k]) << k;
  }
  // Steady period, measured on the frames' own stamps: every interval is the command period
  // up to how late the loop woke for its two ticks and how long they took (plus 1 ms); the mean
  // within 10 %, allowing for the lateness of the last tick over the 49 intervals.
  for (std::size_t k = 1; k < frames.size(); ++k) {
    const std::int64_t interval = frames[k].stamp_ns - frames[k - 1].stamp_ns;
    const std::int64_t allowed = std::max(busy_ns[k], busy_ns[k - 1]) + 1'000'000;
    EXPECT_LE(std::abs(interval - kPeriod), allowed) << "interval " << k << ": " << interval / 1000 << " us";
  }
  const double mean_ms =
      static_cast<double>(frames.back().stamp_ns - frames.front().stamp_ns) * 1e-6 / (kPeriods - 1);
  EXPECT_NEAR(mean_ms, 50.0, 5.0 + static_cast<double>(busy_ns.back()) * 1e-6 / (kPeriods - 1));

  // Stop within two periods of the timeout, on the controller's clock. The controller stops at
  // the first tick past the timeout, at most one tick interval after it; a tick interval is
  // one period plus how late the loop woke for that tick, which is added explicitly.
  const std::int64_t timeout_ns = static_cast<std::int64_t>(sp.lidar_timeout_s * 1e9);
  std::size_t first_stop = 0;
  for (std::size_t k = static_cast<std::size_t>(feed_stop) + 1; k < frames.size(); ++k) {
    if (frames[k].cmd.mode != vehicle::DriveMode::Drive) {
      first_stop = k;
      break;
    }
  }
  ASSERT_NE(first_stop, 0U) << "no stop frame after the feed stopped";
  const std::int64_t stop_after_ns = now_ns[first_stop] - now_ns[static_cast<std::size_t>(feed_stop)];
  EXPECT_GT(stop_after_ns, timeout_ns) << "stopped before the timeout";
  EXPECT_LE(stop_after_ns, timeout_ns + 2 * kPeriod + late_ns[first_stop]);
  EXPECT_EQ(frames[first_stop].cmd.speed_mps, 0.0);
  EXPECT_TRUE(frames[first_stop].status.reasons & vehicle::kReasonLidarStale);
  // Stop frames all through the gap.
  for (std::size_t k = first_stop; k < static_cast<std::size_t>(feed_back); ++k) {
    EXPECT_NE(frames[k].cmd.mode, vehicle::DriveMode::Drive) << k;
  }
  // Driving again only after resume_after_s of fresh data (on the controller's clock).
  const std::int64_t back_ns = now_ns[static_cast<std::size_t>(feed_back)];
  for (std::size_t k = static_cast<std::size_t>(feed_back); k < frames.size(); ++k) {
    if (now_ns[k] - back_ns < static_cast<std::int64_t>(sp.resume_after_s * 1e9)) {
      EXPECT_NE(frames[k].cmd.mode, vehicle::DriveMode::Drive) << (now_ns[k] - back_ns) / 1000000 << " ms after data returned";
    }
  }
  EXPECT_EQ(frames.back().cmd.mode, vehicle::DriveMode::Drive);
  EXPECT_DOUBLE_EQ(frames.back().cmd.steering_deg, -4.0);
}
