// Internal to the terrain classifier's sources.
#pragma once

#include <cmath>

#include "terraind/pipeline/point.hpp"

namespace terraind::terrain::detail {

/// A point that is a return: finite, and not the all-zero "no return" of fixed-size scans.
inline bool has_return(const Point& p) {
  return std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.z_m) &&
         !(p.x_m == 0.0F && p.y_m == 0.0F && p.z_m == 0.0F);
}

/// A return within kMaxReturnRangeM along every axis (so finite), not the all-zero "no return":
/// what the binning and the lasers' scan lines use. One test on the hot path; where it
/// fails, has_return() tells a corrupt return (ScanStats::beyond_range) from no return.
inline bool usable_return(const Point& p) {
  return within_range(p) && !(p.x_m == 0.0F && p.y_m == 0.0F && p.z_m == 0.0F);
}

}  // namespace terraind::terrain::detail
