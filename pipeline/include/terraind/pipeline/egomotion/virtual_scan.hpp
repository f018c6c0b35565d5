// The 2D virtual scan of a 3D lidar scan (thesis 4.5 and 5.1.2, after Petrovskaya and Thrun
// [PT09]): per horizontal bearing, the nearest reading between min_height_m and max_height_m
// above the ground. Mid-height objects only: overhanging foliage, kerbs and small stones do
// not enter it, so it is what scan-to-scan registration (icp2d.hpp) and the vehicle detector
// work on.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "terraind/pipeline/point.hpp"

namespace terraind::egomotion {

struct VirtualScanConfig {
  int rays = 720;               ///< bearings over 360 deg (0.5 deg each)
  double range_bin_m = 0.5;     ///< radial size of a cell of the polar grid
  double min_range_m = 2.5;     ///< closer readings are the vehicle itself or the blind zone
  double max_range_m = 60.0;
  /// The sensor's height above the ground it stands on: the ground model starts there.
  double sensor_height_m = 1.73;
  /// A cell's lowest reading continues the ground of its bearing when it rises less than
  /// this slope (rise over run) from the last ground cell, plus ground_step_m.
  double ground_slope = 0.15;
  double ground_step_m = 0.1;
  double min_height_m = 0.5;    ///< the target band above the local ground (thesis: 50-200 cm)
  double max_height_m = 2.0;
};

/// One entry per bearing. `range_m` 0 where the bearing holds no mid-height reading.
struct VirtualScan {
  std::vector<float> range_m;       ///< per ray: the median range of the nearest cell's in-band readings
  std::vector<float> ground_z_m;    ///< per ray: the ground height under the entry
  std::size_t valid = 0;            ///< rays with an entry
  /// The entries' median readings themselves (sensor frame, levelled), packed in ray order:
  /// the first `valid` of each (what ICP takes).
  std::vector<float> points_x_m, points_y_m;
  [[nodiscard]] std::span<const float> xs() const { return {points_x_m.data(), valid}; }
  [[nodiscard]] std::span<const float> ys() const { return {points_y_m.data(), valid}; }
};

/// Builds virtual scans into storage allocated once (no allocation per scan).
class VirtualScanBuilder {
 public:
  /// `max_points`: the largest scan it will be given; larger ones are cut there and counted.
  /// Throws std::invalid_argument for a configuration it cannot work with, naming the field.
  VirtualScanBuilder(const VirtualScanConfig& config, std::size_t max_points);

  /// Points in the sensor frame, levelled (z up). Returns the scan held until the next call.
  const VirtualScan& build(std::span<const Point> points);

  [[nodiscard]] const VirtualScanConfig& config() const { return config_; }
  [[nodiscard]] int bins() const { return bins_; }
  /// Points beyond max_points in the last scan (not used).
  [[nodiscard]] std::size_t dropped_points() const { return dropped_; }
  /// Bearing of ray r's centre (rad, counter-clockwise from x).
  [[nodiscard]] double bearing_rad(int ray) const;

 private:
  VirtualScanConfig config_;
  int bins_ = 0;
  std::size_t max_points_ = 0;
  std::size_t dropped_ = 0;
  std::vector<float> cell_min_z_;     ///< rays x bins: lowest reading, +inf when empty
  std::vector<float> cell_ground_z_;  ///< rays x bins: the ground model
  std::vector<std::int32_t> point_cell_;  ///< per point: its cell, -1 outside the grid (or the band)
  std::vector<std::uint16_t> point_ray_;  ///< per point: its ray (where point_cell_ >= 0)
  std::vector<std::int32_t> best_bin_;    ///< per ray: nearest bin with an in-band reading
  std::vector<std::uint32_t> ray_count_, ray_offset_;
  std::vector<std::uint32_t> members_;    ///< point indices of each ray's nearest cell, by ray
  VirtualScan scan_;
};

}  // namespace terraind::egomotion
