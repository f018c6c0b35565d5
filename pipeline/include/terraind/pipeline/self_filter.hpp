// The vehicle's own returns (lidar.self_filter): a box in the sensor frame.
#pragma once

namespace terraind {

/// Axis-aligned box in the sensor frame (before levelling) holding the vehicle's own returns
/// (car body, roof rack, the robot's frame). The classifier does not bin points inside it
/// (they take part in no feature, are counted as ScanStats::self_filtered and get Unknown per
/// point); the scan matcher leaves them out of the virtual scan (they move with the vehicle).
struct SelfFilterBox {
  bool enabled = false;
  float x_min_m = 0.0F, x_max_m = 0.0F;
  float y_min_m = 0.0F, y_max_m = 0.0F;
  float z_min_m = 0.0F, z_max_m = 0.0F;
  [[nodiscard]] bool contains(float x, float y, float z) const {
    return x >= x_min_m && x <= x_max_m && y >= y_min_m && y <= y_max_m && z >= z_min_m && z <= z_max_m;
  }
};

}  // namespace terraind
