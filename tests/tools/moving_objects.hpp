// Scoring the moving-object tracker against SemanticKITTI's labels: the moving classes
// (252-259) with their instance ids are the ground-truth objects of each scan. Shared by the
// tracking tests; see docs/tracking.md "Evaluation".
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "terraind/pipeline/point.hpp"
#include "terraind/pipeline/tracking/tracker.hpp"

namespace terraind::test {

/// The raw uint32 labels of a SemanticKITTI .label file.
inline std::vector<std::uint32_t> read_raw_labels(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  if (!in) throw std::runtime_error("cannot open " + file.string());
  const auto size = static_cast<std::size_t>(in.tellg());
  std::vector<std::uint32_t> out(size / 4);
  in.seekg(0);
  in.read(reinterpret_cast<char*>(out.data()), static_cast<std::streamsize>(out.size() * 4));
  return out;
}

inline bool is_moving_class(std::uint32_t cls) { return cls >= 252 && cls <= 259; }
/// SemanticKITTI's moving person (254); the other moving classes are vehicles.
inline tracking::ObjectClass moving_class_kind(std::uint32_t cls) {
  return cls == 254 ? tracking::ObjectClass::Pedestrian : tracking::ObjectClass::Vehicle;
}

struct TruthObject {
  std::uint32_t instance = 0;
  std::uint32_t cls = 0;
  double x = 0.0, y = 0.0;  ///< centroid of its points (sensor frame)
  int points = 0;
};

/// Moving objects of one labelled scan with at least min_points points whose centroid lies
/// inside the square of half side `half_m` around the sensor.
inline std::vector<TruthObject> moving_truth(const std::vector<Point>& pts, const std::vector<std::uint32_t>& labels,
                                             int min_points, double half_m) {
  std::map<std::uint32_t, TruthObject> by;
  for (std::size_t i = 0; i < pts.size() && i < labels.size(); ++i) {
    const std::uint32_t cls = labels[i] & 0xFFFFU;
    if (!is_moving_class(cls)) continue;
    TruthObject& o = by[labels[i]];
    o.instance = labels[i] >> 16;
    o.cls = cls;
    o.x += pts[i].x_m;
    o.y += pts[i].y_m;
    ++o.points;
  }
  std::vector<TruthObject> out;
  for (auto& [key, o] : by) {
    o.x /= o.points;
    o.y /= o.points;
    if (o.points >= min_points && std::abs(o.x) < half_m && std::abs(o.y) < half_m) out.push_back(o);
  }
  return out;
}

struct MovingScore {
  long tp = 0, fp = 0, fn = 0;
  long truth_vehicle = 0, truth_pedestrian = 0, tp_vehicle = 0, tp_pedestrian = 0;
  double position_error_sum = 0.0;
  [[nodiscard]] double precision() const { return tp + fp > 0 ? static_cast<double>(tp) / static_cast<double>(tp + fp) : 1.0; }
  [[nodiscard]] double recall() const { return tp + fn > 0 ? static_cast<double>(tp) / static_cast<double>(tp + fn) : 1.0; }
};

/// One scan: moving tracks (the tracker's, in the scan's frame) against the truth, matched
/// greedily by distance up to match_m.
inline void score_moving(const tracking::Tracker& tracker, const std::vector<TruthObject>& truth, double match_m,
                         double half_m, MovingScore& s, bool verbose = false, const char* tag = "") {
  struct Cand {
    double x, y;
    std::uint32_t id;
  };
  std::vector<Cand> moving;
  for (const tracking::Track& t : tracker.tracks()) {
    if (!t.moving) continue;
    const egomotion::Pose2d p = tracker.current_pose(t);
    if (std::abs(p.x_m) < half_m && std::abs(p.y_m) < half_m) moving.push_back({p.x_m, p.y_m, t.id});
  }
  struct P {
    double d;
    std::size_t a, b;
  };
  std::vector<P> pairs;
  for (std::size_t a = 0; a < moving.size(); ++a) {
    for (std::size_t b = 0; b < truth.size(); ++b) {
      const double d = std::hypot(moving[a].x - truth[b].x, moving[a].y - truth[b].y);
      if (d <= match_m) pairs.push_back({d, a, b});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const P& p, const P& q) { return p.d < q.d; });
  std::vector<bool> ua(moving.size()), ub(truth.size());
  for (const P& p : pairs) {
    if (ua[p.a] || ub[p.b]) continue;
    ua[p.a] = ub[p.b] = true;
    ++s.tp;
    s.position_error_sum += p.d;
    if (moving_class_kind(truth[p.b].cls) == tracking::ObjectClass::Pedestrian) ++s.tp_pedestrian;
    else ++s.tp_vehicle;
  }
  for (std::size_t a = 0; a < moving.size(); ++a) {
    if (ua[a]) continue;
    ++s.fp;
    if (verbose) std::printf("%s FP track %u at (%.1f, %.1f)\n", tag, moving[a].id, moving[a].x, moving[a].y);
  }
  for (std::size_t b = 0; b < truth.size(); ++b) {
    if (moving_class_kind(truth[b].cls) == tracking::ObjectClass::Pedestrian) ++s.truth_pedestrian;
    else ++s.truth_vehicle;
    if (ub[b]) continue;
    ++s.fn;
    if (verbose) {
      std::printf("%s FN class %u instance %u, %d points at (%.1f, %.1f)\n", tag, truth[b].cls, truth[b].instance,
                  truth[b].points, truth[b].x, truth[b].y);
    }
  }
}

}  // namespace terraind::test
