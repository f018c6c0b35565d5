// The perception thread's backlog rule (pipeline.max_backlog_scans): a revolution completed
// while more than that many scans of packets wait is skipped whole, and since no command goes
// out for it, it counts as an end-to-end deadline miss and extends the run of misses.
// The real HDL-32E capture through the real stages, as `terraind run` wires them.
#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "daemon_test_util.hpp"
#include "terraind/config/config.hpp"
#include "terraind/daemon/perception.hpp"
#include "terraind/daemon/stage_factory.hpp"
#include "terraind/hal/pcap_source.hpp"

namespace t = terraind::test;
using namespace terraind;

TEST(PerceptionBacklog, ASkippedScanIsADeadlineMissAndNoCommand) {
  const t::TempDir tmp("backlog");
  const config::Config cfg = config::load_file(
      t::source_dir() / "config/examples/hdl32e.yaml",
      {"model.path=" + (t::source_dir() / "config/models/hdl64e-semantickitti-geometry.yaml").string()});
  std::vector<hal::Datagram> packets;
  {
    hal::PcapSource src({.file = t::data("velodyne/pcap/hdl32e-monterey.pcap"), .dst_port = 2368});
    hal::Datagram d;
    while (src.next(d, 0) == hal::ReadStatus::Ok) packets.push_back(d);
  }
  ASSERT_EQ(packets.size(), 2702U);
  daemon::StageOptions so;
  so.replay = true;
  so.command_log = tmp.path() / "commands.log";
  PipelineMetrics m;
  RtLog log(1024, LogLevel::Info);
  auto perception_ptr = std::make_unique<daemon::Perception>(cfg, daemon::make_stages(cfg, so), m, log);
  daemon::Perception& perception = *perception_ptr;
  // The first half with nothing waiting; the second as if ten scans of packets were queued
  // behind each one.
  const std::size_t half = packets.size() / 2;
  std::uint64_t done = 0, misses_before = 0;
  for (std::size_t i = 0; i < packets.size(); ++i) {
    if (i == half) {
      done = m.scans_total.get();
      misses_before = m.stage(Stage::EndToEnd).misses.get();  // a slow scan of a busy machine
      ASSERT_EQ(m.scans_dropped.get(), 0U);
    }
    perception.on_packet(packets[i], monotonic_ns(), i < half ? 0 : 10 * 200);
    while (log.front() != nullptr) log.pop();
  }
  const std::uint64_t dropped = m.scans_dropped.get();
  EXPECT_GE(done, 6U);
  EXPECT_GE(dropped, 6U);
  EXPECT_EQ(m.scans_total.get(), done);       // from the second half on, every scan skipped
  EXPECT_EQ(m.commands_total.get(), done);    // one command per scan processed, none for those
  EXPECT_EQ(m.stage(Stage::EndToEnd).misses.get(), misses_before + dropped);
  EXPECT_EQ(m.stage(Stage::EndToEnd).wall.count(), done);  // no time sample for a skipped scan
  EXPECT_GE(m.miss_run_current.get(), dropped);            // skipped one after the other
  EXPECT_GE(m.miss_run_longest.get(), dropped);
  // ... and so does the safety monitor, which stops the vehicle on more than
  // safety.max_consecutive_misses in a row: the next Status frame (sent from the command timer,
  // no scan having come) counts every skipped scan and gives the deadline reason.
  (void)perception.idle(monotonic_ns() + 1'000'000'000);
  perception_ptr.reset();  // closes the log
  const std::string commands = t::slurp(tmp.path() / "commands.log");
  const auto at = commands.rfind(" can0 101#");
  ASSERT_NE(at, std::string::npos) << commands;
  const std::string data = commands.substr(at + 10, 16);
  const auto reasons = std::stoul(data.substr(4, 2), nullptr, 16);
  const auto misses = std::stoul(data.substr(6, 2), nullptr, 16);
  // (at least the skipped ones: on a slow machine, or under a sanitizer, the scans before them
  // may have missed their deadlines too, and the run then began earlier)
  EXPECT_GE(misses, std::min<std::uint64_t>(dropped, 255U)) << data;
  EXPECT_NE(reasons & 4UL, 0UL) << data;  // deadline misses
}
