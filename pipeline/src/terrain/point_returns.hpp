// Internal to the terrain classifier's sources.
#pragma once

#include <cmath>

#include "terraind/pipeline/point.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"

namespace terraind::terrain::detail {

/// A point that is a return: finite, and not the all-zero "no return" of fixed-size scans.
inline bool has_return(const Point& p) {
  return std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.z_m) &&
         !(p.x_m == 0.0F && p.y_m == 0.0F && p.z_m == 0.0F);
}

/// A return within kMaxReturnRangeM of the sensor along every axis (ScanStats::beyond_range):
/// farther, it is a corrupt point, and it takes no part in the scan's structure either (the
/// rings and scan lines found from the point order).
inline bool within_range(const Point& p) {
  return std::abs(p.x_m) <= kMaxReturnRangeM && std::abs(p.y_m) <= kMaxReturnRangeM &&
         std::abs(p.z_m) <= kMaxReturnRangeM;
}

}  // namespace terraind::terrain::detail
