// tracking: section.
#include "reader.hpp"

namespace terraind::config::detail {

void parse_tracking(MapReader& root, Config& c) {
  MapReader r = root.sub("tracking");
  auto& t = c.tracking;
  r.get("enabled", t.enabled);
  r.get("prior", t.prior);
  r.get("min_height_m", t.min_height_m, 0.0, 5.0);
  r.get("max_height_m", t.max_height_m, 0.0, 10.0);
  r.require(t.max_height_m > t.min_height_m, "max_height_m", "must exceed min_height_m");
  r.get("min_points", t.min_points, 1, 100000);
  r.get("max_extent_m", t.max_extent_m, 0.5, 100.0);
  r.get("max_tracks", t.max_tracks, 1, 4096);
  r.get("max_misses", t.max_misses, 0, 1000);
  r.get("min_hits", t.min_hits, 2, 1000);
  r.get("vehicle_min_speed_mps", t.vehicle_min_speed_mps, 0.0, 100.0);
  r.get("pedestrian_min_speed_mps", t.pedestrian_min_speed_mps, 0.0, 100.0);
  r.get("min_evidence_cells", t.min_evidence_cells, 0, 100000);
  r.get("max_heading_offset_deg", t.max_heading_offset_deg, 0.0, 90.0);
  r.get("max_lost_trails", t.max_lost_trails, 0, 4096);
  r.get("trail_max_age_s", t.trail_max_age_s, 0.1, 86400.0);
  r.get("max_prediction_s", t.max_prediction_s, 0.0, 60.0);
  r.get("prediction_step_s", t.prediction_step_s, 0.01, 10.0);
  r.require(t.max_prediction_s / t.prediction_step_s <= 1000.0, "prediction_step_s",
            "max_prediction_s / prediction_step_s must be at most 1000 steps");
  r.require(!t.enabled || c.egomotion.source == "icp", "enabled",
            "tracking needs egomotion.source: icp (tracks are kept in the frame the egomotion carries on)");
  r.finish();
}

}  // namespace terraind::config::detail
