// tracking: section: moving vehicles and pedestrians, their trails and predictions, and their
// prior on the terrain classification (thesis chapters 5-6; docs/tracking.md).
#pragma once

namespace terraind::config {

struct TrackingConfig {
  /// Detect and track moving objects (needs egomotion.source: icp: tracks live in the frame
  /// the egomotion carries on).
  bool enabled = false;
  /// Feed the trails and predictions into the MRF (eq. 6.6-6.7); false: tracked and reported
  /// only.
  bool prior = true;
  // objects (tracking/objects.hpp ObjectConfig)
  double min_height_m = 0.3;
  double max_height_m = 2.5;
  int min_points = 5;
  double max_extent_m = 12.0;
  // tracks (tracking/tracker.hpp TrackerConfig)
  int max_tracks = 128;
  int max_misses = 5;
  int min_hits = 3;
  double vehicle_min_speed_mps = 1.5;
  double pedestrian_min_speed_mps = 0.5;
  int min_evidence_cells = 4;
  double max_heading_offset_deg = 20.0;
  int max_lost_trails = 64;
  double trail_max_age_s = 60.0;
  double max_prediction_s = 3.0;
  double prediction_step_s = 0.1;
};

}  // namespace terraind::config
