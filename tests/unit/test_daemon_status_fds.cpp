// The status endpoint when the daemon's descriptors run out: a connection it cannot accept
// (EMFILE) is counted and tried again, so /metrics comes back once descriptors are free again
// instead of going dark until a restart. The daemon's descriptor limit is lowered from outside
// with prlimit(2), as a leak elsewhere in the process or a lower limit would leave it.
#include <gtest/gtest.h>

#include <sys/resource.h>

#include "daemon_test_util.hpp"

using namespace std::chrono_literals;
namespace t = terraind::test;

TEST(DaemonStatus, AcceptFailingForWantOfDescriptorsIsRetriedAndTheEndpointComesBack) {
  const t::TempDir dir("status-fds");
  t::NotifySocket notify(dir / "notify.sock");
  const std::uint16_t lidar_port = t::free_port(SOCK_DGRAM);
  const std::uint16_t status_port = t::free_port(SOCK_STREAM);
  t::Child d({TERRAIND_BINARY, "run", "--config", (t::source_dir() / "config/examples/loopback.yaml").string(),
              "--set", "lidar.port=" + std::to_string(lidar_port), "--set",
              "status.address=127.0.0.1:" + std::to_string(status_port), "--set", "status.grid_publish_address=",
              "--set", "can.log_path=" + (dir / "commands.log").string(), "--set", "model.path="},
             {notify.env()}, dir / "terraind.log");
  ASSERT_TRUE(notify.wait_for("READY=1", 20s)) << "see " << (dir / "terraind.log");
  int code = 0;
  (void)t::http_get(status_port, "/metrics", &code);
  ASSERT_EQ(code, 200);

  // No descriptor beyond 0-2 can be opened in the daemon now: accept(2) fails with EMFILE.
  // Only the soft limit: raising it again needs no privilege.
  rlimit old{};
  ASSERT_EQ(::prlimit(d.pid(), RLIMIT_NOFILE, nullptr, &old), 0) << std::strerror(errno);
  const rlimit tight{3, old.rlim_max};
  ASSERT_EQ(::prlimit(d.pid(), RLIMIT_NOFILE, &tight, nullptr), 0) << std::strerror(errno);
  code = 0;
  const std::string none = t::http_get(status_port, "/metrics", &code);  // waits 5 s for a reply
  EXPECT_EQ(code, 0) << "answered without a descriptor to answer on";
  EXPECT_TRUE(none.empty());

  // Descriptors again: within the retry period the endpoint answers, and says what happened.
  ASSERT_EQ(::prlimit(d.pid(), RLIMIT_NOFILE, &old, nullptr), 0) << std::strerror(errno);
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
