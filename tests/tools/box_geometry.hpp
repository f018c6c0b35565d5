// Exact geometry of oriented boxes (rectangles in the ground plane) for the planner's tests:
// independent of the planner's covering circles, so that a test can hold the planner's
// moving-object test against it.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

namespace terraind::test {

struct V2 {
  double x, y;
};

/// Corners, counter-clockwise, of the box of length l (along yaw) and width w centred at (cx, cy).
inline std::array<V2, 4> box_corners(double cx, double cy, double yaw, double l, double w) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  std::array<V2, 4> out{};
  const double u[4][2] = {{0.5, 0.5}, {-0.5, 0.5}, {-0.5, -0.5}, {0.5, -0.5}};
  for (std::size_t i = 0; i < 4; ++i) {
    const double a = u[i][0] * l, b = u[i][1] * w;
    out[i] = {cx + a * c - b * s, cy + a * s + b * c};
  }
  return out;
}

namespace detail {
inline V2 sub(V2 a, V2 b) { return {a.x - b.x, a.y - b.y}; }
inline double cross(V2 a, V2 b) { return a.x * b.y - a.y * b.x; }
inline double dot(V2 a, V2 b) { return a.x * b.x + a.y * b.y; }
inline bool inside(const std::array<V2, 4>& r, V2 p) {
  for (std::size_t i = 0; i < 4; ++i) {
    if (cross(sub(r[(i + 1) % 4], r[i]), sub(p, r[i])) < 0.0) return false;
  }
  return true;
}
inline double point_segment(V2 p, V2 a, V2 b) {
  const V2 d = sub(b, a);
  const double t = std::clamp(dot(sub(p, a), d) / dot(d, d), 0.0, 1.0);
  return std::hypot(p.x - a.x - t * d.x, p.y - a.y - t * d.y);
}
}  // namespace detail

/// Distance between two boxes (box_corners); 0 when they meet.
inline double box_distance(const std::array<V2, 4>& a, const std::array<V2, 4>& b) {
  using namespace detail;
  for (const V2& p : a) {
    if (inside(b, p)) return 0.0;
  }
  for (const V2& p : b) {
    if (inside(a, p)) return 0.0;
  }
  double best = 1e9;
  for (std::size_t i = 0; i < 4; ++i) {
    const V2 a0 = a[i], a1 = a[(i + 1) % 4];
    for (std::size_t j = 0; j < 4; ++j) {
      const V2 b0 = b[j], b1 = b[(j + 1) % 4];
      const double d1 = cross(sub(a1, a0), sub(b0, a0)), d2 = cross(sub(a1, a0), sub(b1, a0));
      const double d3 = cross(sub(b1, b0), sub(a0, b0)), d4 = cross(sub(b1, b0), sub(a1, b0));
      if (((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0))) return 0.0;
      best = std::min({best, point_segment(a0, b0, b1), point_segment(a1, b0, b1), point_segment(b0, a0, a1),
                       point_segment(b1, a0, a1)});
    }
  }
  return best;
}

}  // namespace terraind::test
