// Points as every stage after decoding sees them.
#pragma once

#include <cmath>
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

/// Farthest a return may lie from the sensor along x, y or z (m). No lidar measures that far:
/// a point beyond it is corrupt (a damaged scan file, a wild calibration), and the stages
/// leave it out (terrain::ScanStats::beyond_range counts it).
inline constexpr float kMaxReturnRangeM = 1000.0F;

/// Whether a point lies within kMaxReturnRangeM along every axis (false for NaN).
inline bool within_range(const Point& p) {
  return std::abs(p.x_m) <= kMaxReturnRangeM && std::abs(p.y_m) <= kMaxReturnRangeM &&
         std::abs(p.z_m) <= kMaxReturnRangeM;
}

}  // namespace terraind
