// `terraind run` gives the terrain sampler's worker threads the perception thread's real-time
// settings (threads.perception_priority, threads.perception_cpus): the workers are started
// with the stages on the main thread, and a classify must not wait for a worker that runs
// below the perception thread or on another CPU set. Checked in /proc on the running daemon
// (loopback configuration, production sampler on 2 threads: one worker).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "daemon_test_util.hpp"

using namespace std::chrono_literals;
namespace t = terraind::test;

namespace {

std::string first_line(const std::filesystem::path& f) {
  std::ifstream in(f);
  std::string s;
  std::getline(in, s);
  return s;
}

// Thread name -> Cpus_allowed_list of each thread of process `pid` (the last one of a name).
std::multimap<std::string, std::string> thread_cpus(pid_t pid) {
  std::multimap<std::string, std::string> out;
  for (const auto& task : std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task")) {
    std::ifstream status(task.path() / "status");
    std::string line, cpus;
    while (std::getline(status, line)) {
      if (line.rfind("Cpus_allowed_list:", 0) == 0) cpus = line.substr(line.find_first_not_of(" \t", 18));
    }
    out.emplace(first_line(task.path() / "comm"), cpus);
  }
  return out;
}

}  // namespace

TEST(DaemonThreads, SamplerWorkersTakeThePerceptionThreadsCpuSet) {
  const t::TempDir tmp("threads");
  const auto& dir = tmp.path();
  const auto model = t::model_file(dir);
  t::NotifySocket notify(dir / "notify.sock");
  const std::string all_cpus = first_line("/sys/devices/system/cpu/online");
  t::Child d({TERRAIND_BINARY, "run", "--config",
              (t::source_dir() / "config/examples/loopback.yaml").string(), "--set",
              "lidar.port=" + std::to_string(t::free_port(SOCK_DGRAM)), "--set",
              "status.address=", "--set", "can.log_path=" + (dir / "commands.log").string(),
              "--set", "model.path=" + model.string(), "--set", "mrf.sampler=production",
              "--set", "mrf.threads=2", "--set", "threads.perception_cpus=[0]"},
             {notify.env()}, dir / "terraind.log");
  ASSERT_TRUE(notify.wait_for("READY=1", 20s)) << "no READY=1; see " << (dir / "terraind.log");
  const auto threads = thread_cpus(d.pid());
  ASSERT_EQ(threads.count("terraind-perc"), 1U);
  EXPECT_EQ(threads.find("terraind-perc")->second, "0");
  ASSERT_EQ(threads.count("terraind-mrf"), 1U) << "one sampler worker for mrf.threads 2";
  EXPECT_EQ(threads.find("terraind-mrf")->second, "0");
  // The egomotion thread (egomotion.source icp in the example configuration) likewise.
  ASSERT_EQ(threads.count("terraind-ego"), 1U);
  EXPECT_EQ(threads.find("terraind-ego")->second, "0");
  // The rx thread has no CPU set of its own here: it keeps every CPU.
  ASSERT_EQ(threads.count("terraind-rx"), 1U);
  EXPECT_EQ(threads.find("terraind-rx")->second, all_cpus);
  EXPECT_EQ(d.stop(SIGTERM), 0);
  // One CPU for two sampler threads: said at start-up.
  EXPECT_NE(t::slurp(dir / "terraind.log").find("threads.perception_cpus names 1 CPU(s) for mrf.threads 2"),
            std::string::npos);
}
