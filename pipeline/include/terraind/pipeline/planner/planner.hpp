// Spline-template planner over the classified grid (thesis 4.7).
//
// Per plan:
//  1. cost-to-go: Dijkstra over the grid from the goal (a cell, or for a heading or a point
//     outside the grid the border cells, seeded with the straight-line cost beyond the border);
//     Street, Rough and Unknown cells cost cost_street < cost_rough < cost_unknown per metre,
//     Obstacle cells grown by half the robot width are impassable;
//  2. first-level templates from the sensor: admissible when no corridor cell is Obstacle
//     and no more than max_unknown_share of them is Unknown (cells outside the grid count as
//     Unknown); cost = terrain along the corridor + cost-to-go
//     from the end pose + smoothness w.r.t. the last steering command + a penalty per speed
//     band below the fastest;
//  3. the best `chain_candidates` are chained with a second template of their band from their
//     end pose (the thesis' "each spline template can be connected to another"); their cost
//     becomes the best chain's;
//  4. the cheapest wins: speed of its band, its steering angle, mode drive. None admissible:
//     mode stop.
// (With moving objects, a template that passes one within clearance_m costs more.)
// Moving objects (thesis 3.2: the planner "regards static obstacles and the terrain surface
// as well as trajectories of other dynamic obstacles"): with PlanRequest::moving given, a
// template (first-level or chained) is also refused when the robot, driving it at its band's
// speed, would come within its corridor's margin of a moving object's predicted place at
// about the same time (MovingParams). The objects move on at constant velocity up to the
// prediction horizon; each is covered by circles along its length, swept over the time window
// around the robot's passage and grown with the uncertainty of its predicted position. The
// robot is covered likewise, by circles along its length widened by the safety distance d.
// A follower does not count: an object now behind the robot in its lane, closing in along the
// robot's heading faster than a template's speed, is the follower's to avoid on that template
// (stopping for it would only make things worse). One overtaking in the next lane counts.
// Everything is preallocated in the constructor; plan() does not allocate.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "terraind/pipeline/planner/goal.hpp"
#include "terraind/pipeline/planner/templates.hpp"
#include "terraind/pipeline/terrain.hpp"
#include "terraind/pipeline/vehicle/frames.hpp"

namespace terraind::planner {

/// A moving object the planner keeps clear of: the plan's grid frame (sensor-centred,
/// levelled, x forward) at the scan's time; it moves on at constant velocity. The caller
/// converts the tracker's moving tracks (tracking::Tracker) into these.
struct MovingObstacle {
  double x_m = 0.0;
  double y_m = 0.0;
  double vx_mps = 0.0;
  double vy_mps = 0.0;
  double yaw_rad = 0.0;             ///< the box's orientation
  double length_m = 0.0;            ///< along yaw; a cylinder's diameter
  double width_m = 0.0;
  bool cylinder = false;            ///< pedestrians: a cylinder of diameter length_m
  double position_sigma_m = 0.0;    ///< standard deviation of the position estimate now
  double velocity_sigma_mps = 0.0;  ///< ... of the velocity estimate
  double accel_sigma_mps2 = 0.0;    ///< unmodelled acceleration (the tracker's process noise)
};

inline constexpr int kMaxMovingObstacles = 64;   ///< more are left out and counted
inline constexpr int kMaxObstacleCircles = 8;    ///< covering circles per object

struct MovingParams {
  bool enabled = true;
  /// Predictions are used this far ahead only (the tracker's MaxPrediction, thesis 6.1).
  double horizon_s = 3.0;
  /// The robot's passage and the object's are kept this far apart in time: the object is
  /// swept over [t - margin, t + margin] around the time t the robot reaches a pose.
  double time_margin_s = 0.5;
  /// The object's circles grow by this many standard deviations of its predicted position:
  /// sqrt(sigma_p^2 + (sigma_v tau)^2 + (sigma_a tau^2 / 2)^2) at tau ahead. 0: the predicted
  /// boxes alone (a young false track, uncertain by metres per second, would otherwise stop the
  /// robot; docs/tracking.md "The planner").
  double sigmas = 0.0;
  /// A template that passes moving objects closer than this (beyond the reach that would
  /// refuse it, which holds the corridor's margin d) costs more: at each of its poses the
  /// smallest gap g adds 1 - g / clearance_m, and the mean over its poses times clearance_cost
  /// goes into its cost. Of two templates the planner then takes the one that gives the object
  /// the wider berth for longer, unless the terrain or the goal says otherwise. 0: no such cost.
  double clearance_m = 2.0;
  double clearance_cost = 10.0;  ///< a whole template at a gap of 0 (a metre of Street costs 1)
};

struct PlannerParams {
  TemplateParams templates;
  double cost_street = 1.0;    ///< per metre driven on Street
  double cost_rough = 3.0;     ///< per metre on Rough
  double cost_unknown = 6.0;   ///< per metre on Unknown (and beyond the grid)
  /// A first-level template whose corridor has more than this share of Unknown cells (or
  /// cells beyond the grid) is not admissible: a path through what the sensor does not see is
  /// no path, and a blind or covered lidar (a grid of Unknown) must stop the vehicle, not send
  /// it slowly into the unseen. 1: Unknown never refuses a template.
  double max_unknown_share = 0.5;
  double smoothness_per_deg = 0.1;    ///< cost per degree of change from the last steering
  double band_penalty = 2.0;          ///< cost per speed band below the fastest
  /// A band is allowed only when the corridor's mean cell cost stays at or below this
  /// (index = band; fast bands need mostly Street).
  std::array<double, kNumBands> band_max_mean_cost{{1e9, 2.5, 1.5}};
  int chain_candidates = 8;
  double dead_end_penalty = 200.0;    ///< a first template without admissible continuation
  double unreachable_cost = 1000.0;   ///< cost-to-go of a cell the goal search never reached
  MovingParams moving;
};

struct PlanRequest {
  Goal goal;
  double last_steering_deg = 0.0;  ///< the steering commanded last (smoothness)
  int current_band = 0;            ///< band of the current speed; at most one band faster per plan
  /// Moving objects to keep clear of (MovingParams); at most kMaxMovingObstacles are used.
  std::span<const MovingObstacle> moving{};
};

inline constexpr int kMaxPathCells = 1024;

struct PlanResult {
  bool ok = false;                  ///< an admissible template was found
  vehicle::DriveMode mode = vehicle::DriveMode::Stop;
  double speed_mps = 0.0;
  double steering_deg = 0.0;
  double curvature_1pm = 0.0;
  int template_index = -1;          ///< first-level template (global index)
  int chained_index = -1;           ///< second template of the chain, -1 none
  int band = -1;
  double cost = 0.0;
  int admissible = 0;               ///< first-level templates that were admissible
  int moving_used = 0;              ///< moving objects taken into account
  int moving_ignored = 0;           ///< beyond kMaxMovingObstacles or not finite: left out
  /// First-level templates free of Obstacle cells but refused for a moving object's path
  /// (not counted in `admissible`).
  int moving_refused = 0;
  /// First-level templates free of Obstacle cells but refused because more than
  /// max_unknown_share of their corridor is Unknown (not counted in `admissible`).
  int unseen_refused = 0;
  int path_len = 0;                 ///< path_cells used: centre-line cells of the chain
  std::array<std::int32_t, kMaxPathCells> path_cells{};  ///< iy * cells + ix
};

class Planner {
 public:
  Planner(const PlannerParams& params, const GridGeometry& grid);

  /// Plans on `grid` (must have the geometry given at construction). No allocation.
  void plan(const LabelGrid& grid, const PlanRequest& req, PlanResult& out);

  /// Whether first-level template `t` is admissible on `grid` (no Obstacle in its corridor,
  /// and no more than max_unknown_share of it Unknown).
  [[nodiscard]] bool admissible(const LabelGrid& grid, int t) const;

  /// Whether first-level template `t`, driven from the sensor at its band's speed, meets one
  /// of `moving` (the test plan() makes; tests). No allocation.
  [[nodiscard]] bool meets_moving(int t, std::span<const MovingObstacle> moving);
  /// How close it passes them (MovingParams::clearance_m): the mean over its poses of
  /// 1 - gap / clearance_m where the gap is under clearance_m, in [0, 1]; -1 where it meets
  /// one. No allocation.
  [[nodiscard]] double moving_closeness(int t, std::span<const MovingObstacle> moving);

  [[nodiscard]] const TemplateSet& templates() const { return templates_; }
  /// The robot's covering circles (along its length, centre offsets) and their radius with
  /// the safety distance (tests, docs).
  [[nodiscard]] std::span<const double> robot_circle_offsets() const {
    return {robot_offsets_.data(), static_cast<std::size_t>(robot_circles_)};
  }
  [[nodiscard]] double robot_circle_radius() const { return robot_radius_; }
  [[nodiscard]] const PlannerParams& params() const { return params_; }
  /// Cost-to-go of the last plan (tests, drawing).
  [[nodiscard]] double cost_to_go(int ix, int iy) const {
    return ctg_[static_cast<std::size_t>(iy * grid_.cells + ix)];
  }
  /// Band whose speed is nearest `speed_mps` (for PlanRequest::current_band).
  [[nodiscard]] int band_of_speed(double speed_mps) const;

 private:
  /// What a first-level template's corridor holds on a grid (cells outside it count as
  /// Unknown): an Obstacle cell; more than max_unknown_share of Unknown cells; the mean cell
  /// cost (meaningful when not blocked).
  struct CorridorLook {
    bool blocked = false;
    bool unseen = false;
    double mean_cost = 0.0;
  };
  [[nodiscard]] CorridorLook look_at(const LabelGrid& grid, int t) const;
  struct Candidate {
    int t = -1;
    double score = 0.0;       ///< ranking cost before chaining
    double terrain = 0.0;
    double extra = 0.0;       ///< smoothness + band terms
    int chained = -1;
    double total = 0.0;
  };
  /// One covering circle of a moving object: centre now, radius with the robot's (it moves
  /// with its object's velocity).
  struct SweptCircle {
    double x = 0.0, y = 0.0, r = 0.0;
  };
  struct MovingObject {
    int first = 0, count = 0;          ///< its circles in circles_
    double p2 = 0.0, v2 = 0.0, a2 = 0.0;  ///< variances: position, velocity, acceleration
    double bx = 0.0, by = 0.0, br = 0.0;  ///< circle holding everything it sweeps in the horizon
    double x = 0.0, y = 0.0, vx = 0.0, vy = 0.0;  ///< its centre now and its velocity
    /// Largest distance from its centre to a robot circle's centre that meets one of its
    /// circles (before growing), the robot's own extent from its pose included.
    double extent = 0.0;
    /// Its speed along the robot's heading if it is behind the robot in its lane, else -inf:
    /// it is left to follow (not met) on templates slower than that.
    double follower_speed = 0.0;
  };
  void compute_cost_to_go(const LabelGrid& grid, const Goal& goal);
  /// The speed the moving-object test drives a band's templates at (at least 0.1 m/s).
  [[nodiscard]] double timing_speed(int band) const {
    return std::max(0.1, params_.templates.bands[static_cast<std::size_t>(band)].speed_mps);
  }
  /// Sets up the objects of `moving` for this plan (moving_, circles_); returns how many.
  int prepare_moving(std::span<const MovingObstacle> moving, int& ignored);
  /// The robot driving template `t` from pose (ox, oy, oh), starting at time t0_s after the
  /// scan: moving_closeness() (-1: it meets a moving object).
  [[nodiscard]] double moving_closeness(int t, double ox, double oy, double oh, double t0_s);
  double ctg_at(double x_m, double y_m, const Goal& goal) const;
  double outside_cost(double x_m, double y_m, const Goal& goal) const;

  PlannerParams params_;
  GridGeometry grid_;
  TemplateSet templates_;
  std::array<double, kNumTerrain> cell_cost_{};
  std::vector<double> ctg_;
  std::vector<std::uint8_t> blocked_;       ///< grown obstacles for the goal search
  std::vector<std::uint16_t> row_count_;    ///< scratch for the separable growing
  // Dial's bucket queue over integer (quantised) costs: no heap, O(cells + cost range).
  std::vector<std::uint32_t> dist_q_;       ///< cost-to-go in 1/kCostQuantum units
  std::vector<std::int32_t> bucket_head_;   ///< circular, size a power of two > max edge
  std::vector<std::int32_t> entry_cell_;
  std::vector<std::int32_t> entry_next_;
  std::vector<std::pair<std::uint32_t, std::int32_t>> seeds_;
  std::array<std::uint32_t, 2 * kNumTerrain * kNumTerrain> edge_q_{};  ///< [diag][from][to]
  std::vector<Candidate> candidates_;
  // moving objects (MovingParams)
  std::vector<MovingObject> moving_;
  std::vector<SweptCircle> circles_;
  std::vector<int> near_;                  ///< scratch: the objects near one template
  std::array<double, kMaxObstacleCircles> robot_offsets_{};  ///< robot circles along x
  int robot_circles_ = 1;
  double robot_radius_ = 0.0;              ///< each robot circle's radius, with d
};

}  // namespace terraind::planner
