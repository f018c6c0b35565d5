// The daemon when its descriptor limit runs out, lowered from outside with prlimit(2) as a leak
// elsewhere in the process or a lower limit would leave it. Real failures of real system calls:
// - the status endpoint: a connection it cannot accept (EMFILE) is counted and tried again, so
//   /metrics comes back once descriptors are free again instead of going dark until a restart;
// - the rx thread: ppoll(2) fails (EINVAL: more descriptors than RLIMIT_NOFILE) at once on
//   every call; the thread counts it and pauses instead of spinning on its core, and receives
//   again once the limit is back.
// And clients of the status endpoint that hold connections open without a request.
#include <gtest/gtest.h>

#include <sys/resource.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "daemon_test_util.hpp"

using namespace std::chrono_literals;
namespace t = terraind::test;

namespace {

/// The loopback daemon with decoding and commands only (no model, no grid datagrams).
struct LightDaemon : t::LoopbackDaemon {
  explicit LightDaemon(const std::filesystem::path& dir)
      : t::LoopbackDaemon(dir, {"status.grid_publish_address=", "model.path="}) {}
};

/// Sets the soft RLIMIT_NOFILE of `pid` (raising it again needs no privilege); the old limits.
rlimit set_soft_nofile(pid_t pid, rlim_t soft) {
  rlimit old{};
  EXPECT_EQ(::prlimit(pid, RLIMIT_NOFILE, nullptr, &old), 0) << std::strerror(errno);
  const rlimit next{soft, old.rlim_max};
  EXPECT_EQ(::prlimit(pid, RLIMIT_NOFILE, &next, nullptr), 0) << std::strerror(errno);
  return old;
}

/// CPU time (user + system, seconds) of the thread of `pid` named `name`; -1 if none is.
double thread_cpu_s(pid_t pid, const std::string& name) {
  const std::string task = "/proc/" + std::to_string(pid) + "/task";
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(task, ec)) {
    std::string comm;
    std::getline(std::ifstream(e.path() / "comm"), comm);
    if (comm != name) continue;
    std::string stat;
    std::getline(std::ifstream(e.path() / "stat"), stat);
    // Fields after the parenthesised name: state is field 3, utime 14, stime 15.
    std::istringstream in(stat.substr(stat.rfind(')') + 2));
    std::string f;
    double utime = 0, stime = 0;
    for (int i = 3; i <= 15 && in >> f; ++i) {
      if (i == 14) utime = std::stod(f);
      if (i == 15) stime = std::stod(f);
    }
    return (utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
  }
  return -1.0;
}

}  // namespace

TEST(DaemonStatus, AcceptFailingForWantOfDescriptorsIsRetriedAndTheEndpointComesBack) {
  const t::TempDir dir("status-fds");
  LightDaemon ld(dir.path());
  t::Child& d = ld.child;
  const std::uint16_t status_port = ld.status_port;
  ASSERT_TRUE(ld.notify.wait_for("READY=1", 20s)) << "see " << (dir / "terraind.log");
  int code = 0;
  (void)t::http_get(status_port, "/metrics", &code);
  ASSERT_EQ(code, 200);

  // No descriptor beyond 0-2 can be opened in the daemon now: accept(2) fails with EMFILE.
  const rlimit old = set_soft_nofile(d.pid(), 3);
  code = 0;
  const std::string none = t::http_get(status_port, "/metrics", &code);  // waits 5 s for a reply
  EXPECT_EQ(code, 0) << "answered without a descriptor to answer on";
  EXPECT_TRUE(none.empty());

  // Descriptors again: within the retry period the endpoint answers, and says what happened.
  (void)set_soft_nofile(d.pid(), old.rlim_cur);
  std::map<std::string, double> m;
  const auto end = std::chrono::steady_clock::now() + 5s;
  for (code = 0; code != 200 && std::chrono::steady_clock::now() < end;) {
    m = t::parse_metrics(t::http_get(status_port, "/metrics", &code));
    if (code != 200) std::this_thread::sleep_for(100ms);
  }
  ASSERT_EQ(code, 200) << "the status endpoint stayed dark after descriptors were free again";
  // One failure every 100 ms for the 5 s the first connection waited.
  EXPECT_GE(m["terraind_status_accept_errors_total"], 10.0);
  const std::string json = t::http_get(status_port, "/metrics.json");
  EXPECT_NE(json.find("\"status_accept_errors\": "), std::string::npos);

  d.terminate();
  EXPECT_EQ(d.wait(15s), 0) << t::slurp(dir / "terraind.log");
  const std::string log = t::slurp(dir / "terraind.log");
  EXPECT_NE(log.find("status endpoint: accept failed"), std::string::npos) << log;
}

namespace {

/// A TCP connection to 127.0.0.1:port that sends nothing.
int idle_client(std::uint16_t port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0) << std::strerror(errno);
  return fd;
}

/// Seconds until the peer closes `fd` (recv returns 0 or an error), or -1 after `limit_s`.
double seconds_until_closed(int fd, double limit_s) {
  const auto t0 = std::chrono::steady_clock::now();
  pollfd p{fd, POLLIN, 0};
  const int r = ::poll(&p, 1, static_cast<int>(limit_s * 1000));
  if (r <= 0) return -1.0;
  char c = 0;
  if (::recv(fd, &c, 1, MSG_DONTWAIT) > 0) return -1.0;  // it sent something: not closed
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Established TCP connections whose local end is `port` (the daemon's side of the status
/// clients), from /proc/net/tcp: "sl local_address rem_address st ...", addresses in hex.
int server_side_connections(std::uint16_t port) {
  std::ifstream in("/proc/net/tcp");
  std::string line;
  std::getline(in, line);  // header
  int n = 0;
  while (std::getline(in, line)) {
    std::istringstream f(line);
    std::string sl, local, remote, st;
    f >> sl >> local >> remote >> st;
    const auto colon = local.find(':');
    if (colon == std::string::npos) continue;
    if (std::stoul(local.substr(colon + 1), nullptr, 16) == port && st == "01") ++n;
  }
  return n;
}

}  // namespace

// Clients that connect and send nothing hold a descriptor each: they are closed after
// status.client_timeout_s, and beyond status.max_clients a new one is closed at once, so no
// number of them exhausts the daemon's descriptors or keeps the endpoint dark.
TEST(DaemonStatus, IdleClientsAreClosedAndTheirNumberIsBounded) {
  const t::TempDir dir("status-idle");
  t::LoopbackDaemon ld(dir.path(), {"status.grid_publish_address=", "model.path=", "status.client_timeout_s=1",
                                    "status.max_clients=4"});
  ASSERT_TRUE(ld.notify.wait_for("READY=1", 20s)) << "see " << (dir / "terraind.log");
  int code = 0;
  (void)t::http_get(ld.status_port, "/metrics", &code);
  ASSERT_EQ(code, 200);
  std::vector<int> idle;
  for (int i = 0; i < 4; ++i) idle.push_back(idle_client(ld.status_port));
  std::this_thread::sleep_for(200ms);  // accepted, each waiting for its request
  EXPECT_EQ(server_side_connections(ld.status_port), 4);
  // A fifth and a sixth: turned away at once.
  for (int i = 0; i < 2; ++i) {
    const int extra = idle_client(ld.status_port);
    const double closed = seconds_until_closed(extra, 0.8);
    EXPECT_GE(closed, 0.0) << "connection beyond status.max_clients not closed";
    ::close(extra);
  }
  // The four: closed by the daemon after about the timeout, not before.
  const auto t0 = std::chrono::steady_clock::now();
  for (const int fd : idle) {
    EXPECT_GE(seconds_until_closed(fd, 5.0), 0.0) << "an idle client was never closed";
    ::close(fd);
  }
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GT(waited, 0.3);  // of the 1 s timeout, 0.2 + about 0.8 s had passed at t0 at most
  EXPECT_EQ(server_side_connections(ld.status_port), 0);  // closed by the daemon, none left
  const auto m = t::parse_metrics(t::http_get(ld.status_port, "/metrics", &code));
  ASSERT_EQ(code, 200);
  EXPECT_EQ(m.at("terraind_status_clients_refused_total"), 2.0);
  ld.child.terminate();
  EXPECT_EQ(ld.child.wait(15s), 0) << t::slurp(dir / "terraind.log");
  EXPECT_NE(t::slurp(dir / "terraind.log").find("one refused"), std::string::npos);
}

TEST(DaemonRx, AFailingLidarSocketIsCountedAndPausedOnNotSpunOn) {
  const t::TempDir dir("rx-fds");
  LightDaemon ld(dir.path());
  t::Child& d = ld.child;
  ASSERT_TRUE(ld.notify.wait_for("READY=1", 20s)) << "see " << (dir / "terraind.log");
  ASSERT_GE(thread_cpu_s(d.pid(), "terraind-rx"), 0.0) << "no thread named terraind-rx";

  // Soft limit 0: the rx thread's ppoll on its one socket fails with EINVAL, every call.
  const rlimit old = set_soft_nofile(d.pid(), 0);
  std::this_thread::sleep_for(200ms);
  const double cpu0 = thread_cpu_s(d.pid(), "terraind-rx");
  std::this_thread::sleep_for(1500ms);
  const double cpu = thread_cpu_s(d.pid(), "terraind-rx") - cpu0;
  (void)set_soft_nofile(d.pid(), old.rlim_cur);
  // Spinning, it would take the 1.5 s of a core; pausing 10 ms after each failure, a sliver.
  EXPECT_LT(cpu, 0.3) << "the rx thread spun on its failing socket";

  // The limit back: the capture is received and decoded again, and the failures were counted.
  const std::size_t sent = t::send_capture(t::data("velodyne/pcap/hdl32e-monterey.pcap"), ld.lidar_port, 4.0);
  ASSERT_EQ(sent, 2702U);
  const auto m = t::settled_metrics(ld.status_port, 2000, 20s);
  ASSERT_TRUE(m.has_value()) << "the lidar socket was not read again";
  auto metrics = *m;
  EXPECT_GE(metrics["terraind_socket_errors_total"], 50.0);  // about one per 10 ms for 1.7 s
  EXPECT_LE(metrics["terraind_socket_errors_total"], 400.0);
  EXPECT_GE(metrics["terraind_packets_decoded_total"], 2000.0);

  d.terminate();
  EXPECT_EQ(d.wait(15s), 0) << t::slurp(dir / "terraind.log");
  const std::string log = t::slurp(dir / "terraind.log");
  EXPECT_NE(log.find("lidar socket: udp source: ppoll"), std::string::npos) << log;
}
