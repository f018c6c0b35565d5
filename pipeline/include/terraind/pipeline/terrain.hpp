// Terrain labels and the sensor-centred 2D grid geometry (thesis 4.3.1).
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

namespace terraind {

/// Cell / point labels. The numeric values are the on-disk codes of DESIGN.md
/// (per-point .u8 files and grid .pgm files): 0 unknown, 1 street, 2 rough, 3 obstacle.
enum class Terrain : std::uint8_t { Unknown = 0, Street = 1, Rough = 2, Obstacle = 3 };
inline constexpr int kNumTerrain = 4;

/// The label's name as label maps, model files and messages write it.
[[nodiscard]] constexpr const char* terrain_name(Terrain t) {
  constexpr const char* kNames[kNumTerrain] = {"unknown", "street", "rough", "obstacle"};
  return kNames[static_cast<int>(t) & 3];
}

/// Square grid centred on the sensor, levelled with the mounting roll/pitch, keeping the
/// sensor's own x (forward) and y (left) axes. Cell (ix, iy) is stored at iy * cells + ix;
/// ix grows with x, iy grows with y, both counted from the minimum corner.
struct GridGeometry {
  double cell_m = 0.51282;  ///< thesis 4.3.1: 51.282 cm
  int cells = 117;          ///< cells per side (60 m / 0.51282 m)

  /// cells = round(size_m / cell_m): 20 m -> 39, 40 -> 78, 60 -> 117, 80 -> 156, 100 -> 195.
  static GridGeometry from_size(double size_m, double cell_m) {
    GridGeometry g;
    g.cell_m = cell_m;
    g.cells = static_cast<int>(std::lround(size_m / cell_m));
    return g;
  }
  [[nodiscard]] double size_m() const { return cells * cell_m; }
  /// x (and y) of the grid's minimum corner: the sensor sits at the centre.
  [[nodiscard]] double origin_m() const { return -0.5 * size_m(); }
  [[nodiscard]] int num_cells() const { return cells * cells; }
  [[nodiscard]] double center_m(int i) const { return origin_m() + (i + 0.5) * cell_m; }
  /// Column (or row) of a coordinate, clamped to [-1, cells]: -1 before the grid (NaN too),
  /// cells beyond it. Compared as a double before it becomes an int, so that the bounds of a
  /// loop over a shape's cells hold for any shape, however far away.
  [[nodiscard]] int clamped_index(double v_m) const {
    const double f = std::floor((v_m - origin_m()) / cell_m);
    if (!(f >= 0.0)) return -1;
    if (f >= cells) return cells;
    return static_cast<int>(f);
  }
  /// Cell of a point; false when it lies outside the grid (however far, or NaN).
  [[nodiscard]] bool cell_of(double x_m, double y_m, int& ix, int& iy) const {
    const double fx = (x_m - origin_m()) / cell_m;
    const double fy = (y_m - origin_m()) / cell_m;
    // compared as doubles before they become ints: a far point's would not fit in one
    if (!(fx >= 0.0 && fx < cells) || !(fy >= 0.0 && fy < cells)) return false;  // NaN too
    ix = static_cast<int>(fx);
    iy = static_cast<int>(fy);
    return true;
  }
};

/// A classified grid. Storage preallocated once (cells * cells), reused every scan.
struct LabelGrid {
  GridGeometry geometry;
  std::vector<Terrain> labels;  ///< iy * cells + ix

  LabelGrid() = default;
  explicit LabelGrid(const GridGeometry& g)
      : geometry(g), labels(static_cast<std::size_t>(g.num_cells()), Terrain::Unknown) {}
  [[nodiscard]] Terrain at(int ix, int iy) const {
    return labels[static_cast<std::size_t>(iy * geometry.cells + ix)];
  }
  Terrain& at(int ix, int iy) { return labels[static_cast<std::size_t>(iy * geometry.cells + ix)]; }
};

}  // namespace terraind
