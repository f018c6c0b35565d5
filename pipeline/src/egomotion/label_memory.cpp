// Label memory carried with egomotion (thesis 4.5).
#include "terraind/pipeline/egomotion/label_memory.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace terraind::egomotion {

LabelMemory::LabelMemory(const GridGeometry& geometry, const LabelMemoryConfig& config)
    : geometry_(geometry), config_(config) {
  if (config.max_age_scans < 1 || config.max_age_scans > 250) {
    throw std::invalid_argument("label memory: max_age_scans must be 1-250");
  }
  if (geometry.cells < 1 || !(geometry.cell_m > 0.0)) {
    throw std::invalid_argument("label memory: the grid has no cells");
  }
  const auto n = static_cast<std::size_t>(geometry.num_cells());
  labels_.assign(n, Terrain::Unknown);
  next_labels_.assign(n, Terrain::Unknown);
  age_.assign(n, 0);
  next_age_.assign(n, 0);
}

void LabelMemory::reset() {
  std::fill(labels_.begin(), labels_.end(), Terrain::Unknown);
  std::fill(age_.begin(), age_.end(), std::uint8_t{0});
  carried_cells_ = 0;
}

void LabelMemory::advance(const Pose2d& previous_from_current) {
  const int n = geometry_.cells;
  const double c = std::cos(previous_from_current.yaw_rad);
  const double s = std::sin(previous_from_current.yaw_rad);
  const auto max_age = static_cast<std::uint8_t>(config_.max_age_scans);
  int carried = 0;
  if (carried_cells_ == 0) {  // nothing to move
    std::fill(next_labels_.begin(), next_labels_.end(), Terrain::Unknown);
  } else {
    for (int iy = 0; iy < n; ++iy) {
      const double y = geometry_.center_m(iy);
      for (int ix = 0; ix < n; ++ix) {
        const double x = geometry_.center_m(ix);
        // The cell centre in the previous scan's frame; the old cell holding it (nearest cell).
        const double px = c * x - s * y + previous_from_current.x_m;
        const double py = s * x + c * y + previous_from_current.y_m;
        const auto i = static_cast<std::size_t>(iy * n + ix);
        int jx = 0, jy = 0;
        Terrain t = Terrain::Unknown;
        std::uint8_t a = 0;
        if (geometry_.cell_of(px, py, jx, jy)) {
          const auto j = static_cast<std::size_t>(jy * n + jx);
          if (labels_[j] != Terrain::Unknown && age_[j] < max_age) {
            t = labels_[j];
            a = static_cast<std::uint8_t>(age_[j] + 1);
          }
        }
        next_labels_[i] = t;
        next_age_[i] = a;
        carried += t != Terrain::Unknown ? 1 : 0;
      }
    }
  }
  labels_.swap(next_labels_);
  age_.swap(next_age_);
  carried_cells_ = carried;
}

void LabelMemory::record(std::span<const Terrain> labels, std::span<const mrf::CellState> state) {
  const std::size_t n = std::min({labels.size(), state.size(), labels_.size()});
  int carried = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (state[i] == mrf::CellState::Data) {
      labels_[i] = labels[i];
      age_[i] = 0;
    }
    carried += labels_[i] != Terrain::Unknown ? 1 : 0;
  }
  carried_cells_ = carried;
}

}  // namespace terraind::egomotion
