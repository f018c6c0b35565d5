// The contract between the terrain model (grid, features, trained Gaussians) and the
// Gibbs samplers. Thesis 4.3.4, eq. 4.3-4.5.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "terraind/pipeline/terrain.hpp"

namespace terraind::mrf {

inline constexpr int kMaxFeatures = 12;
/// Most components of a label's Gaussian mixture (FeatureModel::components).
inline constexpr int kMaxComponents = 8;
/// Labels the sampler chooses between. Unknown is never sampled: it is the rejection label
/// of cells fixed as "no data, too far from data" (see CellState::Fixed).
inline constexpr std::array<Terrain, 3> kSampledLabels = {Terrain::Street, Terrain::Rough,
                                                          Terrain::Obstacle};

/// One component of a label's mixture: a weight and a Gaussian per feature (diagonal).
struct MixtureComponent {
  float weight = 0.0F;
  std::array<float, kMaxFeatures> mean{};
  std::array<float, kMaxFeatures> stddev{};
};

/// Per-label Gaussian per feature (eq. 4.4). Index [label][feature], label by Terrain code;
/// row 0 (Unknown) is unused.
struct FeatureModel {
  int num_features = 2;
  std::array<std::array<float, kMaxFeatures>, kNumTerrain> mean{};
  std::array<std::array<float, kMaxFeatures>, kNumTerrain> stddev{};
  /// Optional refinement: a label with components[l] of 2..kMaxComponents has the density
  /// sum_c w_c prod_k N(f_k; mixture[l][c].mean[k], mixture[l][c].stddev[k]) in place of the
  /// single Gaussian, so E_f(l) = -log of it (weights summing to 1). mean/stddev then keep the
  /// label's overall moments, which the classifier's neutral feature values and intensity range
  /// use. 0 or 1: the single Gaussian of eq. 4.4.
  std::array<int, kNumTerrain> components{};
  std::array<std::array<MixtureComponent, kMaxComponents>, kNumTerrain> mixture{};
  /// Per-label offset added to E_f (a label prior, -log P(l) up to a constant; all 0: eq. 4.4
  /// as the thesis writes it). Index by Terrain code.
  std::array<float, kNumTerrain> bias{};
  /// Optional: the fraction of a label's cells that do not measure feature k (a sparse
  /// cell's shape features, ...), in [0, 1). Where it is > 0, E_f(l) gains -log(rate) for a
  /// cell without the feature (NaN) and -log(1 - rate) for one with it: whether a feature is
  /// measured is itself evidence (far terrain is sparse more often than near road). 0: no
  /// term, an unmeasured feature is only marginalised out. Index [label][feature].
  std::array<std::array<float, kMaxFeatures>, kNumTerrain> unmeasured{};
};

enum class CellState : std::uint8_t {
  Fixed = 0,     ///< stays Unknown, never sampled (no data within the fill radius)
  NoData = 1,    ///< sampled from its neighbours only (feature energy 0)
  Data = 2,      ///< has features: full energy of eq. 4.5
};

/// One MRF instance, built once per scan into preallocated storage.
struct Problem {
  int width = 0;   ///< cells along x
  int height = 0;  ///< cells along y; cell (ix, iy) at iy * width + ix
  FeatureModel model;
  float alpha = 0.4F;      ///< eq. 4.5 weight of the feature energy
  float beta = 0.8F;       ///< eq. 4.3 weight of a 4-neighbour
  float beta_diag = 0.8F / 1.41421356F;  ///< weight of a diagonal neighbour (by distance)
  std::vector<CellState> state;   ///< width * height
  std::vector<float> features;    ///< (iy * width + ix) * model.num_features + k
  /// Labels carried over from earlier scans with egomotion (thesis 4.5): empty (none), or
  /// width * height codes. A NoData cell whose code is a sampled label c has the extra unary
  /// E_c(l) = carry_weight for l != c, 0 for l == c (energy.hpp); other codes, and Data and
  /// Fixed cells, have none.
  std::vector<Terrain> carried;
  float carry_weight = 0.0F;
  /// Trails and predictions of moving vehicles and pedestrians (thesis 6.2, eq. 6.6-6.7):
  /// empty (none), or width * height values I_i >= 0. Two neighbours i, j both Street have the
  /// pair term -w_ij (1 + (I_i + I_j) / 2) in place of -w_ij, both Rough -w_ij (1 - (I_i +
  /// I_j) / 2); Obstacle pairs and unequal pairs are unchanged (energy.hpp).
  std::vector<float> trail_prior;
};

/// Annealing schedule (thesis 2.9 / 4.4.1): T_s = max(t_end, t_start * cooling^s) for sweep s.
struct Schedule {
  int sweeps = 20;
  float t_start = 1.0F;
  float cooling = 0.85F;
  float t_end = 0.05F;
  /// Stop early once a sweep changes fewer than this fraction of the sampled cells
  /// (0 disables the stopping rule).
  float stop_change_fraction = 0.0F;
  /// Start from the labels passed in (the previous scan's, carried over with egomotion) where
  /// they are valid sampled labels; otherwise every sampled cell is initialised afresh (see
  /// docs/mrf.md "Initialisation").
  bool warm_start = false;
};

/// Temperature of sweep s (0-based): T_s = max(t_end, t_start * cooling^s).
inline double temperature(const Schedule& schedule, int sweep) {
  const double t = static_cast<double>(schedule.t_start) *
                   std::pow(static_cast<double>(schedule.cooling), sweep);
  return std::max(static_cast<double>(schedule.t_end), t);
}

}  // namespace terraind::mrf
