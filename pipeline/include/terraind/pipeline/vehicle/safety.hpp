// The safety state machine between the planner and the vehicle bus (issue "From grid to
// wheels", DESIGN.md "Threads": the vehicle side stops on its own timeout, so terraind must
// never fall silent: when anything is wrong it sends valid stop frames with fresh counters).
//
// Stop when: the newest scan is older than lidar_timeout_s, the newest plan older than
// plan_timeout_s, the deadline was missed (or the scan skipped) more than
// max_consecutive_misses times in a row, or
// the e-stop input is active (then mode emergency stop). Drive again only after every condition
// has been clear for resume_after_s. Pure logic on a caller-supplied clock (CLOCK_MONOTONIC in
// the daemon, a simulated clock in tests); no allocation.
#pragma once

#include <array>
#include <cstdint>
#include <limits>

#include "terraind/pipeline/vehicle/frames.hpp"

namespace terraind::vehicle {

struct SafetyParams {
  double lidar_timeout_s = 0.3;
  double plan_timeout_s = 0.3;
  int max_consecutive_misses = 3;
  double resume_after_s = 1.0;
};

struct SafetyDecision {
  SafetyState state = SafetyState::Starting;
  std::uint8_t reasons = kReasonNone;
  [[nodiscard]] bool may_drive() const { return state == SafetyState::Driving; }
};

class SafetyMonitor {
 public:
  explicit SafetyMonitor(const SafetyParams& p);

  /// A complete scan arrived at `now_ns` (fresh lidar data).
  void on_scan(std::int64_t now_ns);
  /// A plan finished at `now_ns`; `deadline_missed` when the scan's deadline was exceeded.
  void on_plan(std::int64_t now_ns, bool deadline_missed);
  /// A scan was skipped (the perception thread fell behind): no plan, no command for it, so a
  /// deadline miss that extends the run of consecutive misses. The newest plan stays as old.
  void on_scan_dropped() { ++consecutive_misses_; }
  /// E-stop input level (true = stop). Unreadable inputs must be reported as active.
  void set_estop(bool active) { estop_ = active; }

  /// The state at `now_ns`; advances the resume timer. Call once per command period.
  SafetyDecision evaluate(std::int64_t now_ns);

  [[nodiscard]] int consecutive_misses() const { return consecutive_misses_; }
  /// The first moment at which the newest scan or plan passes its timeout (evaluate() then
  /// stops the vehicle), kNoTimeout when neither has been seen.
  [[nodiscard]] std::int64_t next_timeout_ns() const;
  static constexpr std::int64_t kNoTimeout = std::numeric_limits<std::int64_t>::max();
  /// Age of the newest scan, or a very large value before the first.
  [[nodiscard]] std::int64_t scan_age_ns(std::int64_t now_ns) const;

 private:
  static constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::min();
  std::int64_t lidar_timeout_ns_;
  std::int64_t plan_timeout_ns_;
  std::int64_t resume_ns_;
  int max_misses_;
  std::int64_t last_scan_ns_ = kNever;
  std::int64_t last_plan_ns_ = kNever;
  int consecutive_misses_ = 0;
  bool estop_ = false;
  bool driven_ = false;                 ///< has been Driving once (Starting vs. Stopped)
  std::int64_t clear_since_ns_ = kNever;  ///< when every condition last became clear
};

/// Plan outcome handed to the controller (a subset of planner::PlanResult, so this header
/// stays independent of the planner).
struct PlanCommand {
  bool ok = false;                 ///< an admissible template existed
  double speed_mps = 0.0;
  double steering_deg = 0.0;
  int template_index = -1;
  double plan_time_ms = 0.0;
};

struct ControllerParams {
  SafetyParams safety;
  std::uint16_t drive_data_id = static_cast<std::uint16_t>(kDefaultDriveCommandId);
  std::uint16_t status_data_id = static_cast<std::uint16_t>(kDefaultStatusId);
};

/// The two frames to put on the bus for one command period.
struct ControllerOutput {
  DriveCommand command;
  StatusReport status;
  std::array<std::uint8_t, kFrameBytes> drive_bytes{};
  std::array<std::uint8_t, kFrameBytes> status_bytes{};
  SafetyDecision decision;
  bool system_ok = false;          ///< level for the system-OK output: true only while driving
};

/// Safety monitor + frame shaping + alive counters. The daemon calls step() once per command
/// period (every scan, and from a timer at the same period when scans stop coming).
class VehicleController {
 public:
  explicit VehicleController(const ControllerParams& p);

  void on_scan(std::int64_t now_ns) { safety_.on_scan(now_ns); }
  /// A plan for the newest scan finished.
  void on_plan(std::int64_t now_ns, const PlanCommand& plan, bool deadline_missed);
  /// A scan skipped without a plan (SafetyMonitor::on_scan_dropped).
  void on_scan_dropped() { safety_.on_scan_dropped(); }
  void set_estop(bool active) { safety_.set_estop(active); }
  /// The previous step's frames could not be sent (reported in the next Status).
  void report_bus_error() { bus_error_ = true; }

  /// Decides and encodes this period's frames; advances both alive counters.
  const ControllerOutput& step(std::int64_t now_ns);

  [[nodiscard]] const ControllerOutput& last() const { return out_; }
  [[nodiscard]] SafetyMonitor& safety() { return safety_; }
  [[nodiscard]] const SafetyMonitor& safety() const { return safety_; }

 private:
  ControllerParams params_;
  SafetyMonitor safety_;
  PlanCommand plan_;
  double hold_steering_deg_ = 0.0;
  std::uint8_t drive_counter_ = 0;
  std::uint8_t status_counter_ = 0;
  bool bus_error_ = false;
  ControllerOutput out_;
};

}  // namespace terraind::vehicle
