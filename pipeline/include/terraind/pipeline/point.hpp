// Points as every stage after decoding sees them.
#pragma once

#include <cstdint>

namespace terraind {

/// One lidar return in the sensor frame (REP-103: x forward, y left, z up; metres).
/// Plain value, 32 bytes. Fields may be added, never renamed.
struct Point {
  float x_m = 0.0F;
  float y_m = 0.0F;
  float z_m = 0.0F;
  float intensity = 0.0F;       ///< 0-255, after the calibration's intensity correction
  std::int64_t stamp_ns = 0;    ///< firing time of this laser (sensor clock, ns); 0 if unknown
  std::uint16_t azimuth_cdeg = 0;  ///< point azimuth, hundredths of a degree, 0..35999
  std::uint8_t laser = 0;          ///< laser (ring) index within the sensor
  std::uint8_t return_index = 0;   ///< 0 = strongest/last/single, 1 = second return of a dual pair
};

}  // namespace terraind
