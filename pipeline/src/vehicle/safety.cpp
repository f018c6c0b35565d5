// Safety state machine and frame shaping; rules in safety.hpp.
#include "terraind/pipeline/vehicle/safety.hpp"

#include <algorithm>
#include <cmath>

namespace terraind::vehicle {

namespace {
std::int64_t to_ns(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }
}  // namespace

SafetyMonitor::SafetyMonitor(const SafetyParams& p)
    : lidar_timeout_ns_(to_ns(p.lidar_timeout_s)),
      plan_timeout_ns_(to_ns(p.plan_timeout_s)),
      resume_ns_(to_ns(p.resume_after_s)),
      max_misses_(p.max_consecutive_misses) {}

void SafetyMonitor::on_scan(std::int64_t now_ns) { last_scan_ns_ = now_ns; }

void SafetyMonitor::on_plan(std::int64_t now_ns, bool deadline_missed) {
  last_plan_ns_ = now_ns;
  consecutive_misses_ = deadline_missed ? consecutive_misses_ + 1 : 0;
}

std::int64_t SafetyMonitor::next_timeout_ns() const {
  // evaluate() stops once the age exceeds the timeout: 1 ns past it
  const std::int64_t scan = last_scan_ns_ == kNever ? kNoTimeout : last_scan_ns_ + lidar_timeout_ns_ + 1;
  const std::int64_t plan = last_plan_ns_ == kNever ? kNoTimeout : last_plan_ns_ + plan_timeout_ns_ + 1;
  return std::min(scan, plan);
}

std::int64_t SafetyMonitor::scan_age_ns(std::int64_t now_ns) const {
  if (last_scan_ns_ == kNever) return std::numeric_limits<std::int64_t>::max();
  return now_ns - last_scan_ns_;
}

SafetyDecision SafetyMonitor::evaluate(std::int64_t now_ns) {
  std::uint8_t r = kReasonNone;
  if (last_scan_ns_ == kNever || now_ns - last_scan_ns_ > lidar_timeout_ns_) r |= kReasonLidarStale;
  if (last_plan_ns_ == kNever || now_ns - last_plan_ns_ > plan_timeout_ns_) r |= kReasonPlanStale;
  if (consecutive_misses_ > max_misses_) r |= kReasonDeadlineMisses;
  if (estop_) r |= kReasonEStop;
  SafetyDecision d;
  if (r != kReasonNone) {
    clear_since_ns_ = kNever;
    d.reasons = r;
    d.state = estop_ ? SafetyState::EmergencyStop
                     : (driven_ ? SafetyState::Stopped : SafetyState::Starting);
    return d;
  }
  if (clear_since_ns_ == kNever) clear_since_ns_ = now_ns;
  if (now_ns - clear_since_ns_ >= resume_ns_) {
    driven_ = true;
    d.state = SafetyState::Driving;
    return d;
  }
  d.reasons = kReasonResuming;
  d.state = driven_ ? SafetyState::Stopped : SafetyState::Starting;
  return d;
}

VehicleController::VehicleController(const ControllerParams& p) : params_(p), safety_(p.safety) {}

void VehicleController::on_plan(std::int64_t now_ns, const PlanCommand& plan, bool deadline_missed) {
  safety_.on_plan(now_ns, deadline_missed);
  plan_ = plan;
}

const ControllerOutput& VehicleController::step(std::int64_t now_ns) {
  out_.decision = safety_.evaluate(now_ns);
  DriveCommand& c = out_.command;
  std::uint8_t reasons = out_.decision.reasons;
  if (out_.decision.may_drive() && plan_.ok) {
    c.mode = DriveMode::Drive;
    c.speed_mps = plan_.speed_mps;
    c.steering_deg = plan_.steering_deg;
    hold_steering_deg_ = plan_.steering_deg;
  } else {
    // Stopped: speed 0, the wheel held where the last driving command left it.
    c.mode = out_.decision.state == SafetyState::EmergencyStop ? DriveMode::EmergencyStop
                                                               : DriveMode::Stop;
    c.speed_mps = 0.0;
    c.steering_deg = hold_steering_deg_;
    if (out_.decision.may_drive()) reasons |= kReasonNoPath;
  }
  if (bus_error_) reasons |= kReasonBusError;
  bus_error_ = false;
  c.alive_counter = drive_counter_;
  drive_counter_ = static_cast<std::uint8_t>((drive_counter_ + 1) & 0x0FU);
  encode_drive_command(c, params_.drive_data_id, out_.drive_bytes.data());

  StatusReport& s = out_.status;
  s.state = out_.decision.state;
  s.reasons = reasons;
  s.alive_counter = status_counter_;
  status_counter_ = static_cast<std::uint8_t>((status_counter_ + 1) & 0x0FU);
  s.deadline_misses = static_cast<std::uint8_t>(std::min(safety_.consecutive_misses(), 255));
  const std::int64_t age_ms = safety_.scan_age_ns(now_ns) / 1000000;
  s.scan_age_ms = static_cast<std::uint16_t>(std::clamp<std::int64_t>(age_ms, 0, 65535));
  s.template_index = (c.mode == DriveMode::Drive && plan_.template_index >= 0 && plan_.template_index < 255)
                         ? static_cast<std::uint8_t>(plan_.template_index)
                         : 255;
  s.plan_time_ms = plan_.plan_time_ms;
  encode_status(s, params_.status_data_id, out_.status_bytes.data());
  out_.system_ok = c.mode == DriveMode::Drive;
  return out_;
}

}  // namespace terraind::vehicle
