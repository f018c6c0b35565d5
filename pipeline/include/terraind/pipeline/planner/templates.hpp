// Spline templates (thesis 4.7): feasible trajectories precomputed at start-up for a robot
// (wheelbase, width, length, maximum steering angle, safety distance d), about 30 per speed
// band for three bands, each with the grid cells its corridor covers. At run time only those
// cells are inspected ("runtime usage is reduced to efficient terrain cell inspections").
//
// Each template is a clothoid entry followed by a circular arc: the curvature ramps linearly
// from 0 to kappa over the first `ramp_fraction` of its length (the steering actuator's finite
// rate), then stays at kappa. kappa is bounded by the bicycle model, |kappa| <= tan(delta_max)/L,
// and for faster bands by the lateral acceleration, |kappa| <= a_lat / v^2.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "terraind/pipeline/terrain.hpp"

namespace terraind::planner {

struct RobotParams {
  double wheelbase_m = 2.7;
  double width_m = 1.8;
  double length_m = 4.5;
  double max_steering_deg = 30.0;
  double safety_distance_m = 0.5;  ///< d: corridor half-width = width/2 + d
};

struct SpeedBand {
  double speed_mps = 1.5;
  double length_m = 8.0;  ///< template length (the planning step of this band)
};

inline constexpr int kNumBands = 3;

struct TemplateParams {
  RobotParams robot;
  std::array<SpeedBand, kNumBands> bands{{{1.5, 8.0}, {3.0, 12.0}, {5.0, 18.0}}};
  int templates_per_band = 31;          ///< odd: one straight template
  double max_lateral_accel_mps2 = 2.0;  ///< bounds curvature of the faster bands
  double ramp_fraction = 0.3;           ///< share of the length spent ramping the curvature
  double sample_step_m = 0.1;           ///< centre-line sampling for the corridor raster
  /// Centre-line poses kept for the moving-object test (Planner, MovingObstacle), this far
  /// apart along the path: well under the robot's covering circles' radius.
  double pose_step_m = 0.5;
  int heading_bins = 36;                ///< start headings of chained (second-level) templates
  /// First-level corridors leave out the cells the robot stands on now and those beside it
  /// inside the safety margin (centre within |x| <= length/2 of the sensor, square reaching
  /// into |y| < width/2 + d, the corridor's own covering rule): the robot is already there, no
  /// template can take it away from an obstacle beside it, and a roof-mounted lidar cannot see
  /// them (blind zone), so their labels come from filling.
  bool skip_start_footprint = true;
};

/// Offset of a cell from the cell a template starts in.
struct CellOffset {
  std::int16_t dx = 0;
  std::int16_t dy = 0;
};

struct Pose2 {
  double x_m = 0.0;
  double y_m = 0.0;
  double heading_rad = 0.0;
};

/// A pose on a template's centre line at arc length s from its start (template frame).
struct PathPose {
  float x_m = 0.0F;
  float y_m = 0.0F;
  float heading_rad = 0.0F;
  float s_m = 0.0F;
};

struct SplineTemplate {
  int band = 0;
  int index_in_band = 0;
  double curvature_1pm = 0.0;   ///< final curvature kappa (1/m), left positive
  double steering_deg = 0.0;    ///< front-wheel angle commanded for it: atan(L * kappa)
  double length_m = 0.0;
  Pose2 end;                    ///< end pose relative to the start, heading 0 along +x
};

class TemplateSet {
 public:
  /// Precomputes every template and its corridors: the first-level ones from the sensor's
  /// exact position in `grid`, the chained ones for each start heading bin from a cell centre.
  TemplateSet(const TemplateParams& params, const GridGeometry& grid);

  [[nodiscard]] int size() const { return static_cast<int>(templates_.size()); }
  [[nodiscard]] int per_band() const { return params_.templates_per_band; }
  [[nodiscard]] const SplineTemplate& at(int i) const { return templates_[static_cast<std::size_t>(i)]; }
  [[nodiscard]] const TemplateParams& params() const { return params_; }
  [[nodiscard]] double corridor_half_width_m() const { return half_width_m_; }
  [[nodiscard]] int heading_bins() const { return params_.heading_bins; }
  [[nodiscard]] int heading_bin(double heading_rad) const;
  [[nodiscard]] double bin_heading_rad(int bin) const;

  /// First level: absolute cell indices (iy * cells + ix) of the corridor of template `t`
  /// starting at the sensor, heading +x; -1 for cells outside the grid.
  [[nodiscard]] std::span<const std::int32_t> first_corridor(int t) const;
  [[nodiscard]] std::span<const std::int32_t> first_centerline(int t) const;
  /// Chained: corridor / centre-line cell offsets of template `t` starting at a cell centre
  /// with heading bin `bin`.
  [[nodiscard]] std::span<const CellOffset> chained_corridor(int t, int bin) const;
  [[nodiscard]] std::span<const CellOffset> chained_centerline(int t, int bin) const;
  /// Centre-line poses of template `t` from its start (s = 0) to its end, pose_step_m apart,
  /// in the template's own frame (start at the origin, heading +x).
  [[nodiscard]] std::span<const PathPose> path_poses(int t) const;
  /// End pose of template `t` started at the origin with heading `heading_rad`.
  [[nodiscard]] Pose2 end_pose(int t, double heading_rad) const;
  /// Total number of stored corridor cells (memory, tests).
  [[nodiscard]] std::size_t stored_cells() const { return first_cells_.size() + chained_cells_.size(); }

 private:
  struct Range {
    std::uint32_t begin = 0;
    std::uint32_t count = 0;
  };
  TemplateParams params_;
  GridGeometry grid_;
  double half_width_m_ = 0.0;
  std::vector<SplineTemplate> templates_;
  std::vector<std::int32_t> first_cells_;
  std::vector<Range> first_corridor_, first_center_;
  std::vector<CellOffset> chained_cells_;
  std::vector<Range> chained_corridor_, chained_center_;  ///< [t * bins + bin]
  std::vector<PathPose> poses_;
  std::vector<Range> pose_ranges_;
};

}  // namespace terraind::planner
