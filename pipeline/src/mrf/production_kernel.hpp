// The vector kernel of the production sampler (internal to the pipeline library).
//
// Storage: the grid is split into its 4 colour classes c = px + 2 * py (cell (ix, iy) has
// px = ix mod 2, py = iy mod 2); plane c holds the cells (2x + px, 2y + py) at padded row
// y + 1, padded column x + 1, with a border of empty entries all round. Cells of one colour are
// never 8-neighbours, so a whole plane is updated at once (exact Gibbs, [GLGG11]); and every
// neighbour of a cell of plane c lies in another plane at column offset -1, 0 or +1 and row
// offset -1, 0 or +1, so the neighbours of consecutive cells are consecutive in memory: plain
// unaligned vector loads, no gathers, no bounds checks.
//
// A label is stored one-hot: Street 1, Rough 1 << 8, Obstacle 1 << 16, Unknown / border 0.
// The sum of the 4 axis neighbours' codes holds in byte l the number of axis neighbours with
// label l (at most 4), likewise for the diagonal ones: no compares per label.
#pragma once

#include <cstddef>
#include <cstdint>

namespace terraind::mrf::detail {

inline constexpr std::uint32_t kCodeStreet = 1U;
inline constexpr std::uint32_t kCodeRough = 1U << 8U;
inline constexpr std::uint32_t kCodeObstacle = 1U << 16U;

/// One padded plane row's state for the frozen rows of the kernel; all but `cells` 0 at the
/// start of a run.
struct PlaneRow {
  int cells = 0;              ///< sampled cells of the row
  std::uint32_t updated = 0;  ///< colour phase (SweepParams::phase) of the row's last update
  std::uint32_t changed = 0;  ///< phase in which a label of the row last changed
  bool frozen = false;        ///< every sampled cell of it was frozen at its last update
};

struct PlaneSet {
  int width = 0;                ///< grid cells along x
  int height = 0;
  int plane_width[2] = {0, 0};  ///< by px: cells of the plane per row
  int plane_height[2] = {0, 0}; ///< by py
  std::ptrdiff_t stride = 0;    ///< elements per padded row (>= widest plane + 2 + max lanes)
  std::ptrdiff_t plane_size = 0;  ///< elements per plane
  std::uint32_t* codes = nullptr;   ///< [4][plane_size]
  std::uint32_t* active = nullptr;  ///< [4][plane_size]: ~0 for a sampled cell, 0 otherwise
  float* unary = nullptr;           ///< [4 * 3][plane_size]: alpha * E_f per label
  /// [4][plane_size]: Problem::trail_prior per cell, 0 in the border; nullptr where the
  /// problem has none (or only zeros): the kernel's plain Potts path.
  float* prior = nullptr;
  /// Per plane and padded row: padded columns [span_begin, span_end) hold every sampled cell
  /// of the row (empty when begin >= end); the kernel skips the rest (Fixed cells far from
  /// data fill a large part of the bigger grids). [4][span_stride].
  int* span_begin = nullptr;
  int* span_end = nullptr;
  std::ptrdiff_t span_stride = 0;
  /// Per plane and padded row (like the spans): the state of the kernel's frozen rows.
  PlaneRow* rows = nullptr;

  [[nodiscard]] std::uint32_t* codes_row(int plane, int padded_row) const {
    return codes + plane * plane_size + padded_row * stride;
  }
  [[nodiscard]] std::uint32_t* active_row(int plane, int padded_row) const {
    return active + plane * plane_size + padded_row * stride;
  }
  [[nodiscard]] float* prior_row(int plane, int padded_row) const {
    return prior + plane * plane_size + padded_row * stride;
  }
  [[nodiscard]] float* unary_row(int plane, int label_index, int padded_row) const {
    return unary + (plane * 3 + label_index) * plane_size + padded_row * stride;
  }
};

/// The widest vector the kernel may use on any target, in 32-bit lanes (SVE up to 2048 bits).
inline constexpr int kMaxLanes = 64;

struct SweepParams {
  float inv_temperature = 1.0F;
  float beta = 0.0F;
  float beta_diag = 0.0F;
  std::uint32_t key1 = 0;  ///< SweepKeys of random.hpp
  std::uint32_t key2 = 0;
  bool frozen_shortcut = true;  ///< SamplerConfig::frozen_shortcut
  /// Colour phase of the run, 1 + 4 * sweep + colour index: later phases have larger numbers
  /// and temperatures that are not higher (the schedule never heats up).
  std::uint32_t phase = 1;
  /// The schedule never heats up (cooling <= 1): frozen rows may be skipped (above).
  bool never_heats = true;
};

/// log2 gap between the most likely label and each other one beyond which a heat-bath draw
/// can only give the most likely label: the others' weights sum to at most 2^-26, below the
/// least uniform counter_uniform() draws (2^-24), and 1 + 2^-26 rounds to 1 in float.
inline constexpr float kFrozenGapLog2 = 27.0F;

struct SweepCounts {
  int changes = 0;  ///< labels that changed
  int frozen = 0;   ///< sites drawn by the frozen shortcut (active lanes only)
};

/// One heat-bath update of the plane rows [row_begin, row_end) (unpadded plane rows) of plane
/// `plane`. With the frozen shortcut, a row whose sampled cells were all frozen at its last
/// update, and none of whose neighbour rows (in the other planes) changed since, is skipped:
/// its conditionals are what they were, the temperature is not higher, so every log2 gap is at
/// least what it was, the likeliest labels are the same, and so are the draws.
SweepCounts sweep_plane_rows(const PlaneSet& planes, int plane, int row_begin, int row_end,
                             const SweepParams& params);

/// For tests: the kernel's conditional energies of the sites of plane rows [row_begin,
/// row_end), relative per cell (alpha * E_f(l) - 2 * sum_j w_j [l_j == l], with the trail
/// prior's terms where there is one), written like the unary planes into out
/// ([4 * 3][plane_size]).
void plane_energies(const PlaneSet& planes, int plane, int row_begin, int row_end, float beta,
                    float beta_diag, float* out);

/// Lanes of the kernel's float vectors on this CPU (<= kMaxLanes).
int kernel_lanes();

/// Name of the SIMD target the kernel runs on here.
const char* kernel_target_name();

}  // namespace terraind::mrf::detail
