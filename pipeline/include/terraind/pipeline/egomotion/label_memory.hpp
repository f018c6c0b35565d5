// Classification results carried over time with egomotion (thesis 4.5, Figure 4.9): the cells
// of the sensor-centred grid that a scan saw are remembered with their labels; each new scan's
// motion moves that memory into the new grid (every cell centre of the new grid transformed
// into the previous grid and looked up there), and the MRF reads it where the new scan has no
// data (mrf::Problem::carried): the blind zone round the vehicle, gaps behind obstacles, small
// holes in the data. A remembered label ages by one per scan and is forgotten after
// max_age_scans, so only short gaps in time are bridged and larger regions without data (holes,
// descents) come back to Unknown.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "terraind/pipeline/egomotion/icp2d.hpp"
#include "terraind/pipeline/mrf/problem.hpp"
#include "terraind/pipeline/terrain.hpp"

namespace terraind::egomotion {

struct LabelMemoryConfig {
  /// A label seen this many scans ago is still carried; one older is forgotten (>= 1).
  int max_age_scans = 5;
};

/// Storage for one grid geometry, allocated at construction; nothing allocates per scan.
class LabelMemory {
 public:
  /// Throws std::invalid_argument for max_age_scans < 1 or a grid without cells.
  LabelMemory(const GridGeometry& geometry, const LabelMemoryConfig& config);

  /// Forgets everything (the first scan, egomotion lost, a gap in the scans).
  void reset();

  /// Moves the memory into the frame of the next scan. `previous_from_current` maps a point of
  /// the new scan's (levelled) grid frame into the previous scan's: what Icp2d::align returns
  /// for the new scan aligned to the previous one. Cells whose centre falls outside the old
  /// grid, or on a forgotten cell, carry nothing.
  void advance(const Pose2d& previous_from_current);

  /// Remembers the current scan: every cell the scan saw (state Data: it had features) takes
  /// labels[c] at age 0 (an Unknown label there is forgotten); the other cells keep what was
  /// carried into them, not what the MRF filled in there, so that fill never feeds on itself.
  void record(std::span<const Terrain> labels, std::span<const mrf::CellState> state);

  /// Per cell of the current grid: the label carried into it (Unknown: none).
  [[nodiscard]] std::span<const Terrain> carried() const { return labels_; }
  /// Per cell: scans since the carried label was seen (meaningful where carried() is not Unknown).
  [[nodiscard]] std::span<const std::uint8_t> age() const { return age_; }
  /// Cells carrying a label.
  [[nodiscard]] int carried_cells() const { return carried_cells_; }
  [[nodiscard]] const GridGeometry& geometry() const { return geometry_; }
  [[nodiscard]] const LabelMemoryConfig& config() const { return config_; }

 private:
  GridGeometry geometry_;
  LabelMemoryConfig config_;
  std::vector<Terrain> labels_, next_labels_;
  std::vector<std::uint8_t> age_, next_age_;
  int carried_cells_ = 0;
};

}  // namespace terraind::egomotion
