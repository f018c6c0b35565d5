// The EKF fed from the navigation readers, and its motion between scans.
#include "terraind/pipeline/egomotion/navigator.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace terraind::egomotion {

const char* to_string(NavKind k) {
  switch (k) {
    case NavKind::Rates: return "rates";
    case NavKind::Attitude: return "attitude";
    case NavKind::Speed: return "speed";
    case NavKind::Course: return "course";
    case NavKind::Fix: return "fix";
  }
  return "?";
}

std::int64_t ClockAnchor::host_time(std::int64_t raw, std::int64_t arrival_ns) {
  if (started_) {
    std::int64_t step = raw - last_raw_;
    if (period_ns_ > 0) {
      step %= period_ns_;
      if (step < 0) step += period_ns_;
      if (step > period_ns_ / 2) step -= period_ns_;  // backwards
    }
    if (step < 0 && -step <= max_back_ns_) {
      // A sample made before the last one (an MTi stamps its GNSS message with the GNSS
      // epoch, 40 ms behind its inertial samples): mapped, the anchor left as it is.
      return device_ + step + offset_;
    }
    if (step < 0) {
      started_ = false;  // the device clock went back: a reset, start again
      ++restarts_;
    } else {
      device_ += step;
      offset_ += static_cast<std::int64_t>(drift_ * static_cast<double>(step));
    }
  }
  last_raw_ = raw;
  if (!started_) {
    started_ = true;
    device_ = 0;
    offset_ = arrival_ns;
  }
  offset_ = std::min(offset_, arrival_ns - device_);
  return device_ + offset_;
}

bool PulseSpeed::update(std::uint64_t edges, std::int64_t t_ns, double& speed_mps) {
  if (!started_ || edges < edges0_ || t_ns < t0_ns_) {
    started_ = true;
    edges0_ = edges;
    t0_ns_ = t_ns;
    return false;
  }
  const std::int64_t dt = t_ns - t0_ns_;
  if (dt < window_ns_ || dt <= 0) return false;
  speed_mps = static_cast<double>(edges - edges0_) / 2.0 / pulses_per_m_ / (static_cast<double>(dt) * 1e-9);
  edges0_ = edges;
  t0_ns_ = t_ns;
  return true;
}

Navigator::Navigator(const NavigatorConfig& config) : config_(config), ekf_(config.ekf), ahead_(config.ekf) {}

double Navigator::directed_course(double course_rad) {
  if (ekf_.yaw_known() && std::isfinite(course_rad)) {
    constexpr double kDeg = std::numbers::pi / 180.0;
    const double off = std::abs(std::remainder(course_rad - ekf_.state()(kYaw), 2.0 * std::numbers::pi));
    const bool backwards = reversing_ ? off > 80.0 * kDeg : off > 100.0 * kDeg;
    if (backwards != reversing_) {
      reversing_ = backwards;
      ++direction_changes_;
    }
  }
  return reversing_ ? std::remainder(course_rad + std::numbers::pi, 2.0 * std::numbers::pi) : course_rad;
}

EkfStatus Navigator::feed(const NavMeasurement& m) {
  if (ekf_.restarts_at(m.t_ns)) reversing_ = false;  // it starts again: so does what it knew of the heading
  EkfStatus s = EkfStatus::Invalid;
  switch (m.kind) {
    case NavKind::Rates: s = ekf_.rates(m.t_ns, {m.v[0], m.v[1], m.v[2]}); break;
    case NavKind::Attitude: s = ekf_.attitude(m.t_ns, m.v[0], m.v[1], m.v[2], m.sigma, m.sigma2); break;
    case NavKind::Speed: s = ekf_.speed(m.t_ns, reversing_ ? -std::abs(m.v[0]) : m.v[0], m.sigma); break;
    case NavKind::Course: s = ekf_.course(m.t_ns, directed_course(m.v[0]), m.sigma); break;
    case NavKind::Fix: {
      const double height = std::isfinite(m.v[2]) ? m.v[2] : 0.0;  // NaN: a fix without one
      if (!frame_.valid()) frame_ = LocalFrame(m.v[0], m.v[1], height);
      if (!frame_.valid()) {  // not a place on earth: the filter counts it as invalid
        s = ekf_.position(m.t_ns, {NAN, NAN, NAN}, m.sigma, m.sigma2);
        break;
      }
      const Eigen::Vector3d p = frame_.to_nwu(m.v[0], m.v[1], height);
      s = ekf_.position(m.t_ns, p, m.sigma, m.sigma2);
      break;
    }
  }
  if (s == EkfStatus::Accepted || s == EkfStatus::Reinitialised || s == EkfStatus::Gated) {
    last_input_ns_ = std::max(last_input_ns_, m.t_ns);
    have_input_ = true;
  }
  return s;
}

bool Navigator::motion_to_scan(std::int64_t scan_ns, Pose2d& out) {
  // Predicted on a copy: measurements stamped before the scan may still be on their way (a
  // serial line's latency), and the filter must stay able to take them.
  ahead_ = ekf_;
  if (!have_input_ || ahead_.predict_to(scan_ns) != EkfStatus::Accepted) {
    have_scan_pose_ = false;  // nothing to tell, or a scan older than the filter
    return false;
  }
  const bool fresh = static_cast<double>(scan_ns - last_input_ns_) * 1e-9 <= config_.max_input_age_s;
  const bool speed = ahead_.speed_known() || ahead_.fixes() >= 2;
  const Pose2d now = ahead_.odometry();  // not the corrected pose: fixes would jump it
  // A filter that restarted since the previous scan (a long silence) has a new odometry frame.
  const bool told = fresh && speed && have_scan_pose_ && ahead_.restarts() == scan_pose_restarts_;
  if (told) {
    out = sensor_motion(scan_pose_, now, config_.mount);
    ++guesses_;
  }
  scan_pose_ = now;
  scan_pose_restarts_ = ahead_.restarts();
  have_scan_pose_ = fresh && speed;
  return told;
}

}  // namespace terraind::egomotion
