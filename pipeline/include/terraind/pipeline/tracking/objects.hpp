// Object candidates of one scan (thesis 5.1.3 and 5.2.3.1-5.2.3.2): the points between
// min_height_m and max_height_m above the terrain classifier's ground elevation of their cell
// are object points; 8-connected grid cells holding object points are clustered; each cluster
// small enough to be a vehicle or a pedestrian becomes a Detection with an oriented box fitted
// to its points. The classes are those of thesis chapter 5: a vehicle is a rectangle (length
// along its heading, width across), a pedestrian a cylinder. Everything is allocated at
// construction; extract() allocates nothing.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "terraind/pipeline/egomotion/icp2d.hpp"
#include "terraind/pipeline/point.hpp"
#include "terraind/pipeline/terrain.hpp"

namespace terraind::terrain {
class TerrainClassifier;
}

namespace terraind::tracking {

enum class ObjectClass : std::uint8_t {
  Other = 0,       ///< neither shape: never becomes a track
  Vehicle = 1,     ///< car, truck, bus, motorcycle, bicycle with rider (a rectangle)
  Pedestrian = 2,  ///< a person (a cylinder)
};
const char* to_string(ObjectClass c);

struct ObjectConfig {
  /// Object points: this high above their cell's ground and no higher than max_height_m (a
  /// canopy or a roof above the road is not an object on it).
  double min_height_m = 0.3;
  double max_height_m = 2.5;
  /// A cluster needs this many object points.
  int min_points = 5;
  /// A cluster whose cells span more than this along x or y is background (a wall, a hedge,
  /// a row of parked cars): never a candidate.
  double max_extent_m = 12.0;
  /// Pedestrian: the box's longer side at most this, its top in [pedestrian_min_top_m,
  /// pedestrian_max_top_m] above the ground.
  double pedestrian_max_size_m = 1.2;
  double pedestrian_min_top_m = 1.0;
  double pedestrian_max_top_m = 2.3;
  /// Vehicle: the longer side in (pedestrian_max_size_m, vehicle_max_length_m], the top at
  /// least vehicle_min_top_m above the ground.
  double vehicle_max_length_m = 12.0;
  double vehicle_min_top_m = 0.7;
  /// ... and its shorter side at most this (a truck is 2.55 m wide; wider boxes were
  /// vegetation on the SemanticKITTI scans).
  double vehicle_max_width_m = 3.0;
  /// Orientations the box fit tries over [0, 90) degrees (then it refines around the best in
  /// steps a sixth as large: 9 degrees, then 1.5).
  int fit_angles = 10;
  /// Points per cluster the box fit uses (evenly thinned beyond).
  int fit_max_points = 256;
  /// Detections per scan; more are counted in ObjectStats::dropped.
  int max_detections = 256;
};

/// One candidate in the levelled grid frame of its scan.
struct Detection {
  float x_m = 0.0F;       ///< box centre
  float y_m = 0.0F;
  float yaw_rad = 0.0F;   ///< direction of the length, (-pi/2, pi/2]
  float length_m = 0.0F;  ///< along yaw (>= width_m)
  float width_m = 0.0F;
  float top_m = 0.0F;     ///< highest object point above the ground
  int points = 0;
  ObjectClass cls = ObjectClass::Other;
  int cluster = -1;       ///< its cluster in ObjectExtractor::cluster_of_cell()
  int ix0 = 0, iy0 = 0, ix1 = -1, iy1 = -1;  ///< the cluster's cells lie in this box
};

struct ObjectStats {
  int object_points = 0;  ///< points in the height band
  int clusters = 0;       ///< connected groups of object cells
  int too_large = 0;      ///< clusters over max_extent_m (background)
  int too_small = 0;      ///< clusters under min_points
  int detections = 0;     ///< of which Vehicle or Pedestrian: candidates for tracks
  int dropped = 0;        ///< beyond max_detections
};

class ObjectExtractor {
 public:
  /// Throws std::invalid_argument for an inconsistent configuration.
  ObjectExtractor(const GridGeometry& geometry, const ObjectConfig& config, std::size_t max_points);

  /// The candidates of the scan the classifier has just binned (after compute_features, or in
  /// classify's before_problem). `points` are that scan's points.
  std::span<const Detection> extract(std::span<const Point> points,
                                     const terrain::TerrainClassifier& classifier);

  /// Fits the oriented box of a set of points (levelled x, y) by the closeness criterion over
  /// fit_angles orientations and a refinement (search-based rectangle fitting); fills x, y,
  /// yaw, length, width.
  void fit_box(std::span<const float> xy, Detection& d) const;
  /// The class of a fitted box by its size and top (ObjectConfig).
  [[nodiscard]] ObjectClass classify_box(const Detection& d) const;

  /// Per cell of the last scan: the number of object points it held (saturating at 255).
  [[nodiscard]] std::span<const std::uint8_t> object_cells() const { return object_cells_; }
  /// Per cell of the last scan: its cluster (Detection::cluster), -1 none.
  [[nodiscard]] std::span<const std::int32_t> cluster_of_cell() const { return component_; }
  [[nodiscard]] const ObjectStats& stats() const { return stats_; }
  [[nodiscard]] const ObjectConfig& config() const { return config_; }
  [[nodiscard]] std::span<const Detection> detections() const {
    return {detections_.data(), static_cast<std::size_t>(stats_.detections)};
  }

 private:
  GridGeometry geometry_;
  ObjectConfig config_;
  std::size_t max_points_;
  std::vector<std::uint8_t> object_cells_;
  std::vector<float> top_;                 // per cell: highest object point above ground
  std::vector<std::int32_t> component_;    // per cell: cluster index, -1 none
  std::vector<std::int32_t> queue_;
  std::vector<std::int32_t> cluster_points_, cluster_start_, cluster_fill_;
  std::vector<std::uint8_t> cluster_ok_;
  std::vector<float> cluster_top_;
  std::vector<std::array<int, 4>> cluster_box_;  // min ix, min iy, max ix, max iy
  std::vector<float> xy_;                  // object points' x, y grouped by cluster
  std::vector<std::int32_t> object_points_;  // indices of the scan's object points
  std::vector<float> fit_xy_;
  std::vector<Detection> detections_;
  ObjectStats stats_;
};

/// Cells of `geometry` whose centre lies inside a shape grown by `margin_m`: a vehicle is a
/// rectangle (length along yaw, width across), a pedestrian a disc of diameter length. The
/// pose is in the grid's frame. fn(cell index) for each.
template <class Fn>
void for_each_cell_in_shape(const GridGeometry& geometry, ObjectClass cls, double x, double y, double yaw,
                            double length, double width, double margin_m, Fn&& fn) {
  const double hl = 0.5 * length + margin_m;
  const double hw = (cls == ObjectClass::Pedestrian ? 0.5 * length : 0.5 * width) + margin_m;
  const double reach = cls == ObjectClass::Pedestrian ? hl : std::hypot(hl, hw);
  const double origin = geometry.origin_m();
  const int n = geometry.cells;
  // clamped as doubles: a shape 1e30 m out (or NaN) covers no cell and casts no huge value
  const int x0 = std::max(0, geometry.clamped_index(x - reach));
  const int x1 = std::min(n - 1, geometry.clamped_index(x + reach));
  const int y0 = std::max(0, geometry.clamped_index(y - reach));
  const int y1 = std::min(n - 1, geometry.clamped_index(y + reach));
  const double c = std::cos(yaw), s = std::sin(yaw);
  for (int iy = y0; iy <= y1; ++iy) {
    const double dy = origin + (iy + 0.5) * geometry.cell_m - y;
    for (int ix = x0; ix <= x1; ++ix) {
      const double dx = origin + (ix + 0.5) * geometry.cell_m - x;
      bool in = false;
      if (cls == ObjectClass::Pedestrian) {
        in = dx * dx + dy * dy <= hl * hl;
      } else {
        const double along = c * dx + s * dy;
        const double across = -s * dx + c * dy;
        in = std::abs(along) <= hl && std::abs(across) <= hw;
      }
      if (in) fn(iy * n + ix);
    }
  }
}

/// The cells a shape covers, for the prior and the pictures: those whose centre lies inside it
/// grown by half a cell.
template <class Fn>
void for_each_covered_cell(const GridGeometry& geometry, ObjectClass cls, double x, double y, double yaw,
                           double length, double width, Fn&& fn) {
  for_each_cell_in_shape(geometry, cls, x, y, yaw, length, width, 0.5 * geometry.cell_m, std::forward<Fn>(fn));
}

/// Where the scene changed between two scans, the evidence of motion of thesis 5.1.4 (after
/// Petrovskaya and Thrun): a moving object occupies space that was seen free in the scan before
/// and frees space it held. A cell is seen free when it holds points, none of them object
/// points, and none of its 8 neighbours holds object points (the margin keeps the edges of
/// static objects, moved by the egomotion onto the next cell, from looking like change).
class ChangeMaps {
 public:
  explicit ChangeMaps(const GridGeometry& geometry);
  /// After ObjectExtractor::extract: the current scan's maps become the previous ones, moved by
  /// `previous_from_current` (nullptr: no previous scan to compare with).
  void update(const ObjectExtractor& objects, const terrain::TerrainClassifier& classifier,
              const egomotion::Pose2d* previous_from_current);
  /// Cells of detection d's cluster that were seen free in the previous scan.
  [[nodiscard]] int newly_occupied(const ObjectExtractor& objects, const Detection& d) const;
  /// Cells now seen free that held object points in the previous scan, inside a box given in
  /// the current frame (the object's previous box).
  [[nodiscard]] int vacated(double x, double y, double yaw, double length, double width) const;
  [[nodiscard]] bool has_previous() const { return has_previous_; }

 private:
  /// The previous scan's cell holding the centre of current cell c; -1 outside.
  [[nodiscard]] int previous_cell(int c) const;
  GridGeometry geometry_;
  std::vector<std::uint8_t> free_, prev_free_, object_, prev_object_;
  egomotion::Pose2d motion_;
  double cos_ = 1.0, sin_ = 0.0;
  bool has_previous_ = false;
};

}  // namespace terraind::tracking
