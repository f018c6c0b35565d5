// What the Velodyne fuzz targets share: an HDL-64E calibration of the kind a db.xml gives
// (every correction the decoder applies non-zero), so that mutated packets reach all of them.
#pragma once

#include <cstddef>

#include "terraind/hal/velodyne/calibration.hpp"

namespace terraind::fuzz {

inline hal::velodyne::Calibration hdl64e_calibration() {
  hal::velodyne::Calibration cal;
  cal.lasers.resize(64);
  for (std::size_t i = 0; i < 64; ++i) {
    auto& l = cal.lasers[i];
    l.vert_correction_rad = -0.4 + 0.01 * static_cast<double>(i);
    l.rot_correction_rad = (i % 2 ? 0.08 : -0.08);
    l.dist_correction_m = 1.2;
    l.two_pt_correction = i % 3 == 0;
    l.dist_correction_x_m = 1.25;
    l.dist_correction_y_m = 1.15;
    l.vert_offset_m = 0.2;
    l.horiz_offset_m = 0.026;
    l.focal_distance_m = 10.0;
    l.focal_slope = 1.2;
    l.min_intensity = 5;
    l.max_intensity = 250;
  }
  return cal;
}

}  // namespace terraind::fuzz
