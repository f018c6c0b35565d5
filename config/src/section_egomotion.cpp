// egomotion: section.
#include "reader.hpp"

namespace terraind::config::detail {

void parse_egomotion(MapReader& root, Config& c) {
  MapReader r = root.sub("egomotion");
  auto& e = c.egomotion;
  r.get_enum("source", e.source, {"none", "icp"});
  r.get("carry_over", e.carry_over);
  r.get("carry_weight", e.carry_weight, 0.0, 100.0);
  r.get("carry_max_age_scans", e.carry_max_age_scans, 1, 250);
  r.get("max_gap_s", e.max_gap_s, 0.01, 60.0);
  r.get("max_step_m", e.max_step_m, 0.01, 100.0);
  r.get("max_step_deg", e.max_step_deg, 0.01, 180.0);
  r.get("max_rms_m", e.max_rms_m, 0.01, 10.0);
  r.get("min_match_fraction", e.min_match_fraction, 0.0, 1.0);
  r.get("band_min_m", e.band_min_m, 0.0, 10.0);
  r.get("band_max_m", e.band_max_m, 0.0, 10.0);
  r.get("max_range_m", e.max_range_m, 5.0, 200.0);
  if (e.band_max_m <= e.band_min_m) r.fail("band_max_m", "must exceed band_min_m");
  r.finish();
}

}  // namespace terraind::config::detail
