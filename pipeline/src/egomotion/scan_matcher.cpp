// Scan-to-scan egomotion by ICP on virtual scans (thesis 4.5).
#include "terraind/pipeline/egomotion/scan_matcher.hpp"

#include "terraind/pipeline/levelling.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace terraind::egomotion {

const char* to_string(MotionStatus s) {
  switch (s) {
    case MotionStatus::First: return "first";
    case MotionStatus::Ok: return "ok";
    case MotionStatus::Lost: return "lost";
  }
  return "?";
}

ScanMatcher::ScanMatcher(const ScanMatcherConfig& config, std::size_t max_points)
    : config_(config),
      max_points_(max_points),
      builder_(config.virtual_scan, max_points),
      // a virtual scan holds at most one entry per ray
      icp_(config.icp, static_cast<std::size_t>(std::max(config.virtual_scan.rays, 1))) {
  level_ = config.mount_roll_deg != 0.0 || config.mount_pitch_deg != 0.0;
  rot_ = levelling_rotation(config.mount_roll_deg, config.mount_pitch_deg);  // as the classifier
  if (level_ || config.self_filter.enabled) levelled_.resize(max_points);
}

void ScanMatcher::reset() {
  have_reference_ = false;
  have_velocity_ = false;
  last_ = MotionEstimate{};
}

const MotionEstimate& ScanMatcher::match(std::span<const Point> points, const Pose2d* guess) {
  std::span<const Point> in = points;
  const SelfFilterBox& self = config_.self_filter;
  if (level_ || self.enabled) {
    const std::size_t n = std::min(points.size(), max_points_);
    for (std::size_t i = 0; i < n; ++i) {
      const Point& q = points[i];
      Point& o = levelled_[i];
      if (self.enabled && self.contains(q.x_m, q.y_m, q.z_m)) {  // as no return (sensor frame)
        o = Point{};
        continue;
      }
      o = q;
      o.x_m = rot_[0] * q.x_m + rot_[1] * q.y_m + rot_[2] * q.z_m;
      o.y_m = rot_[3] * q.x_m + rot_[4] * q.y_m + rot_[5] * q.z_m;
      o.z_m = rot_[6] * q.x_m + rot_[7] * q.y_m + rot_[8] * q.z_m;
    }
    in = std::span<const Point>(levelled_.data(), n);
  }
  const VirtualScan& vs = builder_.build(in);
  last_ = MotionEstimate{};
  last_.scan_points = vs.valid;
  if (!have_reference_) {
    last_.status = MotionStatus::First;
  } else {
    const std::size_t smaller = std::min(vs.valid, icp_.reference_size());
    last_.external_guess = guess != nullptr;
    const bool have_guess = guess != nullptr || have_velocity_;
    last_.icp = icp_.align(vs.xs(), vs.ys(), guess != nullptr ? *guess : have_velocity_ ? velocity_ : Pose2d{});
    const Pose2d& m = last_.icp.pose;
    // A scene that does not fix the translation along one direction (a corridor) takes the
    // guess's motion along it: believable only where there was a guess (identity is none).
    last_.unconstrained = last_.icp.status == Icp2dStatus::Unconstrained;
    const bool registered = last_.icp.status == Icp2dStatus::Converged ||
                            last_.icp.status == Icp2dStatus::MaxIterations ||
                            (last_.unconstrained && have_guess);
    const bool believable = std::hypot(m.x_m, m.y_m) <= config_.max_step_m &&
                            std::abs(m.yaw_rad) <= config_.max_step_deg * std::numbers::pi / 180.0 &&
                            last_.icp.rms_m <= config_.max_rms_m &&
                            static_cast<double>(last_.icp.matches) >=
                                config_.min_match_fraction * static_cast<double>(smaller);
    if (registered && believable) {
      last_.status = MotionStatus::Ok;
      last_.previous_from_current = m;
      velocity_ = m;
      have_velocity_ = true;
      ++matched_;
      if (last_.unconstrained) ++unconstrained_;
    } else {
      last_.status = MotionStatus::Lost;
      have_velocity_ = false;
      ++lost_;
    }
  }
  icp_.set_reference(vs.xs(), vs.ys());
  have_reference_ = true;
  return last_;
}

}  // namespace terraind::egomotion
