// egomotion: section: the motion between scans and what it carries over (thesis 4.5).
#pragma once

#include <string>

namespace terraind::config {

struct EgomotionConfig {
  /// none: every scan is classified on its own; icp: scan-to-scan 2D ICP on virtual scans
  /// (the motion the grid memory is moved by).
  std::string source = "none";
  /// Carry the classification over to cells the next scans do not see (thesis 4.5, Fig. 4.9).
  bool carry_over = true;
  double carry_weight = 2.0;      ///< the carry-over term's weight (mrf::Problem::carry_weight)
  int carry_max_age_scans = 5;    ///< a cell not seen for longer is forgotten
  /// Scans further apart than this (or a clock that went back) start afresh: no registration
  /// across the gap, the memory forgotten.
  double max_gap_s = 0.5;
  /// Registered motions beyond these between two scans are refused (memory forgotten).
  double max_step_m = 5.0;
  double max_step_deg = 20.0;
  double max_rms_m = 0.3;
  double min_match_fraction = 0.5;
  /// The virtual scan's target band above the local ground (thesis: 0.5-2.0 m).
  double band_min_m = 0.5;
  double band_max_m = 2.0;
  double max_range_m = 60.0;
};

}  // namespace terraind::config
