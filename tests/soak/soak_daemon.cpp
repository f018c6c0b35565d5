// Soak: `terraind run` on config/examples/loopback.yaml, fed the real HDL-32E capture over UDP
// on 127.0.0.1 in a loop for TERRAIND_SOAK_SECONDS (default 600), the status endpoint polled as
// a monitor would. Every few seconds the daemon's resident memory, thread count and open
// descriptors are read from /proc; after a warm-up they must stay where they were, the
// counters must add up, commands and watchdog pings must keep coming, and SIGTERM must end it
// cleanly. Built and registered only with -DTERRAIND_SOAK=ON (ctest label `soak`).
//
// Each pass of the capture starts its Velodyne timestamps over, 1.7 s back: the seam is what
// a sensor's top-of-the-hour wrap looks like to the pipeline, once per pass.
#include <gtest/gtest.h>

#include <atomic>
#include <climits>
#include <cstdlib>
#include <fstream>

#include "daemon_test_util.hpp"

using namespace std::chrono_literals;
namespace t = terraind::test;

namespace {

struct Sample {
  double at_s = 0;
  long rss_kib = 0;
  long threads = 0;
  long fds = 0;
  double scans = 0;
  double commands = 0;
};

/// A field of /proc/PID/status ("VmRSS", "Threads"), -1 when missing.
long proc_status(pid_t pid, const std::string& key) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key + ":", 0) == 0) return std::strtol(line.c_str() + key.size() + 1, nullptr, 10);
  }
  return -1;
}

double soak_seconds() {
  const char* s = std::getenv("TERRAIND_SOAK_SECONDS");
  const double v = s != nullptr ? std::strtod(s, nullptr) : 600.0;
  return v > 0 ? v : 600.0;
}

}  // namespace

TEST(DaemonSoak, LoopedCaptureHoldsMemoryThreadsAndDescriptorsSteady) {
  const double duration_s = soak_seconds();
  const double warmup_s = std::max(30.0, 0.1 * duration_s);
  const t::TempDir tmp("soak");
  const auto& dir = tmp.path();
  // WATCHDOG_USEC 2 s: the daemon checks (and pings, while scans complete) every second.
  t::LoopbackDaemon ld(dir, {}, {"WATCHDOG_USEC=2000000"});
  t::Child& d = ld.child;
  t::NotifySocket& notify = ld.notify;
  const std::uint16_t lidar_port = ld.lidar_port, status_port = ld.status_port;
  ASSERT_TRUE(notify.wait_for("READY=1", 20s)) << "no READY=1; see " << (dir / "terraind.log");

  // The sender: the capture at its own speed, pass after pass, until the time is up.
  std::atomic<bool> sending{true};
  std::atomic<std::size_t> sent{0}, passes{0};
  std::thread sender([&] {
    const auto pcap = t::data("velodyne/pcap/hdl32e-monterey.pcap");
    while (sending.load()) {
      sent += t::send_capture(pcap, lidar_port, 1.0);
      ++passes;
    }
  });

  // The watchdog pings, counted with the largest gap between two of them.
  std::atomic<bool> listening{true};
  std::atomic<std::size_t> pings{0};
  std::atomic<std::int64_t> max_gap_ms{0};
  std::thread listener([&] {
    auto last = std::chrono::steady_clock::now();
    bool first = true;
    while (listening.load()) {
      if (notify.receive(200ms).find("WATCHDOG=1") == std::string::npos) continue;
      const auto now = std::chrono::steady_clock::now();
      if (!first) {
        const auto gap = std::chrono::duration_cast<std::chrono::milliseconds>(now - last).count();
        if (gap > max_gap_ms.load()) max_gap_ms = gap;
      }
      first = false;
      last = now;
      ++pings;
    }
  });

  std::vector<Sample> samples;
  const auto t0 = std::chrono::steady_clock::now();
  const auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  std::map<std::string, double> m;
  bool alive = true;
  while (elapsed() < duration_s) {
    std::this_thread::sleep_for(5s);
    if (!d.running()) {
      alive = false;
      break;
    }
    // /proc first: the status endpoint's connection for the GET below is not counted.
    Sample s{elapsed(), proc_status(d.pid(), "VmRSS"), proc_status(d.pid(), "Threads"),
             t::open_fds(d.pid())};
    m = t::parse_metrics(t::http_get(status_port, "/metrics"));
    s.scans = m["terraind_scans_total"];
    s.commands = m["terraind_commands_total"];
    samples.push_back(s);
  }
  sending = false;
  sender.join();
  ASSERT_TRUE(alive) << "the daemon died during the soak; see " << (dir / "terraind.log");

  // Let the last datagrams drain, then the counters must add up exactly.
  const auto settled = t::settled_metrics(status_port, 1, 20s);
  ASSERT_TRUE(settled.has_value()) << "counters never settled";
  m = *settled;
  const double rx = m["terraind_packets_received_total"], dropped = t::packets_dropped(m);
  listening = false;
  listener.join();

  // The series, for the record (ctest --output-on-failure / -V shows it).
  std::printf("soak %.0f s, %zu passes, %zu datagrams sent\n", duration_s, passes.load(), sent.load());
  std::printf("  t_s    rss_kib threads fds   scans  commands\n");
  for (const Sample& s : samples) {
    std::printf("  %-6.0f %-7ld %-7ld %-5ld %-6.0f %.0f\n", s.at_s, s.rss_kib, s.threads, s.fds,
                s.scans, s.commands);
  }
  const double scans = m["terraind_scans_total"], scans_dropped = m["terraind_scans_dropped_total"];
  const double misses = m["terraind_deadline_misses_total{stage=\"end_to_end\"}"];
  std::printf("  scans %.0f, dropped whole %.0f, end-to-end deadline misses %.0f, e2e p99 %.1f ms, "
              "watchdog pings %zu (largest gap %lld ms)\n",
              scans, scans_dropped, misses,
              1e3 * m["terraind_stage_seconds{stage=\"end_to_end\",quantile=\"0.99\"}"], pings.load(),
              static_cast<long long>(max_gap_ms.load()));

  ASSERT_GE(samples.size(), 4U);
  // Steady state: after the warm-up nothing grows. Memory is allowed the jitter of the
  // allocator's arenas (the status endpoint's replies are built on the heap); a leak of one
  // allocation per scan would pass it within minutes.
  // Descriptors: sd_notify() opens a socket for each message (the watchdog's ping every
  // second), so a sample may catch one open for a moment (seen once in 120 samples). A leak
  // keeps rising: no sample may pass the warm-up's fewest by more than 2, and the last samples
  // must come back to it.
  long rss_warm = -1, threads_warm = -1, fds_warm = -1;
  for (const Sample& s : samples) {
    if (s.at_s > warmup_s && rss_warm >= 0) break;
    // the warm-up's samples (or, without any, the first one after it) set the base
    rss_warm = std::max(rss_warm, s.rss_kib);
    threads_warm = s.threads;
    fds_warm = fds_warm < 0 ? s.fds : std::min(fds_warm, s.fds);
  }
  long fds_last = LONG_MAX;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const Sample& s = samples[i];
    if (i + 3 >= samples.size()) fds_last = std::min(fds_last, s.fds);
    if (s.at_s <= warmup_s) continue;
    EXPECT_LE(s.rss_kib, rss_warm + 4096) << "resident memory grew at " << s.at_s << " s";
    EXPECT_EQ(s.threads, threads_warm) << "thread count changed at " << s.at_s << " s";
    EXPECT_LE(s.fds, fds_warm + 2) << "open descriptors rose at " << s.at_s << " s";
  }
  EXPECT_EQ(fds_last, fds_warm) << "descriptors opened during the soak stayed open";
  // Work kept being done all along: every interval of 5 s completed scans and commands.
  for (std::size_t i = 1; i < samples.size(); ++i) {
    EXPECT_GT(samples[i].scans, samples[i - 1].scans) << "no scan completed before " << samples[i].at_s << " s";
    EXPECT_GT(samples[i].commands, samples[i - 1].commands) << "no command before " << samples[i].at_s << " s";
  }
  // Nothing lost silently: every received datagram decoded or dropped with a reason, and
  // (17 full revolutions in a pass) every revolution either processed or dropped whole.
  EXPECT_EQ(rx, m["terraind_packets_decoded_total"] + dropped);
  EXPECT_LE(rx, static_cast<double>(sent.load()));
  EXPECT_GE(scans + scans_dropped, 0.9 * 17.0 * static_cast<double>(passes.load()));
  EXPECT_GE(scans, 0.8 * 17.0 * static_cast<double>(passes.load()));
  EXPECT_LE(misses, 0.01 * scans) << "more than 1 % of the scans missed the 67 ms deadline";
  EXPECT_GE(m["terraind_commands_total"], scans);
  // The watchdog saw the pipeline alive throughout: a ping about every second, never a gap
  // that would have let systemd's 2 s WatchdogSec run out.
  EXPECT_GE(static_cast<double>(pings.load()), 0.8 * duration_s);
  EXPECT_LT(max_gap_ms.load(), 2000);

  d.terminate();
  EXPECT_EQ(d.wait(15s), 0) << "see " << (dir / "terraind.log");
}
