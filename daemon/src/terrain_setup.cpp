#include "terraind/daemon/terrain_setup.hpp"

#include <numbers>

namespace terraind::setup {

namespace {

SelfFilterBox self_filter_box(const config::Config& c) {
  const auto& sf = c.lidar.self_filter;
  SelfFilterBox b;
  b.enabled = sf.enabled;
  b.x_min_m = static_cast<float>(sf.x_min_m);
  b.x_max_m = static_cast<float>(sf.x_max_m);
  b.y_min_m = static_cast<float>(sf.y_min_m);
  b.y_max_m = static_cast<float>(sf.y_max_m);
  b.z_min_m = static_cast<float>(sf.z_min_m);
  b.z_max_m = static_cast<float>(sf.z_max_m);
  return b;
}

}  // namespace

terrain::ClassifierConfig classifier_config(const config::Config& c) {
  terrain::ClassifierConfig k;
  k.geometry = GridGeometry::from_size(c.grid.size_m, c.grid.cell_m);
  k.mount_roll_deg = c.lidar.mount.roll_deg;
  k.mount_pitch_deg = c.lidar.mount.pitch_deg;
  k.self_filter = self_filter_box(c);
  k.min_points = c.features.min_points;
  k.shape_min_points = c.features.shape_min_points;
  k.marginalise_unmeasured = c.features.unmeasured == "marginal";
  k.ground_radius_m = c.features.ground_radius_m;
  k.ground_seed_m = c.features.ground_seed_m;
  k.ground_step_m = c.features.ground_step_m;
  k.ground_rise_m = c.features.ground_rise_m;
  k.ground_rise_slope = c.features.ground_rise_slope;
  k.point_ground_m = c.features.point_ground_m;
  k.plane_ground_m = c.features.plane_ground_m;
  k.point_ground_neighbours = c.features.point_ground_neighbours;
  k.point_obstacle_m = c.features.point_obstacle_m;
  k.cell_obstacle_m = c.features.cell_obstacle_m;
  k.cell_obstacle_min_points = c.features.cell_obstacle_min_points;
  k.edge_obstacle_m = c.features.edge_obstacle_m;
  k.flat_ground_m = c.features.flat_ground_m;
  k.intensity_scale = c.features.intensity_scale;
  k.intensity_mismatch = c.features.intensity_mismatch == "keep"      ? terrain::IntensityMismatch::Keep
                         : c.features.intensity_mismatch == "rescale" ? terrain::IntensityMismatch::Rescale
                                                                      : terrain::IntensityMismatch::Drop;
  k.intensity_rescale_scans = c.features.intensity_rescale_scans;
  k.fill_radius_m = c.mrf.fill_radius_m;
  k.blind_radius_m = c.mrf.blind_radius_m;
  k.alpha = static_cast<float>(c.mrf.alpha);
  k.beta = static_cast<float>(c.mrf.beta);
  for (std::size_t i = 0; i < 3; ++i) k.label_bias[i] = static_cast<float>(c.mrf.label_bias[i]);
  k.schedule.sweeps = c.mrf.sweeps;
  k.schedule.t_start = static_cast<float>(c.mrf.t_start);
  k.schedule.cooling = static_cast<float>(c.mrf.cooling);
  k.schedule.t_end = static_cast<float>(c.mrf.t_end);
  k.schedule.stop_change_fraction = static_cast<float>(c.mrf.stop_change_fraction);
  k.seed = c.mrf.seed;
  k.runs = c.mrf.runs;
  k.sampler = c.mrf.sampler;
  k.threads = c.mrf.threads;
  k.pool_min_cells = c.mrf.pool_min_cells;
  k.pool_choose_scans = c.mrf.pool_choose_scans;
  k.max_points = c.features.max_points;
  return k;
}

terrain::Model feature_set(const config::Config& c) {
  terrain::Model m;
  m.num_features = static_cast<int>(c.features.set.size());
  for (std::size_t k = 0; k < c.features.set.size(); ++k) {
    const auto f = terrain::feature_from_name(c.features.set[k]);
    if (!f) throw config::ConfigError(c.file.string() + ": key 'features.set': unknown feature '" + c.features.set[k] + "'");
    m.features[k] = *f;
  }
  m.gaussians.num_features = m.num_features;
  // placeholder widths so a classifier can be built for feature extraction
  for (auto& row : m.gaussians.stddev) row.fill(1.0F);
  return m;
}

egomotion::ScanMatcherConfig scan_matcher_config(const config::Config& c) {
  egomotion::ScanMatcherConfig m;
  m.mount_roll_deg = c.lidar.mount.roll_deg;
  m.mount_pitch_deg = c.lidar.mount.pitch_deg;
  m.self_filter = self_filter_box(c);
  m.virtual_scan.sensor_height_m = c.lidar.mount.z_m;
  m.virtual_scan.min_height_m = c.egomotion.band_min_m;
  m.virtual_scan.max_height_m = c.egomotion.band_max_m;
  m.virtual_scan.max_range_m = c.egomotion.max_range_m;
  m.max_step_m = c.egomotion.max_step_m;
  m.max_step_deg = c.egomotion.max_step_deg;
  m.max_rms_m = c.egomotion.max_rms_m;
  m.min_match_fraction = c.egomotion.min_match_fraction;
  return m;
}

egomotion::NavigatorConfig navigator_config(const config::Config& c) {
  egomotion::NavigatorConfig n;
  n.ekf.position_noise_m = c.egomotion.ekf.position_noise_m;
  n.ekf.accel_noise_mps2 = c.egomotion.ekf.accel_noise_mps2;
  n.ekf.gyro_noise_rad_s = c.egomotion.ekf.gyro_noise_rad_s;
  n.max_input_age_s = c.egomotion.ekf.max_input_age_s;
  n.mount = {c.lidar.mount.x_m, c.lidar.mount.y_m, c.lidar.mount.yaw_deg * std::numbers::pi / 180.0};
  return n;
}

egomotion::LabelMemoryConfig label_memory_config(const config::Config& c) {
  return {.max_age_scans = c.egomotion.carry_max_age_scans};
}

tracking::ObjectConfig object_config(const config::Config& c) {
  tracking::ObjectConfig o;
  o.min_height_m = c.tracking.min_height_m;
  o.max_height_m = c.tracking.max_height_m;
  o.min_points = c.tracking.min_points;
  o.max_extent_m = c.tracking.max_extent_m;
  return o;
}

tracking::TrackerConfig tracker_config(const config::Config& c) {
  tracking::TrackerConfig t;
  const auto& k = c.tracking;
  t.max_tracks = k.max_tracks;
  t.max_misses = k.max_misses;
  t.min_hits = k.min_hits;
  t.vehicle_min_speed_mps = k.vehicle_min_speed_mps;
  t.pedestrian_min_speed_mps = k.pedestrian_min_speed_mps;
  t.min_evidence_cells = k.min_evidence_cells;
  t.max_heading_offset_deg = k.max_heading_offset_deg;
  t.max_lost_trails = k.max_lost_trails;
  t.trail_max_age_s = k.trail_max_age_s;
  t.max_prediction_s = k.max_prediction_s;
  t.prediction_step_s = k.prediction_step_s;
  t.max_gap_s = c.egomotion.max_gap_s;
  return t;
}

}  // namespace terraind::setup
