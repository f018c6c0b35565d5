// systemd notification through a fake NOTIFY_SOCKET: READY=1 once running, WATCHDOG=1 while
// scans keep completing and none once they stop, STOPPING=1 on SIGTERM, exit 0. Also: a bad
// configuration fails before READY=1, naming the key.
#include <gtest/gtest.h>

#include "daemon_test_util.hpp"

using namespace std::chrono_literals;
namespace t = terraind::test;

namespace {
std::vector<std::string> run_args(std::uint16_t lidar_port, std::uint16_t status_port,
                                  const std::filesystem::path& dir) {
  return {TERRAIND_BINARY, "run", "--config",
          (t::source_dir() / "config/examples/loopback.yaml").string(),
          "--set", "lidar.port=" + std::to_string(lidar_port),
          "--set", "status.address=127.0.0.1:" + std::to_string(status_port),
          "--set", "status.grid_publish_address=",
          "--set", "can.log_path=" + (dir / "commands.log").string(),
          // Decode, assembly and commands only: keeps the test light; scans still complete.
          "--set", "model.path="};
}
}  // namespace

TEST(DaemonNotify, ReadyWatchdogWhileScansCompleteStoppingOnSigterm) {
  const t::TempDir dir("notify");
  t::NotifySocket notify(dir / "notify.sock");
  const std::uint16_t lidar_port = t::free_port(SOCK_DGRAM);
  const std::uint16_t status_port = t::free_port(SOCK_STREAM);
  // WATCHDOG_USEC = 400 ms: the daemon checks (and pings) every 200 ms.
  t::Child d(run_args(lidar_port, status_port, dir.path()),
             {notify.env(), "WATCHDOG_USEC=400000"}, dir / "terraind.log");
  ASSERT_TRUE(notify.wait_for("READY=1", 20s)) << "see " << (dir / "terraind.log");
  const auto started = std::chrono::steady_clock::now();

  // No scans yet: no watchdog ping even though the watchdog is enabled.
  EXPECT_FALSE(notify.wait_for("WATCHDOG=1", 700ms));

  // Scans complete (the capture at its own speed, about 1.5 s): pings come.
  std::thread sender([&] {
    (void)t::send_capture(t::data("velodyne/pcap/hdl32e-monterey.pcap"), lidar_port, 1.0);
  });
  const bool pinged = notify.wait_for("WATCHDOG=1", 10s);
  sender.join();
  EXPECT_TRUE(pinged);
  // Scans stopped. Wait until the daemon has taken in and accounted for every datagram and its
  // scan count stays put (on a loaded machine it may still be busy when the sender is done):
  // a condition, at most 20 s.
  double scans = -1;
  int steady = 0;
  const auto settle_end = std::chrono::steady_clock::now() + 20s;
  while (steady < 3) {
    ASSERT_LT(std::chrono::steady_clock::now(), settle_end) << "scan count never settled";
    auto m = t::parse_metrics(t::http_get(status_port, "/metrics"));
    const double rx = m["terraind_packets_received_total"];
    const bool drained = rx > 0 && rx == m["terraind_packets_decoded_total"] + t::packets_dropped(m) &&
                         m["terraind_ring_fill_ratio{ring=\"packets\"}"] == 0.0;
    steady = drained && m["terraind_scans_total"] == scans ? steady + 1 : 0;
    scans = m["terraind_scans_total"];
    std::this_thread::sleep_for(200ms);
  }
  // What the daemon sent while scans completed is queued on the socket: read it all. Then at
  // most one more ping (for the last scans, if the check had not seen them yet), and none
  // after: quiet for 1200 ms (six checks) within 5 s.
  while (!notify.receive(0ms).empty()) {
  }
  int late_pings = 0;
  bool quiet = false;
  const auto quiet_end = std::chrono::steady_clock::now() + 5s;
  while (!quiet && std::chrono::steady_clock::now() < quiet_end) {
    if (notify.wait_for("WATCHDOG=1", 1200ms)) {
      ++late_pings;
    } else {
      quiet = true;
    }
  }
  EXPECT_TRUE(quiet) << "watchdog pings went on after the scans stopped";
  EXPECT_LE(late_pings, 1);

  d.terminate();
  EXPECT_TRUE(notify.wait_for("STOPPING=1", 10s));
  EXPECT_EQ(d.wait(15s), 0);
  const auto ran = std::chrono::steady_clock::now() - started;
  // Between scans the vehicle still gets a DriveCommand every command period (the scan period,
  // 100 ms at 600 rpm), never more often: about 10 per second plus one per scan.
  const std::string log = t::slurp(dir / "commands.log");
  std::size_t drive = 0;
  for (std::size_t p = log.find(" 100#"); p != std::string::npos; p = log.find(" 100#", p + 1)) ++drive;
  const double seconds = std::chrono::duration<double>(ran).count();
  EXPECT_GE(static_cast<double>(drive), seconds * 10.0 * 0.5) << drive << " in " << seconds << " s";
  EXPECT_LE(static_cast<double>(drive), seconds * 10.0 + 19 + 5) << drive << " in " << seconds << " s";
}

TEST(DaemonNotify, BadConfigurationFailsBeforeReadyNamingTheKey) {
  const t::TempDir dir("notify-bad");
  t::NotifySocket notify(dir / "notify.sock");
  auto args = run_args(t::free_port(SOCK_DGRAM), t::free_port(SOCK_STREAM), dir.path());
  args.insert(args.end(), {"--set", "pipeline.deadline_ms=5000"});
  t::Child d(args, {notify.env()}, dir / "terraind.log");
  EXPECT_EQ(d.wait(20s), 1);
  EXPECT_FALSE(notify.wait_for("READY=1", 100ms));
  const std::string log = t::slurp(dir / "terraind.log");
  EXPECT_NE(log.find("pipeline.deadline_ms"), std::string::npos) << log;
}

TEST(DaemonNotify, PortInUseFailsBeforeReady) {
  const t::TempDir dir("notify-port");
  t::NotifySocket notify(dir / "notify.sock");
  // Hold the status port so the daemon cannot listen on it.
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(::listen(fd, 1), 0);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  t::Child d(run_args(t::free_port(SOCK_DGRAM), ntohs(a.sin_port), dir.path()), {notify.env()},
             dir / "terraind.log");
  EXPECT_EQ(d.wait(20s), 1);
  ::close(fd);
  EXPECT_FALSE(notify.wait_for("READY=1", 100ms));
  const std::string log = t::slurp(dir / "terraind.log");
  EXPECT_NE(log.find("status.address"), std::string::npos) << log;
}
