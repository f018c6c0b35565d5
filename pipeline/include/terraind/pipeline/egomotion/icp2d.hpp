// 2D ICP between two virtual scans (thesis 4.5, eq. 4.8-4.11): refines the EKF's guess of the
// motion between two scans. Point to point, correspondences by nearest neighbour (a uniform
// grid over the reference scan, built once per reference), the transform of each iteration
// by the SVD of the correlation matrix, and a correspondence distance that shrinks as the
// alignment converges.
//
// Point to point (the thesis' choice): on walls sampled at regular spacing the pairs can
// slide along the walls, so the result may stall within about a sample spacing of the true
// motion; real scans are not sampled on a lattice (tests: Egomotion.*).
//
// Degeneracy: a scene whose surfaces all face one way (one straight wall, a corridor between
// walls or hedges) fixes the rotation and the translation across it, but not along it: the
// pairs slide, and the fit is as good at any offset along the walls. After the last iteration
// the matched pairs' reference normals (a line fitted to the neighbouring entries of the
// reference scan) give A = sum n n^T (an isolated point adds the identity); where its
// smaller eigenvalue is below
// min_constraint_ratio of the larger, the result is `Unconstrained`: the translation along the
// weak direction is the guess's (whatever the pairs said there), across it the registration's.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace terraind::egomotion {

/// A planar rigid transform: a point q maps to R(yaw) q + (x, y).
struct Pose2d {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

/// Composition a * b (apply b, then a).
[[nodiscard]] Pose2d compose(const Pose2d& a, const Pose2d& b);
[[nodiscard]] Pose2d inverse(const Pose2d& a);

struct Icp2dConfig {
  int max_iterations = 100;
  /// Pairs further apart than this are not correspondences: first at start_correspondence_m,
  /// then shrinking by `shrink` per iteration down to end_correspondence_m.
  double start_correspondence_m = 3.0;
  double end_correspondence_m = 0.5;
  double shrink = 0.8;
  /// Converged when an iteration moves less than this (and the distance has shrunk fully).
  double converge_m = 1e-5;
  double converge_rad = 1e-6;
  /// Fewer correspondences than this: the result is not trusted (Status::TooFewMatches).
  std::size_t min_matches = 30;
  double grid_extent_m = 80.0;  ///< reference points beyond +- this are not indexed
  /// A = sum n n^T of the matched pairs' reference normals: lambda_min / lambda_max below this
  /// is a scene that does not fix the translation in one direction (Status::Unconstrained).
  double min_constraint_ratio = 0.15;
  /// Reference normals: a line fitted to the entries within this distance (or 5 % of the
  /// range, where more) of each one, up to normal_neighbours on either side in scan order;
  /// fewer than 2 others: no normal, a point (a trunk, a pole), which fixes both directions.
  double normal_radius_m = 0.6;
  int normal_neighbours = 3;
};

enum class Icp2dStatus : std::uint8_t {
  Converged,
  MaxIterations,   ///< the estimate after the last iteration; usable, but check rms_m
  TooFewMatches,   ///< fewer than min_matches correspondences: keep the guess
  Degenerate,      ///< the points do not fix a rotation (all on one line or one spot)
  /// Converged or ran out of iterations, but the surfaces do not fix the translation along
  /// `weak_*`: the pose's translation along it is the guess's (Icp2dConfig::min_constraint_ratio).
  Unconstrained,
};

struct Icp2dResult {
  Pose2d pose;                 ///< maps current-scan points into the reference scan's frame
  Icp2dStatus status = Icp2dStatus::TooFewMatches;
  int iterations = 0;
  std::size_t matches = 0;     ///< correspondences in the last iteration
  double rms_m = 0.0;          ///< their root mean square distance (before the last step)
  /// lambda_min / lambda_max of sum n n^T over the last iteration's pairs with a reference
  /// normal (0 when none has one), and the unit eigenvector of lambda_min.
  double constraint_ratio = 0.0;
  double weak_x = 1.0, weak_y = 0.0;
};

/// Holds a reference point set and aligns others to it. Storage is allocated once for up to
/// `max_points` points per set; larger sets are cut there.
class Icp2d {
 public:
  Icp2d(const Icp2dConfig& config, std::size_t max_points);

  /// P in eq. 4.8: the previous scan's points.
  void set_reference(std::span<const float> x_m, std::span<const float> y_m);
  /// Finds (R, t) minimising eq. 4.8, sum |P_i - (R Q_j + t)|^2 over the nearest-neighbour
  /// pairs, starting from `guess` (the EKF's prediction; identity without one).
  [[nodiscard]] Icp2dResult align(std::span<const float> x_m, std::span<const float> y_m, const Pose2d& guess);

  [[nodiscard]] std::size_t reference_size() const { return ref_x_.size(); }

 private:
  /// Nearest reference point to (x, y) within `radius`; -1 when none.
  [[nodiscard]] std::int32_t nearest(double x, double y, double radius, double& d2) const;
  /// The search grid's cell coordinate of an x or y, floored, as a double (NaN stays NaN).
  [[nodiscard]] double cell_coordinate(double v) const { return std::floor((v + config_.grid_extent_m) / cell_m_); }

  Icp2dConfig config_;
  std::size_t max_points_;
  double cell_m_ = 0.0;
  int cells_ = 0;
  std::vector<float> ref_x_, ref_y_;
  std::vector<std::uint32_t> cell_start_;  ///< cells + 1 offsets into cell_points_
  std::vector<std::uint32_t> cell_points_;
  std::vector<std::int32_t> point_cell_;
  std::vector<Eigen::Vector2d> pair_p_, pair_q_;  ///< the matched pairs of an iteration
  std::vector<std::int32_t> pair_ref_;             ///< ... their reference points
  std::vector<float> ref_nx_, ref_ny_;             ///< unit normals of the reference (0, 0: none)
  /// Measures the last pairs' constraint (constraint_ratio, weak_*) and, below the ratio, puts
  /// the guess's translation along the weak direction into res.pose.
  void check_constraint(std::size_t pairs, const Pose2d& guess, Icp2dResult& res) const;
  void compute_normals();
};

}  // namespace terraind::egomotion
