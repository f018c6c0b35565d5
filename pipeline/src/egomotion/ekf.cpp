// Egomotion EKF (thesis 4.5, eq. 4.6-4.7).
#include "terraind/pipeline/egomotion/ekf.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace terraind::egomotion {
namespace {

double wrap(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

/// Chi-square quantiles at p = 0.999 for 1, 2 and 3 degrees of freedom.
constexpr std::array<double, 4> kGate = {0.0, 10.828, 13.816, 16.266};

constexpr double kInitialPositionSigmaM = 1e4;  // before the first fix: anywhere near
constexpr double kInitialAngleSigmaRad = std::numbers::pi;

/// |v| <= limit, and so finite (false for NaN and infinities).
bool within(double v, double limit) { return std::abs(v) <= limit; }

}  // namespace

const char* to_string(EkfStatus s) {
  switch (s) {
    case EkfStatus::Accepted: return "accepted";
    case EkfStatus::Reinitialised: return "reinitialised";
    case EkfStatus::Gated: return "gated";
    case EkfStatus::Stale: return "stale";
    case EkfStatus::Invalid: return "invalid";
  }
  return "?";
}

namespace {

template <typename Counts>  // EkfInputCounts, const or not
auto& outcome(Counts& c, EkfStatus s) {
  switch (s) {
    case EkfStatus::Accepted: return c.accepted;
    case EkfStatus::Reinitialised: return c.reinitialised;
    case EkfStatus::Gated: return c.gated;
    case EkfStatus::Stale: return c.stale;
    case EkfStatus::Invalid: break;
  }
  return c.invalid;
}

}  // namespace

std::uint64_t& EkfInputCounts::of(EkfStatus s) { return outcome(*this, s); }
std::uint64_t EkfInputCounts::of(EkfStatus s) const { return outcome(*this, s); }

const char* to_string(EkfInput k) {
  switch (k) {
    case EkfInput::Rates: return "rates";
    case EkfInput::Speed: return "speed";
    case EkfInput::Attitude: return "attitude";
    case EkfInput::Course: return "course";
    case EkfInput::Position: return "position";
    case EkfInput::kCount: break;
  }
  return "?";
}

Eigen::Vector3d euler_rates(double roll_rad, double pitch_rad, const Eigen::Vector3d& w) {
  const double sr = std::sin(roll_rad), cr = std::cos(roll_rad);
  const double cp = std::cos(pitch_rad), tp = std::tan(pitch_rad);
  const double turn = sr * w.y() + cr * w.z();  // the body rates' part about the level axes
  return {w.x() + tp * turn, cr * w.y() - sr * w.z(), turn / cp};
}

Pose2d sensor_motion(const Pose2d& previous_vehicle, const Pose2d& current_vehicle, const Pose2d& mount) {
  const Pose2d vehicle = compose(inverse(previous_vehicle), current_vehicle);
  return compose(inverse(mount), compose(vehicle, mount));
}

Ekf::Ekf(const EkfConfig& config) : config_(config) { reset(); }

void Ekf::reset() {
  x_.setZero();
  p_.setZero();
  for (int i : {kX, kY, kZ}) p_(i, i) = kInitialPositionSigmaM * kInitialPositionSigmaM;
  p_(kV, kV) = config_.initial_speed_sigma_mps * config_.initial_speed_sigma_mps;
  for (int i : {kRoll, kPitch, kYaw}) p_(i, i) = kInitialAngleSigmaRad * kInitialAngleSigmaRad;
  t_ns_ = 0;
  odometry_ = Pose2d{};
  started_ = position_known_ = speed_known_ = tilt_known_ = yaw_known_ = false;
  fixes_ = 0;
  omega_.setZero();
  omega_t_ns_ = 0;
  have_omega_ = false;
  refused_in_a_row_.fill(0);
  // counts_ are kept: they count over the filter's life, across resets.
}

bool Ekf::sigma_ok(double sigma) const { return sigma > 0.0 && sigma <= config_.max_sigma; }

EkfStatus Ekf::advance(std::int64_t t_ns) {
  if (!started_) {
    started_ = true;
    t_ns_ = t_ns;
    return EkfStatus::Accepted;
  }
  if (t_ns < t_ns_) return EkfStatus::Stale;
  if (restarts_at(t_ns)) {
    reset();  // too long silent: start again from this input
    ++restarts_;
    started_ = true;
    t_ns_ = t_ns;
    return EkfStatus::Accepted;
  }
  if (t_ns > t_ns_) {
    if (have_omega_) {
      // The rates hold until rate_timeout_s after their sample, no further.
      const std::int64_t hold_end = omega_t_ns_ + static_cast<std::int64_t>(config_.rate_timeout_s * 1e9);
      if (t_ns <= hold_end) {
        predict(static_cast<double>(t_ns - t_ns_) * 1e-9);
        t_ns_ = t_ns;
        return EkfStatus::Accepted;
      }
      if (hold_end > t_ns_) {
        predict(static_cast<double>(hold_end - t_ns_) * 1e-9);
        t_ns_ = hold_end;
      }
      omega_.setZero();
      have_omega_ = false;
    }
    predict(static_cast<double>(t_ns - t_ns_) * 1e-9);
    t_ns_ = t_ns;
  }
  return EkfStatus::Accepted;
}

EkfStatus Ekf::predict_to(std::int64_t t_ns) { return advance(t_ns); }

void Ekf::predict(double dt) {
  const double roll = x_[kRoll], pitch = std::clamp(x_[kPitch], -config_.max_pitch_rad, config_.max_pitch_rad);
  const double v = x_[kV];
  const Eigen::Vector3d ar = have_omega_ ? euler_rates(roll, pitch, omega_) : Eigen::Vector3d::Zero();

  // Eq. 4.7, with the angles of the middle of the step for the position (second order in dt
  // on a turn, where eq. 4.7's angles of the step's start are first order). REP-103 body
  // axes: a positive pitch lowers the nose, so the height changes by -v dt sin(pitch) (the
  // thesis' nose-up pitch gives its +sin).
  const double pm = pitch + 0.5 * dt * ar.y(), ym = x_[kYaw] + 0.5 * dt * ar.z();
  const double sp = std::sin(pm), cp = std::cos(pm), sy = std::sin(ym), cy = std::cos(ym);
  const Eigen::Vector3d d(cp * cy, cp * sy, -sp);

  EkfCovariance f = EkfCovariance::Identity();
  f.block<3, 1>(kX, kV) = dt * d;
  f.block<3, 1>(kX, kPitch) = v * dt * Eigen::Vector3d(-sp * cy, -sp * sy, -cp);
  f.block<3, 1>(kX, kYaw) = v * dt * Eigen::Vector3d(-cp * sy, cp * cy, 0.0);
  if (have_omega_) {
    // d(euler_rates)/d(roll, pitch).
    const double sr = std::sin(roll), cr = std::cos(roll);
    const double c = std::cos(pitch), t = std::tan(pitch);
    const double turn = sr * omega_.y() + cr * omega_.z();
    const double dturn = cr * omega_.y() - sr * omega_.z();  // d turn / d roll
    f(kRoll, kRoll) += dt * t * dturn;
    f(kRoll, kPitch) += dt * turn / (c * c);
    f(kPitch, kRoll) += dt * (-turn);
    f(kYaw, kRoll) += dt * dturn / c;
    f(kYaw, kPitch) += dt * turn * t / c;
  }

  x_.segment<3>(kX) += v * dt * d;
  x_.segment<3>(kRoll) += dt * ar;
  wrap_angles();
  // The same step on the odometry: its own heading, turned by the rates alone.
  const double om = odometry_.yaw_rad + 0.5 * dt * ar.z();
  odometry_.x_m += v * dt * cp * std::cos(om);
  odometry_.y_m += v * dt * cp * std::sin(om);
  odometry_.yaw_rad = wrap(odometry_.yaw_rad + dt * ar.z());

  EkfCovariance q = EkfCovariance::Zero();
  const double qp = config_.position_noise_m * config_.position_noise_m * dt;
  q(kX, kX) = q(kY, kY) = q(kZ, kZ) = qp;
  q(kV, kV) = config_.accel_noise_mps2 * config_.accel_noise_mps2 * dt;
  if (have_omega_) {
    // The gyro's white noise through the same kinematics as the rates.
    Eigen::Matrix3d t;
    t.col(0) = euler_rates(roll, pitch, Eigen::Vector3d::UnitX());
    t.col(1) = euler_rates(roll, pitch, Eigen::Vector3d::UnitY());
    t.col(2) = euler_rates(roll, pitch, Eigen::Vector3d::UnitZ());
    q.block<3, 3>(kRoll, kRoll) = config_.gyro_noise_rad_s * config_.gyro_noise_rad_s * dt * t * t.transpose();
  } else {
    const double tilt = config_.unmeasured_tilt_rate_rad_s, turn = config_.unmeasured_turn_rate_rad_s;
    q(kRoll, kRoll) = q(kPitch, kPitch) = tilt * tilt * dt;
    q(kYaw, kYaw) = turn * turn * dt;
  }
  p_ = f * p_ * f.transpose() + q;
  p_ = (0.5 * (p_ + p_.transpose())).eval();  // eval: p_ is read while written (aliasing)
}

void Ekf::wrap_angles() {
  x_[kRoll] = wrap(x_[kRoll]);
  x_[kYaw] = wrap(x_[kYaw]);
}

template <int M>
void Ekf::initialise(const std::array<int, static_cast<std::size_t>(M)>& idx, const Eigen::Matrix<double, M, 1>& z,
                     const Eigen::Matrix<double, M, 1>& sigma) {
  for (int m = 0; m < M; ++m) {
    const int i = idx[static_cast<std::size_t>(m)];
    x_[i] = z[m];
    p_.row(i).setZero();
    p_.col(i).setZero();
    p_(i, i) = sigma[m] * sigma[m];
  }
  wrap_angles();
}

template <int M>
EkfStatus Ekf::measure(EkfInput kind, const std::array<int, static_cast<std::size_t>(M)>& idx, const Eigen::Matrix<double, M, 1>& z,
                       const Eigen::Matrix<double, M, 1>& sigma, bool known) {
  if (!known) {
    initialise<M>(idx, z, sigma);
    return EkfStatus::Accepted;
  }
  Eigen::Matrix<double, M, kStateSize> h = Eigen::Matrix<double, M, kStateSize>::Zero();
  Eigen::Matrix<double, M, 1> y;
  for (int m = 0; m < M; ++m) {
    const int i = idx[static_cast<std::size_t>(m)];
    h(m, i) = 1.0;
    y[m] = z[m] - x_[i];
    if (i == kRoll || i == kYaw) y[m] = wrap(y[m]);  // the short way round
  }
  const Eigen::Matrix<double, M, M> r = sigma.cwiseProduct(sigma).asDiagonal();
  const Eigen::Matrix<double, M, M> s = h * p_ * h.transpose() + r;
  const Eigen::LDLT<Eigen::Matrix<double, M, M>> ldlt(s);
  const double d2 = y.dot(ldlt.solve(y));
  int& refused = refused_in_a_row_[static_cast<std::size_t>(kind)];
  if (!(d2 <= kGate[M])) {
    if (++refused < config_.reinitialise_after) return EkfStatus::Gated;
    refused = 0;
    initialise<M>(idx, z, sigma);
    return EkfStatus::Reinitialised;
  }
  refused = 0;
  const Eigen::Matrix<double, kStateSize, M> k = ldlt.solve(h * p_).transpose();  // P H^T S^-1
  x_ += k * y;
  wrap_angles();
  const EkfCovariance a = EkfCovariance::Identity() - k * h;
  p_ = a * p_ * a.transpose() + k * r * k.transpose();  // Joseph form: stays symmetric, positive
  p_ = (0.5 * (p_ + p_.transpose())).eval();  // eval: p_ is read while written (aliasing)
  return EkfStatus::Accepted;
}

EkfStatus Ekf::rates(std::int64_t t_ns, const Eigen::Vector3d& w) {
  if (!w.allFinite() || w.cwiseAbs().maxCoeff() > config_.max_rate_rad_s) return count(EkfInput::Rates, EkfStatus::Invalid);
  const EkfStatus s = advance(t_ns);
  if (s != EkfStatus::Accepted) return count(EkfInput::Rates, s);
  omega_ = w;
  omega_t_ns_ = t_ns;
  have_omega_ = true;
  return count(EkfInput::Rates, EkfStatus::Accepted);
}

EkfStatus Ekf::scalar(EkfInput kind, int index, std::int64_t t_ns, double z, double sigma, bool& known) {
  const double limit = index == kV ? config_.max_speed_mps : 4.0 * std::numbers::pi;
  if (!within(z, limit) || !sigma_ok(sigma)) return count(kind, EkfStatus::Invalid);
  const EkfStatus s = advance(t_ns);
  if (s != EkfStatus::Accepted) return count(kind, s);
  const EkfStatus out =
      measure<1>(kind, {index}, Eigen::Matrix<double, 1, 1>(z), Eigen::Matrix<double, 1, 1>(sigma), known);
  known = true;
  return count(kind, out);
}

EkfStatus Ekf::speed(std::int64_t t_ns, double v, double sigma) {
  return scalar(EkfInput::Speed, kV, t_ns, v, sigma, speed_known_);
}

EkfStatus Ekf::attitude(std::int64_t t_ns, double roll, double pitch, double yaw, double sigma_tilt,
                        double sigma_yaw) {
  const bool use_yaw = sigma_yaw > 0.0;
  constexpr double kTurns = 4.0 * std::numbers::pi;  // an angle given as more than two turns is not one
  if (!within(roll, kTurns) || !within(pitch, config_.max_pitch_rad) || !sigma_ok(sigma_tilt) ||
      (use_yaw && (!within(yaw, kTurns) || !sigma_ok(sigma_yaw)))) {
    return count(EkfInput::Attitude, EkfStatus::Invalid);
  }
  const EkfStatus s = advance(t_ns);
  if (s != EkfStatus::Accepted) return count(EkfInput::Attitude, s);
  EkfStatus out = EkfStatus::Accepted;
  if (use_yaw) {
    out = measure<3>(EkfInput::Attitude, {kRoll, kPitch, kYaw}, Eigen::Vector3d(roll, pitch, yaw),
                     Eigen::Vector3d(sigma_tilt, sigma_tilt, sigma_yaw), tilt_known_ && yaw_known_);
    tilt_known_ = yaw_known_ = true;
  } else {
    out = measure<2>(EkfInput::Attitude, {kRoll, kPitch}, Eigen::Vector2d(roll, pitch),
                     Eigen::Vector2d(sigma_tilt, sigma_tilt), tilt_known_);
    tilt_known_ = true;
  }
  return count(EkfInput::Attitude, out);
}

EkfStatus Ekf::course(std::int64_t t_ns, double yaw, double sigma) {
  return scalar(EkfInput::Course, kYaw, t_ns, yaw, sigma, yaw_known_);
}

EkfStatus Ekf::position(std::int64_t t_ns, const Eigen::Vector3d& p, double sigma_h, double sigma_v) {
  const bool use_z = sigma_v > 0.0;
  const double lim = config_.max_position_m;
  if (!within(p.x(), lim) || !within(p.y(), lim) || !sigma_ok(sigma_h) ||
      (use_z && (!within(p.z(), lim) || !sigma_ok(sigma_v)))) {
    return count(EkfInput::Position, EkfStatus::Invalid);
  }
  const EkfStatus s = advance(t_ns);
  if (s != EkfStatus::Accepted) return count(EkfInput::Position, s);
  const EkfStatus out =
      use_z ? measure<3>(EkfInput::Position, {kX, kY, kZ}, p, Eigen::Vector3d(sigma_h, sigma_h, sigma_v),
                         position_known_)
            : measure<2>(EkfInput::Position, {kX, kY}, Eigen::Vector2d(p.x(), p.y()),
                         Eigen::Vector2d(sigma_h, sigma_h), position_known_);
  position_known_ = true;
  if (out != EkfStatus::Gated) ++fixes_;
  return count(EkfInput::Position, out);
}

}  // namespace terraind::egomotion
