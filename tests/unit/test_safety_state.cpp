// Safety state machine on a simulated clock: stale lidar, deadline misses, e-stop through the
// file GPIO back-end, resume only after fresh data for safety.resume_after_s. Frames go
// through the real log back-end and are decoded back, so what is checked is what the vehicle
// would receive.
#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <unistd.h>
#include <vector>

#include "terraind/hal/can_bus.hpp"
#include "terraind/hal/gpio.hpp"
#include "terraind/hal/vehicle_link.hpp"
#include "terraind/pipeline/vehicle/safety.hpp"

using namespace terraind;
using vehicle::DriveMode;
using vehicle::SafetyState;

namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kPeriod = 100 * kMs;  // 10 Hz scans and commands
constexpr std::int64_t kEpochNs = 1'700'000'000'000'000'000LL;

struct Sent {
  std::int64_t t_ns;
  vehicle::DriveCommand cmd;
  vehicle::StatusReport status;
};

/// A simulated vehicle side: controller, link, log bus and (optionally) file GPIO, ticked on
/// a simulated clock.
class Rig {
 public:
  explicit Rig(vehicle::SafetyParams sp = {}, bool with_gpio = false)
      : dir_(std::filesystem::temp_directory_path() /
             ("terraind-safety-" + std::to_string(::getpid()) + "-" + std::to_string(counter_++))),
        controller_({.safety = sp}) {
    std::filesystem::create_directories(dir_);
    log_ = dir_ / "commands.log";
    bus_ = hal::open_can_log(log_, "can0");
    if (with_gpio) {
      write_line("estop", "0");
      gpio_ = hal::open_gpio({.backend = "file", .estop_line = "estop", .system_ok_line = "system_ok",
                              .file_dir = dir_});
    }
    link_ = std::make_unique<hal::VehicleLink>(*bus_, gpio_.get(), controller_);
  }
  ~Rig() {
    link_.reset();
    gpio_.reset();
    std::filesystem::remove_all(dir_);
  }

  void write_line(const std::string& name, const std::string& v) {
    std::ofstream(dir_ / name) << v << "\n";
  }
  std::string read_line(const std::string& name) {
    std::string s;
    std::ifstream(dir_ / name) >> s;
    return s;
  }
  void remove_line(const std::string& name) { std::filesystem::remove(dir_ / name); }

  /// A scan arrives, is planned (optionally missing the deadline), and the command goes out.
  void scan(std::int64_t t, bool missed = false, bool path = true, double steer = 5.0) {
    controller_.on_scan(t);
    vehicle::PlanCommand pc{.ok = path, .speed_mps = 2.0, .steering_deg = steer, .template_index = 7};
    controller_.on_plan(t, pc, missed);
    tick(t);
  }
  /// The timer path: no scan this period.
  void tick(std::int64_t t) { (void)link_->tick(t, kEpochNs + t); }

  std::vector<Sent> frames() {
    std::ifstream in(log_);
    std::string line;
    std::vector<Sent> out;
    while (std::getline(in, line)) {
      hal::CanFrame f;
      EXPECT_EQ(hal::parse_can_log_line(line.data(), line.size(), f), hal::CanLogParse::Ok) << line;
      if (f.id == vehicle::kDefaultDriveCommandId) {
        Sent s;
        s.t_ns = f.stamp_ns - kEpochNs;
        EXPECT_EQ(vehicle::decode_drive_command(f.data.data(), f.dlc, 0x100, s.cmd), vehicle::FrameStatus::Ok);
        out.push_back(s);
      } else {
        EXPECT_EQ(f.id, vehicle::kDefaultStatusId);
        EXPECT_FALSE(out.empty());
        EXPECT_EQ(vehicle::decode_status(f.data.data(), f.dlc, 0x101, out.back().status), vehicle::FrameStatus::Ok);
      }
    }
    // Every DriveCommand carries a fresh counter: +1 mod 16.
    for (std::size_t i = 1; i < out.size(); ++i) {
      EXPECT_EQ(out[i].cmd.alive_counter, (out[i - 1].cmd.alive_counter + 1) % 16) << i;
      EXPECT_EQ(out[i].status.alive_counter, (out[i - 1].status.alive_counter + 1) % 16) << i;
    }
    return out;
  }

  vehicle::VehicleController& controller() { return controller_; }
  hal::VehicleLink& link() { return *link_; }

 private:
  static inline int counter_ = 0;
  std::filesystem::path dir_;
  std::filesystem::path log_;
  vehicle::VehicleController controller_;
  std::unique_ptr<hal::CanBus> bus_;
  std::unique_ptr<hal::VehicleGpio> gpio_;
  std::unique_ptr<hal::VehicleLink> link_;
};

const Sent* first_at_or_after(const std::vector<Sent>& v, std::int64_t t) {
  for (const Sent& s : v) {
    if (s.t_ns >= t) return &s;
  }
  return nullptr;
}

}  // namespace

TEST(SafetyState, StartsStoppedAndDrivesOnlyAfterResumeTime) {
  Rig rig({.lidar_timeout_s = 0.3, .plan_timeout_s = 0.3, .max_consecutive_misses = 3, .resume_after_s = 1.0});
  rig.tick(0);                                             // before any scan
  for (std::int64_t t = kPeriod; t <= 2000 * kMs; t += kPeriod) rig.scan(t);
  const auto f = rig.frames();
  ASSERT_EQ(f.size(), 21U);
  EXPECT_EQ(f[0].cmd.mode, DriveMode::Stop);
  EXPECT_EQ(f[0].status.state, SafetyState::Starting);
  EXPECT_TRUE(f[0].status.reasons & vehicle::kReasonLidarStale);
  for (const Sent& s : f) {
    if (s.t_ns < kPeriod + 1000 * kMs) {
      EXPECT_EQ(s.cmd.mode, DriveMode::Stop) << s.t_ns;
      EXPECT_EQ(s.cmd.speed_mps, 0.0);
    } else {
      EXPECT_EQ(s.cmd.mode, DriveMode::Drive) << s.t_ns;
      EXPECT_DOUBLE_EQ(s.cmd.speed_mps, 2.0);
      EXPECT_DOUBLE_EQ(s.cmd.steering_deg, 5.0);
      EXPECT_EQ(s.status.state, SafetyState::Driving);
      EXPECT_EQ(s.status.template_index, 7);
    }
  }
}

TEST(SafetyState, LidarTimeoutSendsStopFramesAndResumesOnlyAfterFreshData) {
  const double timeout_s = 0.3;
  const double resume_s = 1.0;
  Rig rig({.lidar_timeout_s = timeout_s, .plan_timeout_s = 0.5, .max_consecutive_misses = 3, .resume_after_s = resume_s});
  const std::int64_t feed_stops = 3000 * kMs;   // last scan
  const std::int64_t feed_returns = 6000 * kMs;
  for (std::int64_t t = 0; t <= 9000 * kMs; t += kPeriod) {
    if (t <= feed_stops || t >= feed_returns) rig.scan(t);
    else rig.tick(t);                             // timer: the command period goes on
  }
  const auto f = rig.frames();
  ASSERT_EQ(f.size(), 91U);  // never silent: one frame every period throughout
  for (std::size_t i = 1; i < f.size(); ++i) EXPECT_EQ(f[i].t_ns - f[i - 1].t_ns, kPeriod);
  const Sent* before = first_at_or_after(f, feed_stops);
  ASSERT_NE(before, nullptr);
  EXPECT_EQ(before->cmd.mode, DriveMode::Drive);
  // The first stop comes after the timeout and within 2 periods of it.
  const Sent* first_stop = nullptr;
  for (const Sent& s : f) {
    if (s.t_ns > feed_stops && s.cmd.mode != DriveMode::Drive) {
      first_stop = &s;
      break;
    }
  }
  ASSERT_NE(first_stop, nullptr);
  EXPECT_GT(first_stop->t_ns - feed_stops, static_cast<std::int64_t>(timeout_s * 1e9) - kPeriod);
  EXPECT_LE(first_stop->t_ns - feed_stops, static_cast<std::int64_t>(timeout_s * 1e9) + 2 * kPeriod);
  EXPECT_EQ(first_stop->cmd.mode, DriveMode::Stop);
  EXPECT_EQ(first_stop->cmd.speed_mps, 0.0);
  EXPECT_DOUBLE_EQ(first_stop->cmd.steering_deg, 5.0);  // wheel held
  EXPECT_TRUE(first_stop->status.reasons & vehicle::kReasonLidarStale);
  EXPECT_EQ(first_stop->status.state, SafetyState::Stopped);
  EXPECT_GE(first_stop->status.scan_age_ms, 300);
  // Stopped from there until fresh data has flowed for resume_after_s, then driving again.
  for (const Sent& s : f) {
    if (s.t_ns < first_stop->t_ns) continue;
    const bool should_drive = s.t_ns >= feed_returns + static_cast<std::int64_t>(resume_s * 1e9);
    EXPECT_EQ(s.cmd.mode == DriveMode::Drive, should_drive) << "t=" << s.t_ns / kMs << " ms";
    if (!should_drive && s.t_ns >= feed_returns) {
      EXPECT_TRUE(s.status.reasons & vehicle::kReasonResuming);
    }
  }
}

TEST(SafetyState, ResumeTimerRestartsWhenDataGoesStaleAgain) {
  Rig rig({.lidar_timeout_s = 0.3, .plan_timeout_s = 0.3, .max_consecutive_misses = 3, .resume_after_s = 1.0});
  // scans for 0.6 s, a 0.5 s gap, scans again: 1.0 s of fresh data counts from after the gap
  for (std::int64_t t = 0; t <= 4000 * kMs; t += kPeriod) {
    if (t <= 600 * kMs || t >= 1100 * kMs) rig.scan(t);
    else rig.tick(t);
  }
  const auto f = rig.frames();
  for (const Sent& s : f) {
    EXPECT_EQ(s.cmd.mode == DriveMode::Drive, s.t_ns >= 2100 * kMs) << s.t_ns / kMs;
  }
}

TEST(SafetyState, ConsecutiveDeadlineMissesStop) {
  Rig rig({.lidar_timeout_s = 0.3, .plan_timeout_s = 0.3, .max_consecutive_misses = 3, .resume_after_s = 0.5});
  std::int64_t t = 0;
  for (; t < 1000 * kMs; t += kPeriod) rig.scan(t);
  // three misses in a row are tolerated (not "more than 3")
  for (int i = 0; i < 3; ++i, t += kPeriod) rig.scan(t, /*missed=*/true);
  const std::int64_t fourth = t;
  rig.scan(t, true);
  t += kPeriod;
  // a miss, then an on-time plan resets the count; stays stopped for resume_after_s
  for (; t < 3000 * kMs; t += kPeriod) rig.scan(t);
  const auto f = rig.frames();
  for (const Sent& s : f) {
    if (s.t_ns >= 500 * kMs && s.t_ns < fourth) {
      EXPECT_EQ(s.cmd.mode, DriveMode::Drive) << s.t_ns / kMs;
    }
    if (s.t_ns == fourth) {
      EXPECT_EQ(s.cmd.mode, DriveMode::Stop);
      EXPECT_TRUE(s.status.reasons & vehicle::kReasonDeadlineMisses);
      EXPECT_EQ(s.status.deadline_misses, 4);
    }
    if (s.t_ns > fourth) {
      // first on-time plan at fourth + 100 ms starts the resume timer: drive from +600 ms
      EXPECT_EQ(s.cmd.mode == DriveMode::Drive, s.t_ns >= fourth + 600 * kMs) << s.t_ns / kMs;
    }
  }
}

TEST(SafetyState, EStopThroughFileGpioGivesEmergencyStopAndDropsSystemOk) {
  Rig rig({.lidar_timeout_s = 0.3, .plan_timeout_s = 0.3, .max_consecutive_misses = 3, .resume_after_s = 1.0},
          /*with_gpio=*/true);
  EXPECT_EQ(rig.read_line("system_ok"), "0");
  std::int64_t t = 0;
  for (; t <= 1500 * kMs; t += kPeriod) rig.scan(t);
  EXPECT_EQ(rig.read_line("system_ok"), "1");
  const std::int64_t pressed = t;
  rig.write_line("estop", "1");
  rig.scan(t);
  EXPECT_EQ(rig.read_line("system_ok"), "0");
  t += kPeriod;
  for (; t < 2500 * kMs; t += kPeriod) rig.scan(t);
  const std::int64_t released = t;
  rig.write_line("estop", "0");
  for (; t <= 4500 * kMs; t += kPeriod) rig.scan(t);
  EXPECT_EQ(rig.read_line("system_ok"), "1");
  const auto f = rig.frames();
  for (const Sent& s : f) {
    if (s.t_ns >= pressed && s.t_ns < released) {
      EXPECT_EQ(s.cmd.mode, DriveMode::EmergencyStop) << s.t_ns / kMs;
      EXPECT_EQ(s.cmd.speed_mps, 0.0);
      EXPECT_EQ(s.status.state, SafetyState::EmergencyStop);
      EXPECT_TRUE(s.status.reasons & vehicle::kReasonEStop);
    } else if (s.t_ns >= released && s.t_ns < released + 1000 * kMs) {
      EXPECT_EQ(s.cmd.mode, DriveMode::Stop) << s.t_ns / kMs;  // released: wait, then drive
    } else if (s.t_ns >= released + 1000 * kMs) {
      EXPECT_EQ(s.cmd.mode, DriveMode::Drive) << s.t_ns / kMs;
    }
  }
}

TEST(SafetyState, UnreadableEStopInputIsTakenAsActive) {
  Rig rig({.lidar_timeout_s = 0.3, .plan_timeout_s = 0.3, .max_consecutive_misses = 3, .resume_after_s = 0.2},
          true);
  std::int64_t t = 0;
  for (; t <= 500 * kMs; t += kPeriod) rig.scan(t);
  rig.remove_line("estop");
  rig.scan(t);
  rig.write_line("estop", "x");  // garbage
  rig.scan(t + kPeriod);
  const auto f = rig.frames();
  EXPECT_EQ(f[f.size() - 3].cmd.mode, DriveMode::Drive);
  EXPECT_EQ(f[f.size() - 2].cmd.mode, DriveMode::EmergencyStop);
  EXPECT_EQ(f.back().cmd.mode, DriveMode::EmergencyStop);
  EXPECT_EQ(rig.link().stats().estop_read_errors, 2U);
}

TEST(SafetyState, NoPathStopsWithoutDelayAndShutdownSendsAFinalStop) {
  Rig rig({.lidar_timeout_s = 0.3, .plan_timeout_s = 0.3, .max_consecutive_misses = 3, .resume_after_s = 0.2},
          true);
  std::int64_t t = 0;
  for (; t <= 500 * kMs; t += kPeriod) rig.scan(t);
  rig.scan(t, false, /*path=*/false);
  EXPECT_EQ(rig.read_line("system_ok"), "0");
  t += kPeriod;
  rig.scan(t, false, true, -3.0);  // a path again: the planner's decision, no resume delay
  EXPECT_EQ(rig.read_line("system_ok"), "1");
  rig.link().shutdown(t + kPeriod, kEpochNs + t + kPeriod);
  EXPECT_EQ(rig.read_line("system_ok"), "0");
  const auto f = rig.frames();
  ASSERT_GE(f.size(), 3U);
  const Sent& nopath = f[f.size() - 3];
  EXPECT_EQ(nopath.cmd.mode, DriveMode::Stop);
  EXPECT_TRUE(nopath.status.reasons & vehicle::kReasonNoPath);
  EXPECT_EQ(nopath.status.template_index, 255);
  EXPECT_EQ(f[f.size() - 2].cmd.mode, DriveMode::Drive);
  EXPECT_DOUBLE_EQ(f[f.size() - 2].cmd.steering_deg, -3.0);
  EXPECT_EQ(f.back().cmd.mode, DriveMode::Stop);     // the last word is a stop
  EXPECT_DOUBLE_EQ(f.back().cmd.steering_deg, -3.0);
}

TEST(SafetyState, EveryFrameTheBusRefusesIsCountedAndTheNextStatusSaysSo) {
  // /dev/full refuses every write: both frames of each tick fail, and each is counted.
  auto bus = hal::open_can_log("/dev/full", "can0");
  vehicle::VehicleController controller({});
  hal::VehicleLink link(*bus, nullptr, controller);
  for (int k = 0; k < 3; ++k) (void)link.tick(k * kPeriod, kEpochNs + k * kPeriod);
  EXPECT_EQ(link.stats().ticks, 3U);
  EXPECT_EQ(link.stats().send_failures, 6U);
  EXPECT_EQ(link.stats().send_failures, bus->stats().send_errors);
  EXPECT_EQ(link.stats().drive_frames, 0U);
  const vehicle::ControllerOutput& out = link.tick(3 * kPeriod, kEpochNs + 3 * kPeriod);
  EXPECT_TRUE(out.status.reasons & vehicle::kReasonBusError);
}
