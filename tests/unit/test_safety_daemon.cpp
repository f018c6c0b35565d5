// The daemon-level checks: `terraind run` fed a real HDL-32E capture over UDP on
// 127.0.0.1, its CAN frames on the local-socket back-end read by the test ECU, which checks
// every frame (CRC, alive counter, period). Then: the feed stops -> stop frames within 2 scan
// periods of safety.lidar_timeout_s, driving state again only after safety.resume_after_s of
// fresh data; the e-stop line (file GPIO) -> emergency stop and system-OK low; a planner forced
// to overrun the deadline (planner.inject_delay_ms) -> stop after max_consecutive_misses.
#include <gtest/gtest.h>

#include <map>
#include <sstream>

#include <fstream>
#include <thread>

#include "daemon_test_util.hpp"
#include "terraind/pipeline/vehicle/frames.hpp"
#include "tools/test_ecu.hpp"
#include "udp_test_sender.hpp"

using namespace std::chrono_literals;
namespace t = terraind::test;
using terraind::vehicle::DriveMode;
using terraind::vehicle::SafetyState;

namespace {

// Every time below is on the wall clock (CLOCK_REALTIME), the clock of the stamps the daemon's
// socket back-end puts on each frame as it sends it: the daemon's timing is measured on the
// daemon's own stamps, not on when the ECU thread got round to reading a frame (which moves
// with the load on the machine).
using t::realtime_ns;

constexpr std::int64_t kPeriodNs = 100'000'000;  // HDL-32E at lidar.rpm 600 (loopback.yaml)

struct Daemon {
  std::filesystem::path dir;
  std::uint16_t lidar_port = 0;
  std::unique_ptr<t::NotifySocket> notify;
  std::unique_ptr<t::Child> child;

  Daemon(const std::string& name, std::uint16_t ecu_port, const std::vector<std::string>& extra) {
    dir = t::temp_dir(name);
    const auto model = t::model_file(dir);
    lidar_port = t::free_port(SOCK_DGRAM);
    std::ofstream(dir / "estop") << "0\n";
    notify = std::make_unique<t::NotifySocket>(dir / "notify.sock");
    std::vector<std::string> args = {
        TERRAIND_BINARY, "run", "--config", (t::source_dir() / "config/examples/loopback.yaml").string(),
        "--set", "lidar.port=" + std::to_string(lidar_port),
        "--set", "status.address=127.0.0.1:" + std::to_string(t::free_port(SOCK_STREAM)),
        "--set", "status.grid_publish_address=127.0.0.1:" + std::to_string(t::free_port(SOCK_DGRAM)),
        "--set", "model.path=" + model.string(),
        "--set", "can.backend=socket",
        "--set", "can.socket_address=127.0.0.1:" + std::to_string(ecu_port),
        "--set", "gpio.backend=file", "--set", "gpio.file_dir=" + dir.string(),
        "--set", "gpio.estop_line=estop", "--set", "gpio.system_ok_line=system_ok",
        // this 2-core VM runs at a load of ~10: a 100 ms deadline (the scan period) and a
        // tolerant miss count keep scheduling hiccups from stopping the car in the tests
        // that are not about deadlines
        "--set", "pipeline.deadline_ms=100"};
    args.insert(args.end(), extra.begin(), extra.end());
    child = std::make_unique<t::Child>(args, std::vector<std::string>{notify->env()}, dir / "terraind.log");
  }
  bool ready() const { return notify->wait_for("READY=1", 30s); }
  int stop() {
    child->terminate();
    return child->wait(20s);
  }
  std::string read(const std::string& line) const {
    std::string s;
    std::ifstream(dir / line) >> s;
    return s;
  }
  ~Daemon() {
    child.reset();  // killed and reaped before its folder goes
    notify.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

void expect_every_frame_valid(const t::TestEcu& ecu) {
  const auto r = ecu.report();
  EXPECT_GT(r.drive_frames, 10U);
  EXPECT_EQ(r.bad_crc, 0U);
  EXPECT_EQ(r.counter_jumps, 0U);
  EXPECT_EQ(r.malformed, 0U);
  EXPECT_EQ(r.status_frames, r.drive_frames);
  // Never silent, on the daemon's stamps: no gap beyond the 1.5 periods the timer waits for a
  // late scan plus 100 ms of scheduling, and plus the time the scan that ends the gap took
  // (the frame's own plan_time_ms: the perception thread sends no idle frame while it
  // processes a scan; a scan slower than its deadline is the deadline check's business).
  const auto frames = ecu.frames();
  for (std::size_t i = 1; i < frames.size(); ++i) {
    const double gap_ms = static_cast<double>(frames[i].stamp_ns - frames[i - 1].stamp_ns) * 1e-6;
    EXPECT_GE(gap_ms, 0.0) << "frame " << i << " stamped before the one sent before it";
    EXPECT_LT(gap_ms, 150.0 + 100.0 + frames[i].status.plan_time_ms) << "frame " << i;
  }
}

/// The first frame reporting stale lidar data after the feed ended (`feed_end`, wall clock),
/// and in `before` the frame sent just before it; null where none.
const t::EcuFrame* first_stale_frame(const std::vector<t::EcuFrame>& frames, std::int64_t feed_end,
                                     const t::EcuFrame*& before) {
  before = nullptr;
  for (const auto& f : frames) {
    if (f.stamp_ns > feed_end - kPeriodNs && (f.status.reasons & terraind::vehicle::kReasonLidarStale)) return &f;
    before = &f;
  }
  return nullptr;
}

}  // namespace

// Frame gaps are timed against the command period; ThreadSanitizer's slowdown stretches a
// scan's planning past it (ASan/UBSan keep up: those tests run there).
#ifdef TERRAIND_SANITIZED_THREAD
#define SKIP_FRAME_TIMING_UNDER_TSAN() GTEST_SKIP() << "timing test: skipped in the ThreadSanitizer build"
#else
#define SKIP_FRAME_TIMING_UNDER_TSAN() static_cast<void>(0)
#endif

TEST(SafetyDaemon, FeedStopsStopFramesWithinTwoPeriodsResumeAfterFreshData) {
  SKIP_FRAME_TIMING_UNDER_TSAN();
  t::TestEcu ecu;
  Daemon d("safety-feed", ecu.port(),
           {"--set", "safety.lidar_timeout_s=0.3", "--set", "safety.plan_timeout_s=0.3", "--set",
            "safety.resume_after_s=0.5", "--set", "safety.max_consecutive_misses=1000"});
  ASSERT_TRUE(d.ready()) << "see " << (d.dir / "terraind.log");
  const auto pcap = t::data("velodyne/pcap/hdl32e-monterey.pcap");
  ASSERT_EQ(t::send_capture(pcap, d.lidar_port, 1.0), 2702U);  // ~1.5 s of real time
  const std::int64_t feed_end = realtime_ns();
  std::this_thread::sleep_for(1200ms);
  const std::int64_t feed_back = realtime_ns();
  ASSERT_EQ(t::send_capture(pcap, d.lidar_port, 1.0), 2702U);
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(d.stop(), 0);
  ecu.stop();
  expect_every_frame_valid(ecu);

  const auto frames = ecu.frames();
  const t::EcuFrame* before_stale = nullptr;
  const t::EcuFrame* first_stale = first_stale_frame(frames, feed_end, before_stale);
  ASSERT_NE(first_stale, nullptr) << "no stop frame after the feed stopped";
  ASSERT_NE(before_stale, nullptr);
  EXPECT_NE(first_stale->cmd.mode, DriveMode::Drive);
  EXPECT_EQ(first_stale->cmd.speed_mps, 0.0);
  EXPECT_GT(first_stale->stamp_ns, feed_end - kPeriodNs);
  // Stop within timeout + 2 scan periods of the last scan, by the daemon's own account: the
  // scan age it reports on the stop frame (the time since it took in its newest scan), and the
  // frame before still within the timeout. On an idle machine that scan came in at or before
  // feed_end; on a loaded one the daemon may take it in later, which the age accounts for.
  EXPECT_GE(first_stale->status.scan_age_ms, 300);  // whole ms: 300.4 ms reads 300
  EXPECT_LE(first_stale->status.scan_age_ms, 300 + 2 * kPeriodNs / 1'000'000);
  EXPECT_LE(before_stale->status.scan_age_ms, 300);
  EXPECT_EQ(before_stale->status.reasons & terraind::vehicle::kReasonLidarStale, 0);
  // On the stamps: the stop frame follows the frame before by at most 1.5 periods + scheduling.
  EXPECT_LE(first_stale->stamp_ns - before_stale->stamp_ns, 3 * kPeriodNs / 2 + 100'000'000);
  // stop frames keep coming through the gap, none of them driving
  int gap_frames = 0;
  for (const auto& f : frames) {
    if (f.stamp_ns > first_stale->stamp_ns && f.stamp_ns < feed_back) {
      ++gap_frames;
      EXPECT_NE(f.status.state, SafetyState::Driving);
      EXPECT_NE(f.cmd.mode, DriveMode::Drive);
    }
  }
  EXPECT_GE(gap_frames, 5);
  // fresh data again: not driving before resume_after_s has passed, driving after (the first
  // fresh scan reaches the daemon after feed_back, so a frame sent earlier than feed_back +
  // resume_after_s cannot be past the resume time, however loaded the machine)
  bool drove_again = false;
  for (const auto& f : frames) {
    if (f.stamp_ns <= feed_back) continue;
    if (f.stamp_ns < feed_back + 500'000'000) {
      EXPECT_NE(f.status.state, SafetyState::Driving) << (f.stamp_ns - feed_back) / 1000000 << " ms";
    }
    if (f.status.state == SafetyState::Driving) drove_again = true;
  }
  EXPECT_TRUE(drove_again) << "driving state never came back after fresh data";
}

TEST(SafetyDaemon, EStopThroughFileGpioGivesEmergencyStopAndDropsSystemOk) {
  SKIP_FRAME_TIMING_UNDER_TSAN();
  t::TestEcu ecu;
  Daemon d("safety-estop", ecu.port(),
           {"--set", "safety.resume_after_s=0.3", "--set", "safety.max_consecutive_misses=1000"});
  ASSERT_TRUE(d.ready()) << "see " << (d.dir / "terraind.log");
  const auto pcap = t::data("velodyne/pcap/hdl32e-monterey.pcap");
  std::int64_t pressed = 0;
  std::int64_t released = 0;
  std::string ok_before;
  std::string ok_during;
  std::thread gpio([&] {
    std::this_thread::sleep_for(1000ms);
    ok_before = d.read("system_ok");
    pressed = realtime_ns();
    std::ofstream(d.dir / "estop") << "1\n";
    std::this_thread::sleep_for(800ms);
    ok_during = d.read("system_ok");
    released = realtime_ns();
    std::ofstream(d.dir / "estop") << "0\n";
  });
  // the capture three times back to back (~4.5 s)
  for (int i = 0; i < 3; ++i) ASSERT_EQ(t::send_capture(pcap, d.lidar_port, 1.0), 2702U);
  gpio.join();
  const std::string ok_end = d.read("system_ok");
  EXPECT_EQ(d.stop(), 0);
  EXPECT_EQ(d.read("system_ok"), "0");  // dropped when the daemon stops driving
  ecu.stop();
  expect_every_frame_valid(ecu);
  EXPECT_EQ(ok_during, "0");

  const auto frames = ecu.frames();
  int estop_frames = 0;
  bool drove_before = false;
  bool drove_after = false;
  bool straddled = false;
  for (const auto& f : frames) {
    if (f.stamp_ns < pressed && f.status.state == SafetyState::Driving) drove_before = true;
    // Each command period reads the e-stop line, then sends: of the frames sent between press
    // and release, only the first can have read the line before it was pressed; every later
    // one must be an emergency stop, whenever the daemon got the CPU.
    if (f.stamp_ns > pressed && f.stamp_ns < released) {
      if (!straddled && f.cmd.mode != DriveMode::EmergencyStop) {
        straddled = true;
        continue;
      }
      straddled = true;
      ++estop_frames;
      EXPECT_EQ(f.cmd.mode, DriveMode::EmergencyStop);
      EXPECT_EQ(f.status.state, SafetyState::EmergencyStop);
      EXPECT_EQ(f.cmd.speed_mps, 0.0);
    }
    // released: the resume time starts when the daemon reads the released line, after this
    if (f.stamp_ns > released && f.stamp_ns < released + 300'000'000) {
      EXPECT_NE(f.status.state, SafetyState::Driving);
    }
    if (f.stamp_ns > released + 300'000'000 && f.status.state == SafetyState::Driving) drove_after = true;
  }
  EXPECT_GE(estop_frames, 4);
  EXPECT_TRUE(drove_before);
  EXPECT_TRUE(drove_after);
  (void)ok_before;
  (void)ok_end;
}

TEST(SafetyDaemon, PlannerOverrunningTheDeadlineStops) {
  SKIP_FRAME_TIMING_UNDER_TSAN();
  t::TestEcu ecu;
  Daemon d("safety-deadline", ecu.port(),
           {"--set", "planner.inject_delay_ms=130", "--set", "safety.max_consecutive_misses=3",
            "--set", "safety.resume_after_s=0.2"});
  ASSERT_TRUE(d.ready()) << "see " << (d.dir / "terraind.log");
  ASSERT_EQ(t::send_capture(t::data("velodyne/pcap/hdl32e-monterey.pcap"), d.lidar_port, 1.0), 2702U);
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(d.stop(), 0);
  ecu.stop();
  const auto r = ecu.report();
  EXPECT_EQ(r.bad_crc, 0U);
  EXPECT_EQ(r.counter_jumps, 0U);
  const auto frames = ecu.frames();
  ASSERT_FALSE(frames.empty());
  int miss_frames = 0;
  bool stopped = false;
  for (const auto& f : frames) {
    // Up to max_consecutive_misses late plans may still drive (the vehicle's own timeout
    // covers them); from the next one on the vehicle stops, and as every plan misses, the
    // count only grows and it never drives again.
    if (f.status.deadline_misses > 3) {
      EXPECT_NE(f.status.reasons & terraind::vehicle::kReasonDeadlineMisses, 0U);
    }
    if (f.status.reasons & terraind::vehicle::kReasonDeadlineMisses) {
      stopped = true;
      ++miss_frames;
      EXPECT_GT(f.status.deadline_misses, 3);
    }
    if (stopped) {
      EXPECT_NE(f.cmd.mode, DriveMode::Drive);
    }
  }
  EXPECT_GE(miss_frames, 3);
}

// The lidar's age counts from the scan's arrival, not from when the pipeline got round to it:
// a planner taking 70 ms (inside the 100 ms deadline; misses tolerated anyway) against a 50 ms
// lidar timeout leaves every command on stale data while the capture plays, and the vehicle
// never drives; the same daemon with a 1 s lidar timeout reports no stale data then. (Counted
// from the end of planning, as before, the data was never stale while it flowed.)
TEST(SafetyDaemon, LidarAgeCountsFromArrivalNotFromTheEndOfPlanning) {
#ifdef TERRAIND_SANITIZED
  // It needs the capture decoded and planned in step with its 1x playback; under ASan/UBSan
  // the pipeline falls behind and fewer frames than the test needs are planned.
  GTEST_SKIP() << "timing test: skipped in the sanitizer build";
#endif
  for (const double timeout_s : {1.0, 0.05}) {
    t::TestEcu ecu;
    Daemon d("safety-age", ecu.port(),
             {"--set", "planner.inject_delay_ms=70", "--set", "safety.max_consecutive_misses=1000",
              "--set", "safety.lidar_timeout_s=" + std::to_string(timeout_s),
              "--set", "safety.plan_timeout_s=1.0", "--set", "safety.resume_after_s=0.2"});
    ASSERT_TRUE(d.ready()) << "see " << (d.dir / "terraind.log");
    const std::int64_t feed_begin = realtime_ns();
    ASSERT_EQ(t::send_capture(t::data("velodyne/pcap/hdl32e-monterey.pcap"), d.lidar_port, 1.0), 2702U);
    const std::int64_t feed_end = realtime_ns();
    std::this_thread::sleep_for(300ms);
    EXPECT_EQ(d.stop(), 0);
    ecu.stop();
    const auto frames = ecu.frames();
    ASSERT_FALSE(frames.empty());
    int during = 0;
    int stale = 0;
    for (const auto& f : frames) {
      // the first scan is complete a revolution after the feed starts
      if (f.stamp_ns < feed_begin + 2 * kPeriodNs || f.stamp_ns > feed_end) continue;
      ++during;
      stale += (f.status.reasons & terraind::vehicle::kReasonLidarStale) != 0 ? 1 : 0;
      if (timeout_s < 0.5) {
        EXPECT_NE(f.cmd.mode, DriveMode::Drive);
      }
    }
    ASSERT_GT(during, 8) << "frames while the capture played";
    if (timeout_s > 0.5) {
      EXPECT_EQ(stale, 0) << "70 ms old data is fresh against a 1 s timeout";
    } else {
      EXPECT_GE(stale, during / 2) << "every command rests on data older than the 50 ms timeout";
    }
  }
}

// A command period longer than the lidar timeout (can.period_ms 1000 against 0.3 s) does not
// delay the stop: when the feed stops, the stop frame goes out as the timeout trips, not a
// command period after the last frame (before, 1.01 s after the last scan, the bus silent
// till then); the stop frames then come every command period.
TEST(SafetyDaemon, ALongCommandPeriodDoesNotDelayTheStop) {
  SKIP_FRAME_TIMING_UNDER_TSAN();
  t::TestEcu ecu;
  Daemon d("safety-period", ecu.port(),
           {"--set", "can.period_ms=1000", "--set", "safety.lidar_timeout_s=0.3", "--set",
            "safety.plan_timeout_s=0.3", "--set", "safety.max_consecutive_misses=1000"});
  ASSERT_TRUE(d.ready()) << "see " << (d.dir / "terraind.log");
  ASSERT_EQ(t::send_capture(t::data("velodyne/pcap/hdl32e-monterey.pcap"), d.lidar_port, 1.0), 2702U);
  const std::int64_t feed_end = realtime_ns();
  std::this_thread::sleep_for(2500ms);
  EXPECT_EQ(d.stop(), 0);
  ecu.stop();
  const auto r = ecu.report();
  EXPECT_EQ(r.bad_crc, 0U);
  EXPECT_EQ(r.counter_jumps, 0U);
  const auto frames = ecu.frames();
  const t::EcuFrame* before_stale = nullptr;
  const t::EcuFrame* first_stale = first_stale_frame(frames, feed_end, before_stale);
  ASSERT_NE(first_stale, nullptr) << "no stop frame after the feed stopped";
  ASSERT_NE(before_stale, nullptr);
  EXPECT_NE(first_stale->cmd.mode, DriveMode::Drive);
  EXPECT_GE(first_stale->status.scan_age_ms, 300);
  EXPECT_LE(first_stale->status.scan_age_ms, 300 + 150);  // scheduling; a period late is 1000
  EXPECT_LE(first_stale->stamp_ns - before_stale->stamp_ns, 300'000'000 + 150'000'000);
  // then one every command period, stale, until the daemon is stopped
  int later = 0;
  for (const auto& f : frames) {
    if (f.stamp_ns <= first_stale->stamp_ns) continue;
    EXPECT_NE(f.status.reasons & terraind::vehicle::kReasonLidarStale, 0);
    ++later;
  }
  EXPECT_GE(later, 1);
}

// The vehicle bus reports trouble (the controller's bus-off, as SocketCAN sends it: an error
// frame; here the test ECU's, on the socket back-end): the daemon reads it, sets the Status
// frame's bus-error reason, logs it and counts it in /metrics.
TEST(SafetyDaemon, ABusOffReportIsReadLoggedAndCounted) {
  t::TestEcu ecu;
  const std::uint16_t status_port = t::free_port(SOCK_STREAM);
  Daemon d("safety-busoff", ecu.port(), {"--set", "status.address=127.0.0.1:" + std::to_string(status_port)});
  ASSERT_TRUE(d.ready()) << "see " << (d.dir / "terraind.log");
  // the daemon's frames flow (stop frames from the command timer); then the report
  for (int i = 0; i < 100 && ecu.report().drive_frames == 0; ++i) std::this_thread::sleep_for(20ms);
  ASSERT_GT(ecu.report().drive_frames, 0U);
  const std::size_t before = ecu.frames().size();
  ASSERT_EQ(ecu.report_error(terraind::hal::kCanErrBusOff), 1);
  ASSERT_EQ(ecu.report_error(terraind::hal::kCanErrCrtl, terraind::hal::kCanErrCrtlTxPassive), 1);
  std::this_thread::sleep_for(500ms);
  const std::string metrics = t::http_get(status_port, "/metrics");
  EXPECT_NE(metrics.find("terraind_can_error_frames_total{kind=\"bus_off\"} 1\n"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("terraind_can_error_frames_total{kind=\"error_passive\"} 1\n"), std::string::npos);
  EXPECT_NE(metrics.find("terraind_can_error_frames_total{kind=\"all\"} 2\n"), std::string::npos);
  EXPECT_EQ(d.stop(), 0);
  ecu.stop();
  const auto frames = ecu.frames();
  int with_reason = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if ((frames[i].status.reasons & terraind::vehicle::kReasonBusError) != 0) {
      EXPECT_GE(i, before);  // not before the report
      ++with_reason;
    }
  }
  EXPECT_GE(with_reason, 1);
  EXPECT_LE(with_reason, 2);  // once per report that changed the count, at most one each
  EXPECT_NE(t::slurp(d.dir / "terraind.log").find("vehicle bus trouble"), std::string::npos);
}
