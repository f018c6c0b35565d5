// Tracking of moving vehicles and pedestrians (thesis chapter 5) and their trails and
// predictions (6.1), from the per-scan Detections of objects.hpp and the scan-to-scan
// egomotion.
//
// Each track is a constant-velocity Kalman filter over (x, y, vx, vy) in the odometry frame
// (the first scan's levelled frame, moved on by each scan's egomotion). Detections are
// associated to the predicted tracks by global nearest neighbour: the gated pairs (squared
// Mahalanobis distance under gate_chi2) are taken in order of distance, each track and
// detection once. The thesis tracks with a Rao-Blackwellized particle filter per target; a
// Kalman filter per target costs a fixed, small time per scan and allocates nothing, which a
// hard deadline needs, and the detections here already carry the box the particle filter's
// measurement model fits.
//
// Like the thesis' detector (5.1.4), a track is a moving object only once its motion is shown:
// at least min_hits detections, a speed above its class's minimum, significant against the
// filter's own velocity covariance, and a travel since its first detection of at least
// min_travel. Parked cars and standing people are left to the terrain classification.
//
// Trails (eq. 6.1-6.2) hold the poses and sizes of a moving track, one entry every
// trail_spacing_m of travel; when the track is lost its trail is kept (a lost trail) until it
// is trail_max_age_s old or its slot is needed. Predictions (eq. 6.3-6.4) extrapolate each
// moving vehicle with its speed and turn rate, prediction_step_s apart, up to
// max_prediction_s ahead, each step weighted u = 1 - t / max_prediction_s.
//
// Everything is allocated at construction; update() allocates nothing.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "terraind/pipeline/egomotion/icp2d.hpp"
#include "terraind/pipeline/terrain.hpp"
#include "terraind/pipeline/terrain/grid_image.hpp"
#include "terraind/pipeline/tracking/objects.hpp"

namespace terraind::tracking {

struct TrackerConfig {
  int max_tracks = 128;                 ///< tracks at once; more detections are counted, not tracked
  int max_detections = 256;             ///< detections per scan looked at; more are counted, not used
  int max_misses = 5;                   ///< scans a track survives without a detection
  double max_gap_s = 1.0;               ///< a longer gap between scans forgets all tracks
  double gate_chi2 = 13.8;              ///< association gate (2 dof, p = 0.999)
  double measurement_sigma_m = 0.4;     ///< of a box centre
  double vehicle_accel_sigma_mps2 = 3.0;     ///< process noise (white acceleration)
  double pedestrian_accel_sigma_mps2 = 1.5;
  double initial_speed_sigma_mps = 10.0;     ///< velocity of a new track
  int min_hits = 3;                     ///< thesis 5.1.6: three frames at least
  double vehicle_min_speed_mps = 1.5;
  double pedestrian_min_speed_mps = 0.5;
  double min_speed_chi2 = 9.21;         ///< v^T P_v^-1 v above this (2 dof, p = 0.99)
  double vehicle_min_travel_m = 1.5;
  double pedestrian_min_travel_m = 0.7;
  /// ... and, where the scan's ChangeMaps are given, at least this many cells of change
  /// (newly occupied + vacated, summed over its detections): the motion evidence of thesis
  /// 5.1.4, which a static object whose box only wobbles with the segmentation lacks.
  int min_evidence_cells = 4;
  /// ... and at least this many per scan since its first detection on average: real motion
  /// changes cells every scan, a flickering bush now and then.
  double min_evidence_per_scan = 2.0;
  /// ... and, for a vehicle whose box is clearly elongated (length >= 2.5 m and 1.5 times its
  /// width), a velocity within this of the box's length (vehicles drive along it; 90: no test).
  double max_heading_offset_deg = 20.0;
  // trails (eq. 6.1-6.2)
  int trail_capacity = 256;             ///< entries per trail (the oldest are thinned out beyond)
  double trail_spacing_m = 0.5;
  int max_lost_trails = 64;
  double trail_max_age_s = 60.0;
  // predictions (eq. 6.3-6.4)
  double max_prediction_s = 3.0;        ///< MaxPrediction
  double prediction_step_s = 0.1;
  double max_turn_rate_rps = 0.6;       ///< |turn rate| used for predictions
};

/// One pose of a trail or a prediction, odometry frame. u: the prediction's weight (1 for
/// trail entries).
struct TrailEntry {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
  float speed_mps = 0.0F;
  float length_m = 0.0F;  ///< vehicle: along yaw; pedestrian: the cylinder's diameter
  float width_m = 0.0F;
  float u = 1.0F;
};

struct Trail {
  std::uint32_t track_id = 0;
  ObjectClass cls = ObjectClass::Other;
  bool in_use = false;
  bool alive = false;        ///< its track is still tracked
  bool moving = false;       ///< shown to move: only these reach the MRF prior and the outputs
  std::int64_t last_ns = 0;  ///< stamp of the newest entry's scan
  int count = 0;
  std::vector<TrailEntry> entries;  ///< capacity trail_capacity, count used
};

struct Track {
  std::uint32_t id = 0;
  ObjectClass cls = ObjectClass::Other;
  std::array<int, 3> votes{};  ///< detections per ObjectClass
  Eigen::Vector4d x = Eigen::Vector4d::Zero();  ///< x, y, vx, vy (odometry frame)
  Eigen::Matrix4d P = Eigen::Matrix4d::Identity();
  int hits = 0;
  int misses = 0;
  bool moving = false;
  double birth_x = 0.0, birth_y = 0.0;
  double heading = 0.0;      ///< of the velocity (odometry frame)
  std::int64_t heading_ns = 0;  ///< stamp of the scan that set heading
  double turn_rate = 0.0;    ///< smoothed, rad/s
  bool heading_known = false;
  float length_m = 0.0F;     ///< largest box seen
  float width_m = 0.0F;
  float box_yaw = 0.0F;      ///< the last box's orientation (odometry frame)
  int trail = -1;            ///< slot in trails()
  int evidence = 0;          ///< cells of change seen so far (ChangeMaps)
  double box_x = 0.0, box_y = 0.0;  ///< the last detection's box centre (odometry frame)
  [[nodiscard]] double speed() const { return std::hypot(x(2), x(3)); }
};

struct TrackerStats {
  std::uint64_t detections = 0;
  std::uint64_t detections_ignored = 0; ///< beyond max_detections in a scan, or not a finite box
  std::uint64_t associated = 0;
  std::uint64_t tracks_started = 0;
  std::uint64_t tracks_refused = 0;   ///< no slot free (max_tracks)
  std::uint64_t tracks_confirmed = 0; ///< shown to move
  std::uint64_t tracks_lost = 0;
  std::uint64_t resets = 0;           ///< egomotion lost or a gap: everything forgotten
  int active = 0;
  int moving = 0;
  int lost_trails = 0;
};

class Tracker {
 public:
  /// Throws std::invalid_argument for an inconsistent configuration.
  explicit Tracker(const TrackerConfig& config);

  /// Forgets all tracks and trails (their frame is gone) and restarts the odometry frame.
  void reset();

  /// One scan. `previous_from_current`: the egomotion from the previous scan (what
  /// egomotion::MotionEstimate holds); nullptr where there is none (the first scan, or the
  /// motion was lost): everything is forgotten and this scan starts afresh.
  /// `objects` and `change` (both or neither): the scan's extractor and change maps (already
  /// updated for this scan), for the motion evidence; without them it is not required. A
  /// motion that is not finite counts as none; a detection that is not a finite box under
  /// 100 m within 10 km is ignored (TrackerStats::detections_ignored).
  void update(std::span<const Detection> detections, std::int64_t stamp_ns,
              const egomotion::Pose2d* previous_from_current, const ObjectExtractor* objects = nullptr,
              const ChangeMaps* change = nullptr);

  /// Eq. 6.7 on the current scan's grid: per cell, the number of trails (moving tracks' and
  /// lost ones) whose geometry intersects it, each trail once, plus for each moving vehicle
  /// the weight u of its earliest prediction step intersecting the cell. `out` has
  /// geometry.num_cells() entries and is overwritten.
  void trail_prior(const GridGeometry& geometry, std::span<float> out);

  /// The picture's overlay on the current grid (DESIGN.md: tracks blue, predictions yellow):
  /// the predictions of the moving vehicles, then over them the trails (moving tracks' and
  /// lost ones) and the moving tracks' current boxes. `out` has geometry.num_cells() codes and
  /// is overwritten.
  void overlay(const GridGeometry& geometry, std::span<terrain::Overlay> out) const;

  /// Sets the cells the moving tracks' boxes cover now to Unknown in `labels` (one code per
  /// cell of `geometry`): what the label memory should not carry into the next scans, since
  /// the object will have left (docs/egomotion.md "Moving objects").
  void mask_moving(const GridGeometry& geometry, std::span<Terrain> labels) const;

  /// A moving track's pose in the current scan's levelled frame.
  [[nodiscard]] egomotion::Pose2d current_pose(const Track& t) const;
  /// Its velocity (vx, vy) in the current scan's levelled frame.
  [[nodiscard]] Eigen::Vector2d current_velocity(const Track& t) const;

  /// Predictions of a moving vehicle track (eq. 6.3-6.4), odometry frame, into `out`
  /// (at most prediction_steps() entries); returns how many.
  int predict(const Track& t, std::span<TrailEntry> out) const;
  [[nodiscard]] int prediction_steps() const { return steps_; }

  /// Odometry frame -> the current scan's levelled frame.
  [[nodiscard]] egomotion::Pose2d current_from_odometry() const { return egomotion::inverse(odometry_); }
  [[nodiscard]] const egomotion::Pose2d& odometry_from_current() const { return odometry_; }

  [[nodiscard]] std::span<const Track> tracks() const { return {tracks_.data(), static_cast<std::size_t>(active_)}; }
  [[nodiscard]] std::span<const Trail> trails() const { return trails_; }
  [[nodiscard]] const TrackerStats& stats() const { return stats_; }
  [[nodiscard]] const TrackerConfig& config() const { return config_; }

 private:
  int take_trail_slot(std::int64_t now_ns);
  void append_trail(Track& t, std::int64_t now_ns);
  void release_track(int index, std::int64_t now_ns);
  /// predict() into prediction_, thinned to the steps that add cells; returns how many.
  int thinned_prediction(const Track& t) const;

  TrackerConfig config_;
  int steps_ = 0;
  egomotion::Pose2d odometry_;  // odometry_from_current
  std::int64_t last_ns_ = 0;
  bool started_ = false;
  std::uint32_t next_id_ = 1;
  int active_ = 0;
  std::vector<Track> tracks_;
  std::vector<Trail> trails_;
  struct Pair {
    double d2;
    int track;
    int det;
  };
  std::vector<Pair> pairs_;
  std::vector<std::uint8_t> det_used_, track_used_;
  std::vector<std::int32_t> stamp_;     // trail_prior: per cell, the last trail that marked it
  std::vector<float> best_u_;
  mutable std::vector<TrailEntry> prediction_;  // scratch of trail_prior() and overlay()
  std::int32_t stamp_serial_ = 0;
  TrackerStats stats_;
};

}  // namespace terraind::tracking
