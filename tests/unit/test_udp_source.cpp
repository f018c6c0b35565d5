// Live UDP source on real loopback sockets (127.0.0.1, ephemeral ports), fed with real
// Velodyne datagrams from ../shared/data.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <thread>
#include <vector>

#include "capture_frames.hpp"
#include "terraind/hal/udp_source.hpp"
#include "test_data.hpp"
#include "udp_test_sender.hpp"

using terraind::hal::ArrivalClock;
using terraind::hal::Datagram;
using terraind::hal::ReadStatus;
using terraind::hal::UdpSource;
using terraind::hal::UdpSourceConfig;
using terraind::test::kLoopback;
using terraind::test::LoopbackSender;

namespace {

constexpr std::int64_t kMs = 1'000'000;

UdpSourceConfig loopback_config(bool with_position) {
  UdpSourceConfig c;
  c.bind_address = "127.0.0.1";
  c.data_port = 0;
  c.with_position = with_position;
  c.position_port = 0;
  return c;
}

std::vector<terraind::test::CapturedDatagram> short_capture() {
  return terraind::test::read_udp_datagrams(terraind::test::data("velodyne/pcap/hdl32e-short.pcap"));
}

std::int64_t thread_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}

long rmem_max() {
  std::ifstream in("/proc/sys/net/core/rmem_max");
  long v = 0;
  in >> v;
  return v;
}

}  // namespace

TEST(UdpSource, DeliversRealDatagramsWithStampsAndAddresses) {
  UdpSource src(loopback_config(true));
  ASSERT_NE(src.data_port(), 0);
  ASSERT_NE(src.position_port(), 0);
  ASSERT_NE(src.data_port(), src.position_port());
  // Linux has SO_TIMESTAMPNS; the stamps then come from the kernel.
  EXPECT_EQ(src.arrival_clock(), ArrivalClock::KernelRealtime);

  // Linux turns receive stamping on for the first stamping socket through deferred work;
  // until then a datagram is stamped only when read. Wait until it is on (however long the
  // deferred work takes on a loaded machine), so that every datagram below carries the stamp
  // of its arrival.
  ASSERT_TRUE(terraind::test::wait_for_arrival_stamping(std::chrono::seconds(20)));
  const auto capture = short_capture();
  LoopbackSender tx;
  std::vector<const terraind::test::CapturedDatagram*> sent;
  const std::int64_t before_ns = terraind::test::realtime_ns();
  terraind::test::PinToCurrentCpu pin;
  for (const auto& f : capture) {
    const std::uint16_t port = f.dst_port == 8308 ? src.position_port() : src.data_port();
    tx.send(port, f.payload.data(), f.payload.size());
    sent.push_back(&f);
  }
  // Loopback hands datagrams to the receiving sockets through per-CPU backlogs; when the
  // sender moved between CPUs, a later datagram can reach its socket before an earlier one
  // reaches the other socket. Once all are queued, the source must give them back in the
  // order of their kernel stamps (taken as they were sent). The pinned sender makes the
  // kernel deliver them in send order (one backlog), so a read that starts before the last
  // are queued still sees them in order; the pause makes the merge across the two sockets
  // the thing tested, and a generous timeout per read covers deferred delivery on a loaded
  // machine.
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  Datagram d;
  std::int64_t last_ns = 0;
  for (std::size_t i = 0; i < sent.size(); ++i) {
    ASSERT_EQ(src.next(d, 10'000 * kMs), ReadStatus::Ok) << i << ": " << src.error();
    const std::int64_t after_ns = terraind::test::realtime_ns();
    // Same order as sent across both ports (the source merges them by arrival stamp).
    ASSERT_EQ(d.size, sent[i]->payload.size()) << i;
    EXPECT_EQ(0, std::memcmp(d.bytes.data(), sent[i]->payload.data(), d.size)) << i;
    EXPECT_EQ(d.dst_port, sent[i]->dst_port == 8308 ? src.position_port() : src.data_port());
    EXPECT_EQ(d.src_ip, kLoopback);
    EXPECT_EQ(d.src_port, tx.port());
    EXPECT_EQ(d.dst_ip, kLoopback);
    // Stamped on arrival: after the first send, before we looked, never going backwards.
    EXPECT_GE(d.arrival_ns, before_ns);
    EXPECT_LE(d.arrival_ns, after_ns);
    EXPECT_GE(d.arrival_ns, last_ns);
    last_ns = d.arrival_ns;
  }
  EXPECT_EQ(src.next(d, 0), ReadStatus::Timeout);
  EXPECT_EQ(src.stats().datagrams, 100U);  // 91 data + 9 position packets
  EXPECT_EQ(src.udp_counters().kernel_stamped, 100U);
  EXPECT_EQ(src.udp_counters().kernel_drops, 0U);
  EXPECT_EQ(src.stats().filtered + src.stats().oversized, 0U);
}

TEST(UdpSource, MonotonicStampsWhenAskedFor) {
  auto c = loopback_config(false);
  c.monotonic_stamps = true;
  UdpSource src(c);
  LoopbackSender tx;
  const std::uint8_t b[8] = {};
  const auto mono = [] {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
  };
  const std::int64_t before = mono();
  tx.send(src.data_port(), b, sizeof b);
  Datagram d;
  ASSERT_EQ(src.next(d, 10'000 * kMs), ReadStatus::Ok);
  const std::int64_t after = mono();
  // On the monotonic clock: between the send and the return (1 ms slack for the offset
  // between the clocks being read a few hundred ns apart).
  EXPECT_GE(d.arrival_ns, before - kMs);
  EXPECT_LE(d.arrival_ns, after + kMs);
  EXPECT_EQ(src.udp_counters().kernel_stamped, 1U);
}

TEST(UdpSource, LoneDatagramWaitsForTheReorderHold) {
  // With both ports open, a head with no head on the other socket leaves only once its
  // arrival stamp is reorder_hold_ns old (an earlier datagram may still be on its way to the
  // other socket); an arrival there ends the hold, and the earlier stamp leaves first. With
  // one port there is no hold. A long hold keeps the test clear of scheduling noise.
  constexpr std::int64_t kHold = 500 * kMs;
  const auto mono = [] {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
  };
  ASSERT_TRUE(terraind::test::wait_for_arrival_stamping(std::chrono::seconds(20)));
  auto c = loopback_config(true);
  c.monotonic_stamps = true;
  c.reorder_hold_ns = kHold;
  UdpSource src(c);
  LoopbackSender tx;
  const std::uint8_t data[6] = {1, 1, 1, 1, 1, 1};
  const std::uint8_t position[4] = {2, 2, 2, 2};
  Datagram d;

  // A lone fresh datagram: not handed out by a call that may not wait, then only at the end
  // of the hold (1 ms slack for the clock offset of monotonic stamps).
  tx.send(src.data_port(), data, sizeof data);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(src.next(d, 0), ReadStatus::Timeout);
  EXPECT_EQ(src.stats().datagrams, 0U);
  ASSERT_EQ(src.next(d, 10'000 * kMs), ReadStatus::Ok);
  EXPECT_GE(mono(), d.arrival_ns + kHold - kMs);
  EXPECT_EQ(d.dst_port, src.data_port());

  // One that waited in the buffer longer than the hold leaves at once.
  tx.send(src.data_port(), data, sizeof data);
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  ASSERT_EQ(src.next(d, 0), ReadStatus::Ok);
  EXPECT_EQ(d.size, sizeof data);

  // A datagram on the other socket ends the hold: the earlier one leaves first, long before
  // its hold is over; the later one is then alone and waits for its own.
  tx.send(src.data_port(), data, sizeof data);
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  tx.send(src.position_port(), position, sizeof position);
  ASSERT_EQ(src.next(d, 10'000 * kMs), ReadStatus::Ok);
  EXPECT_LT(mono(), d.arrival_ns + kHold / 2);
  EXPECT_EQ(d.dst_port, src.data_port());
  const std::int64_t first_ns = d.arrival_ns;
  ASSERT_EQ(src.next(d, 10'000 * kMs), ReadStatus::Ok);
  EXPECT_EQ(d.dst_port, src.position_port());
  EXPECT_GT(d.arrival_ns, first_ns);
  EXPECT_GE(mono(), d.arrival_ns + kHold - kMs);

  // One port: no hold.
  auto one = loopback_config(false);
  one.monotonic_stamps = true;
  one.reorder_hold_ns = kHold;
  UdpSource single(one);
  tx.send(single.data_port(), data, sizeof data);
  ASSERT_EQ(single.next(d, 10'000 * kMs), ReadStatus::Ok);
  EXPECT_LT(mono(), d.arrival_ns + kHold / 2);

  c.reorder_hold_ns = -1;
  EXPECT_THROW(UdpSource{c}, std::runtime_error);
}

TEST(UdpSource, AcceptsOnlyTheConfiguredSensorAddress) {
  const auto capture = short_capture();
  const auto& pkt = capture.front().payload;
  LoopbackSender tx;
  {
    // The configured sensor is 127.0.0.1: everything comes through.
    auto c = loopback_config(false);
    c.source_address = "127.0.0.1";
    UdpSource src(c);
    for (int i = 0; i < 5; ++i) tx.send(src.data_port(), pkt.data(), pkt.size());
    Datagram d;
    for (int i = 0; i < 5; ++i) ASSERT_EQ(src.next(d, 10'000 * kMs), ReadStatus::Ok);
    EXPECT_EQ(src.stats().filtered, 0U);
  }
  {
    // The sensor is configured at its factory address; loopback datagrams are someone
    // else's and are counted as filtered, never handed out.
    auto c = loopback_config(false);
    c.source_address = "192.168.1.201";
    UdpSource src(c);
    for (int i = 0; i < 5; ++i) tx.send(src.data_port(), pkt.data(), pkt.size());
    // Read until all five were seen and filtered (delivery may lag on a loaded machine):
    // not one of them may come out.
    Datagram d;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (src.stats().filtered < 5 && std::chrono::steady_clock::now() < end) {
      ASSERT_EQ(src.next(d, 100 * kMs), ReadStatus::Timeout);
    }
    EXPECT_EQ(src.next(d, 100 * kMs), ReadStatus::Timeout);
    EXPECT_EQ(src.stats().filtered, 5U);
    EXPECT_EQ(src.stats().datagrams, 0U);
  }
  {
    auto c = loopback_config(false);
    c.source_address = "sensor.local";
    EXPECT_THROW(UdpSource{c}, std::runtime_error);
  }
}

TEST(UdpSource, CountsOversizedDatagrams) {
  UdpSource src(loopback_config(false));
  LoopbackSender tx;
  std::vector<std::uint8_t> buf(4000, 0xAB);
  tx.send(src.data_port(), buf.data(), terraind::hal::kMaxDatagramBytes);      // fits exactly
  tx.send(src.data_port(), buf.data(), terraind::hal::kMaxDatagramBytes + 1);  // one too many
  tx.send(src.data_port(), buf.data(), 4000);
  tx.send(src.data_port(), buf.data(), 1206);
  Datagram d;
  ASSERT_EQ(src.next(d, 10'000 * kMs), ReadStatus::Ok);
  EXPECT_EQ(d.size, terraind::hal::kMaxDatagramBytes);
  ASSERT_EQ(src.next(d, 10'000 * kMs), ReadStatus::Ok);
  EXPECT_EQ(d.size, 1206U);
  EXPECT_EQ(src.stats().oversized, 2U);
  EXPECT_EQ(src.stats().datagrams, 2U);
}

TEST(UdpSource, WaitsWithoutSpinningAndWakesOnArrival) {
  UdpSource src(loopback_config(true));
  Datagram d;
  // An empty wait sleeps in the kernel: the full timeout passes, little CPU is spent.
  const auto t0 = std::chrono::steady_clock::now();
  const std::int64_t cpu0 = thread_cpu_ns();
  EXPECT_EQ(src.next(d, 100 * kMs), ReadStatus::Timeout);
  const std::int64_t cpu_ns = thread_cpu_ns() - cpu0;
  const auto wall = std::chrono::steady_clock::now() - t0;
  EXPECT_GE(wall, std::chrono::milliseconds(100));
  EXPECT_LT(cpu_ns, 30 * kMs) << "the wait spins";
  // A datagram arriving during a long wait ends it (on the position port here).
  const std::uint16_t port = src.position_port();
  std::thread sender([port] {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    LoopbackSender tx;
    const std::uint8_t b[4] = {1, 2, 3, 4};
    tx.send(port, b, sizeof b);
  });
  const auto t1 = std::chrono::steady_clock::now();
  EXPECT_EQ(src.next(d, 10'000 * kMs), ReadStatus::Ok);
  EXPECT_LT(std::chrono::steady_clock::now() - t1, std::chrono::seconds(5));
  EXPECT_EQ(d.size, 4U);
  EXPECT_EQ(d.dst_port, port);
  sender.join();
}

TEST(UdpSource, LargeReceiveBufferHoldsABurst) {
  auto c = loopback_config(false);
  c.rcvbuf_bytes = 8 * 1024 * 1024;
  UdpSource src(c);
  // Linux reports twice the buffer it grants; without CAP_NET_ADMIN it caps the request
  // at net.core.rmem_max.
  const long expect = 2 * std::min<long>(c.rcvbuf_bytes, rmem_max());
  EXPECT_GE(src.granted_rcvbuf_bytes(), expect);
  // In the request's units: what the daemon's "receive buffer capped" warning compares.
  EXPECT_EQ(src.usable_rcvbuf_bytes(), src.granted_rcvbuf_bytes() / 2);
  EXPECT_GE(src.usable_rcvbuf_bytes(), std::min<long>(c.rcvbuf_bytes, rmem_max()));
  EXPECT_LT(src.usable_rcvbuf_bytes(), src.granted_rcvbuf_bytes());
  // A burst of sensor packets sent before any read is held whole. The kernel charges each
  // datagram its buffer's true size (about 2.3 KiB for 1206 bytes on loopback; 4.5 KiB is
  // assumed), so the burst is sized to the buffer granted: 1820 packets, about one second
  // of HDL-32E data, where net.core.rmem_max is 4 MiB.
  const auto burst = static_cast<int>(std::min<long>(2000, src.granted_rcvbuf_bytes() / 4608));
  const auto capture = short_capture();
  std::vector<const std::vector<std::uint8_t>*> data;
  for (const auto& f : capture) {
    if (f.dst_port == 2368) data.push_back(&f.payload);
  }
  LoopbackSender tx;
  for (int i = 0; i < burst; ++i) {
    const auto& p = *data[static_cast<std::size_t>(i) % data.size()];
    tx.send(src.data_port(), p.data(), p.size());
  }
  // Read until the whole burst is in or nothing came for 5 s, then make sure nothing more
  // is there.
  Datagram d;
  int got = 0;
  auto last = std::chrono::steady_clock::now();
  while (got < burst && std::chrono::steady_clock::now() - last < std::chrono::seconds(5)) {
    if (src.next(d, 100 * kMs) == ReadStatus::Ok) {
      ++got;
      last = std::chrono::steady_clock::now();
    }
  }
  EXPECT_EQ(src.next(d, 50 * kMs), ReadStatus::Timeout);
  EXPECT_GT(burst, 80);
  EXPECT_EQ(got, burst);
  EXPECT_EQ(src.udp_counters().kernel_drops, 0U);
}

TEST(UdpSource, CountsWhatTheKernelDropsWhenTheBufferIsFull) {
  auto c = loopback_config(false);
  c.rcvbuf_bytes = 16 * 1024;  // a few packets only
  UdpSource src(c);
  const auto capture = short_capture();
  const auto& pkt = capture.front().payload;
  LoopbackSender tx;
  for (int i = 0; i < 200; ++i) tx.send(src.data_port(), pkt.data(), pkt.size());
  Datagram d;
  std::uint64_t got = 0;
  while (src.next(d, 100 * kMs) == ReadStatus::Ok) ++got;
  // The kernel reports its running drop count with the next datagram it queues. Every
  // datagram sent is either read or counted dropped: read until the two add up (delivery may
  // lag on a loaded machine), at most 10 s, then make sure nothing more comes.
  tx.send(src.data_port(), pkt.data(), pkt.size());
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (got + src.udp_counters().kernel_drops < 201U && std::chrono::steady_clock::now() < end) {
    if (src.next(d, 100 * kMs) == ReadStatus::Ok) ++got;
  }
  EXPECT_EQ(src.next(d, 50 * kMs), ReadStatus::Timeout);
  EXPECT_LT(got, 200U);
  EXPECT_EQ(got + src.udp_counters().kernel_drops, 201U);
}

TEST(UdpSource, StartUpErrorsNameTheSocket) {
  UdpSource first(loopback_config(false));
  auto c = loopback_config(false);
  c.data_port = first.data_port();
  try {
    UdpSource second(c);
    FAIL() << "bound a port twice";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(first.data_port())), std::string::npos)
        << e.what();
  }
  c = loopback_config(false);
  c.bind_address = "127.0.0.256";
  EXPECT_THROW(UdpSource{c}, std::runtime_error);
}
