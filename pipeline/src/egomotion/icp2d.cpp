// 2D point-to-point ICP (thesis 4.5, eq. 4.8-4.11).
#include "terraind/pipeline/egomotion/icp2d.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>

namespace terraind::egomotion {

namespace {
/// The unit eigenvector of the smaller eigenvalue of the symmetric [xx xy; xy yy]: the larger's
/// lies at 0.5 atan2(2 xy, xx - yy), this one perpendicular to it (a scatter's normal, the weak
/// direction of sum n n^T).
void minor_axis(double xx, double xy, double yy, double& ux, double& uy) {
  const double a = 0.5 * std::atan2(2.0 * xy, xx - yy);
  ux = -std::sin(a);
  uy = std::cos(a);
}
}  // namespace

Pose2d compose(const Pose2d& a, const Pose2d& b) {
  const double c = std::cos(a.yaw_rad), s = std::sin(a.yaw_rad);
  return {a.x_m + c * b.x_m - s * b.y_m, a.y_m + s * b.x_m + c * b.y_m,
          std::remainder(a.yaw_rad + b.yaw_rad, 2.0 * M_PI)};
}

Pose2d inverse(const Pose2d& a) {
  const double c = std::cos(a.yaw_rad), s = std::sin(a.yaw_rad);
  return {-(c * a.x_m + s * a.y_m), -(-s * a.x_m + c * a.y_m), -a.yaw_rad};
}

Icp2d::Icp2d(const Icp2dConfig& config, std::size_t max_points)
    : config_(config), max_points_(max_points) {
  // Grid cells of the final correspondence distance: a query searches the block of cells
  // within its current distance, 3x3 once the distance has shrunk.
  cell_m_ = std::max(0.05, std::min(config.start_correspondence_m, config.end_correspondence_m));
  cells_ = std::max(1, static_cast<int>(std::ceil(2.0 * config.grid_extent_m / cell_m_)));
  ref_x_.reserve(max_points);
  ref_y_.reserve(max_points);
  cell_start_.assign(static_cast<std::size_t>(cells_) * static_cast<std::size_t>(cells_) + 1, 0);
  cell_points_.assign(max_points, 0);
  point_cell_.assign(max_points, -1);
  pair_p_.assign(max_points, Eigen::Vector2d::Zero());
  pair_q_.assign(max_points, Eigen::Vector2d::Zero());
  pair_ref_.assign(max_points, -1);
  ref_nx_.assign(max_points, 0.0F);
  ref_ny_.assign(max_points, 0.0F);
}

void Icp2d::compute_normals() {
  const std::size_t n = ref_x_.size();
  const auto k = static_cast<std::size_t>(std::max(1, config_.normal_neighbours));
  for (std::size_t i = 0; i < n; ++i) {
    // the entries next to i in scan order (a virtual scan is ordered by bearing) that lie near
    // it: a line through them; its normal is the scatter's smaller eigenvector
    const double xi = ref_x_[i], yi = ref_y_[i];
    // the bearings' spacing grows with the range: the radius with it (5 % of the range)
    const double r = std::max(config_.normal_radius_m, 0.05 * std::hypot(xi, yi));
    const double r2 = r * r;
    double sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0, syy = 0.0;
    int m = 0;
    const std::size_t lo = i >= k ? i - k : 0;
    const std::size_t hi = std::min(n - 1, i + k);
    for (std::size_t j = lo; j <= hi; ++j) {
      const double dx = static_cast<double>(ref_x_[j]) - xi, dy = static_cast<double>(ref_y_[j]) - yi;
      if (!(dx * dx + dy * dy <= r2)) continue;
      sx += dx;
      sy += dy;
      sxx += dx * dx;
      sxy += dx * dy;
      syy += dy * dy;
      ++m;
    }
    ref_nx_[i] = ref_ny_[i] = 0.0F;
    if (m < 3) continue;  // i and at least two others
    const double inv = 1.0 / m;
    const double cxx = sxx - sx * sx * inv, cxy = sxy - sx * sy * inv, cyy = syy - sy * sy * inv;
    double nx = 0.0, ny = 0.0;
    minor_axis(cxx, cxy, cyy, nx, ny);  // across the line the entries lie on
    ref_nx_[i] = static_cast<float>(nx);
    ref_ny_[i] = static_cast<float>(ny);
  }
}

void Icp2d::check_constraint(std::size_t pairs, const Pose2d& guess, Icp2dResult& res) const {
  double axx = 0.0, axy = 0.0, ayy = 0.0;
  for (std::size_t k = 0; k < pairs; ++k) {
    const auto i = static_cast<std::size_t>(pair_ref_[k]);
    const double nx = ref_nx_[i], ny = ref_ny_[i];
    if (nx == 0.0 && ny == 0.0) {
      // no surface around it (a trunk, a pole): a point, which fixes both directions
      axx += 1.0;
      ayy += 1.0;
      continue;
    }
    axx += nx * nx;
    axy += nx * ny;
    ayy += ny * ny;
  }
  // eigenvalues of the symmetric [axx axy; axy ayy]
  const double mean = 0.5 * (axx + ayy), d = std::hypot(0.5 * (axx - ayy), axy);
  const double hi = mean + d, lo = mean - d;
  res.constraint_ratio = hi > 0.0 ? std::max(lo, 0.0) / hi : 0.0;
  minor_axis(axx, axy, ayy, res.weak_x, res.weak_y);
  if (res.constraint_ratio >= config_.min_constraint_ratio) return;
  res.status = Icp2dStatus::Unconstrained;
  const double along = res.pose.x_m * res.weak_x + res.pose.y_m * res.weak_y;
  const double along_guess = guess.x_m * res.weak_x + guess.y_m * res.weak_y;
  res.pose.x_m += (along_guess - along) * res.weak_x;
  res.pose.y_m += (along_guess - along) * res.weak_y;
}

void Icp2d::set_reference(std::span<const float> x_m, std::span<const float> y_m) {
  const std::size_t n = std::min({x_m.size(), y_m.size(), max_points_});
  ref_x_.assign(x_m.begin(), x_m.begin() + static_cast<std::ptrdiff_t>(n));
  ref_y_.assign(y_m.begin(), y_m.begin() + static_cast<std::ptrdiff_t>(n));
  // Counting sort of the points into the grid cells.
  std::fill(cell_start_.begin(), cell_start_.end(), 0U);
  for (std::size_t i = 0; i < n; ++i) {
    const double fx = cell_coordinate(ref_x_[i]), fy = cell_coordinate(ref_y_[i]);
    point_cell_[i] = (fx >= 0.0 && fx < cells_ && fy >= 0.0 && fy < cells_)
                         ? static_cast<int>(fy) * cells_ + static_cast<int>(fx)
                         : -1;
    if (point_cell_[i] >= 0) ++cell_start_[static_cast<std::size_t>(point_cell_[i]) + 1];
  }
  for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
  // cell_start_[c] is now the first slot of cell c; fill, then shift back.
  for (std::size_t i = 0; i < n; ++i) {
    if (point_cell_[i] >= 0) cell_points_[cell_start_[static_cast<std::size_t>(point_cell_[i])]++] = static_cast<std::uint32_t>(i);
  }
  for (std::size_t c = cell_start_.size() - 1; c > 0; --c) cell_start_[c] = cell_start_[c - 1];
  cell_start_[0] = 0;
  compute_normals();
}

std::int32_t Icp2d::nearest(double x, double y, double radius, double& d2) const {
  const int ring = std::max(1, static_cast<int>(std::ceil(radius / cell_m_)));
  std::int32_t best = -1;
  double best_d2 = radius * radius;
  // Compared as doubles before they become ints: a point moved by a wild guess (or NaN) may
  // lie too far out for an int, and has no reference point within reach anyway.
  const double fx = cell_coordinate(x), fy = cell_coordinate(y);
  if (!(fx >= -ring && fx < cells_ + ring) || !(fy >= -ring && fy < cells_ + ring)) {
    d2 = best_d2;
    return best;
  }
  const int cx = static_cast<int>(fx), cy = static_cast<int>(fy);
  for (int gy = std::max(0, cy - ring); gy <= std::min(cells_ - 1, cy + ring); ++gy) {
    for (int gx = std::max(0, cx - ring); gx <= std::min(cells_ - 1, cx + ring); ++gx) {
      const auto c = static_cast<std::size_t>(gy * cells_ + gx);
      for (std::uint32_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
        const std::uint32_t i = cell_points_[k];
        const double dx = static_cast<double>(ref_x_[i]) - x, dy = static_cast<double>(ref_y_[i]) - y;
        const double e = dx * dx + dy * dy;
        if (e < best_d2) {
          best_d2 = e;
          best = static_cast<std::int32_t>(i);
        }
      }
    }
  }
  d2 = best_d2;
  return best;
}

Icp2dResult Icp2d::align(std::span<const float> x_m, std::span<const float> y_m, const Pose2d& guess) {
  Icp2dResult res;
  res.pose = guess;
  const std::size_t n = std::min({x_m.size(), y_m.size(), max_points_});
  double radius = config_.start_correspondence_m;
  for (int it = 0; it < config_.max_iterations; ++it) {
    res.iterations = it + 1;
    const double c = std::cos(res.pose.yaw_rad), s = std::sin(res.pose.yaw_rad);
    // Correspondences C of eq. 4.8: each current point Q_j, moved by the estimate, with its
    // nearest reference point P_i within the current distance.
    std::size_t m = 0;
    double sse = 0.0;
    Eigen::Vector2d p_mean = Eigen::Vector2d::Zero(), q_mean = Eigen::Vector2d::Zero();
    for (std::size_t j = 0; j < n; ++j) {
      const Eigen::Vector2d q(c * x_m[j] - s * y_m[j] + res.pose.x_m, s * x_m[j] + c * y_m[j] + res.pose.y_m);
      double d2 = 0.0;
      const std::int32_t i = nearest(q.x(), q.y(), radius, d2);
      if (i < 0) continue;
      pair_p_[m] = {ref_x_[static_cast<std::size_t>(i)], ref_y_[static_cast<std::size_t>(i)]};
      pair_q_[m] = q;
      pair_ref_[m] = i;
      p_mean += pair_p_[m];
      q_mean += q;
      sse += d2;
      ++m;
    }
    res.matches = m;
    res.rms_m = m > 0 ? std::sqrt(sse / static_cast<double>(m)) : 0.0;
    if (m < std::max<std::size_t>(config_.min_matches, 3)) {
      res.status = Icp2dStatus::TooFewMatches;
      res.pose = guess;
      return res;
    }
    // Eq. 4.10: the means; eq. 4.9: H = sum (P_i - P_mean)(Q_j - Q_mean)^T.
    p_mean /= static_cast<double>(m);
    q_mean /= static_cast<double>(m);
    Eigen::Matrix2d h = Eigen::Matrix2d::Zero();
    for (std::size_t k = 0; k < m; ++k) h += (pair_p_[k] - p_mean) * (pair_q_[k] - q_mean).transpose();
    // Eq. 4.11: with H = U S V^T as built above, R = U V^T maximises trace(R^T H) (the
    // thesis' R = V U^T is the same for H built as sum (Q - Q_mean)(P - P_mean)^T). A
    // reflection (det -1) is turned into the nearest rotation.
    const Eigen::JacobiSVD<Eigen::Matrix2d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Vector2d sv = svd.singularValues();
    if (!(sv(0) > 1e-9) || sv(1) < 1e-9 * sv(0)) {
      res.status = Icp2dStatus::Degenerate;
      return res;
    }
    Eigen::Matrix2d d = Eigen::Matrix2d::Identity();
    d(1, 1) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
    const Eigen::Matrix2d r = svd.matrixU() * d * svd.matrixV().transpose();
    const Eigen::Vector2d t = p_mean - r * q_mean;
    const Pose2d step{t.x(), t.y(), std::atan2(r(1, 0), r(0, 0))};
    res.pose = compose(step, res.pose);
    const bool small = std::hypot(step.x_m, step.y_m) < config_.converge_m && std::abs(step.yaw_rad) < config_.converge_rad;
    if (small && radius <= config_.end_correspondence_m) {
      res.status = Icp2dStatus::Converged;
      check_constraint(m, guess, res);
      return res;
    }
    radius = std::max(config_.end_correspondence_m, radius * config_.shrink);
    if (it + 1 == config_.max_iterations) {
      res.status = Icp2dStatus::MaxIterations;
      check_constraint(m, guess, res);
      return res;
    }
  }
  res.status = Icp2dStatus::MaxIterations;
  return res;
}

}  // namespace terraind::egomotion
