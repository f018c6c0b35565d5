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

}  // namespace terraind::terrain::detail
