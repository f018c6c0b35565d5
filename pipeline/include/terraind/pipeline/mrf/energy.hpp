// Energy of the terrain MRF, thesis 4.3.4 (eq. 4.3-4.5) with the Potts model of eq. 2.37.
//
// For a cell i with label l (one of kSampledLabels):
//
//   E_i(l) = sum_{j in N8(i)} w_ij * delta(l, l_j)  +  alpha * E_f,i(l)             (eq. 4.5)
//
//   delta(a, b) = -1 if a == b, +1 otherwise                                      (eq. 2.37)
//   w_ij        = beta for the 4 axis neighbours, beta_diag for the 4 diagonal ones
//                 (the neighbour's weight by its distance, eq. 4.3)
//   E_f,i(l)    = sum_k (f_ik - mu_lk)^2 / (2 sigma_lk^2) + log(sqrt(2 pi) sigma_lk)  (eq. 4.4)
//                 for a Data cell, 0 for a NoData cell. A feature the cell does not measure
//                 (NaN) has no term: the density of the measured ones, which is the
//                 Gaussian (or mixture) marginalised over the missing feature.
//
// plus, for a NoData cell holding a label c_i carried over from earlier scans (Problem::carried,
// thesis 4.5), the carry-over term
//
//   E_c,i(l)    = gamma if l != c_i, 0 if l == c_i       (gamma = Problem::carry_weight)
//
// so a cell the lidar does not see this scan keeps what was seen there before unless its
// neighbours outweigh it.
//
// With trails of moving objects (Problem::trail_prior, thesis 6.2), delta becomes the delta' of
// eq. 6.6 with I of eq. 6.7: for two neighbours with the same label,
//
//   delta'(Street, Street) = -1 - (I_i + I_j) / 2,   delta'(Rough, Rough) = -1 + (I_i + I_j) / 2,
//
// Obstacle and unequal pairs as before. The thesis writes I of the site alone (I_i); the mean
// of the pair's two values keeps each pair's term symmetric, so exp(-E/T) is still a Gibbs
// distribution that the samplers sample exactly (it is the thesis' value wherever I is the same
// on both sides).
//
// Neighbours outside the grid do not exist (no term). Fixed cells keep the label Unknown, are
// never sampled, and as neighbours are "different" from every sampled label (+w_ij for all l),
// so they add the same constant to every label's energy and change no conditional.
//
// The Gibbs sampler at temperature T draws l with p(l) proportional to exp(-E_i(l) / T): a site's
// conditional uses each of its neighbours once. The energy of a whole labelling,
//
//   E(x) = sum_{unordered pairs {i,j}, both not Fixed} w_ij * delta(x_i, x_j)
//          + sum_{Data cells i} alpha * E_f,i(x_i) + sum_{NoData cells i} E_c,i(x_i),
//
// counts each pair once. The conditional of exp(-E(x)/T) at site i contains each of i's pairs
// once, so E(x_i = a) - E(x_i = b) = E_i(a) - E_i(b): sequential Gibbs with the site energy
// samples exactly exp(-E(x)/T) / Z. Pairs with a Fixed cell are a constant and left out of E.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <span>

#include "terraind/pipeline/mrf/problem.hpp"
#include "terraind/pipeline/mrf/random.hpp"
#include "terraind/pipeline/terrain.hpp"

namespace terraind::mrf {

inline constexpr int kNumSampled = static_cast<int>(kSampledLabels.size());

/// Index of a label in kSampledLabels; -1 for Unknown or an invalid code.
inline int sampled_index(Terrain t) {
  switch (t) {
    case Terrain::Street: return 0;
    case Terrain::Rough: return 1;
    case Terrain::Obstacle: return 2;
    case Terrain::Unknown: break;
  }
  return -1;
}

struct Neighbour {
  int dx;
  int dy;
  bool diagonal;
};
/// The 8-neighbourhood (second-order system of thesis Figure 2.1 (b)).
inline constexpr std::array<Neighbour, 8> kNeighbours = {{{-1, -1, true},
                                                          {0, -1, false},
                                                          {1, -1, true},
                                                          {-1, 0, false},
                                                          {1, 0, false},
                                                          {-1, 1, true},
                                                          {0, 1, false},
                                                          {1, 1, true}}};

/// What is wrong with a problem, labels array, schedule or grid size (checked on every call:
/// the samplers never trust their input).
enum class ProblemStatus : std::uint8_t {
  Ok = 0,
  BadDimensions,     ///< width or height < 1
  TooLarge,          ///< more cells per side than the sampler was built for
  BadStateSize,      ///< state.size() != width * height
  BadFeatureCount,   ///< model.num_features outside 1..kMaxFeatures
  BadFeatureSize,    ///< features.size() != width * height * num_features
  BadLabelsSize,     ///< labels.size() != width * height
  BadModel,          ///< a sampled label's stddev not finite and > 0, a mean not finite, a
                     ///< bad mixture, or an unmeasured rate outside [0, 1)
  BadFeatureValue,   ///< a Data cell's feature is infinite (NaN is "not measured")
  BadCellState,      ///< a state byte that is not Fixed, NoData or Data
  BadWeights,        ///< alpha, beta or beta_diag not finite
  BadSchedule,       ///< sweeps < 0, temperatures not finite and > 0, cooling <= 0
  BadCarried,        ///< carried not empty and not width * height codes 0-3, or carry_weight
                     ///< not finite and >= 0
  BadPrior,          ///< trail_prior not empty and not width * height finite values >= 0
};
const char* to_string(ProblemStatus status);

ProblemStatus validate(const Problem& problem, std::size_t labels_size);
ProblemStatus validate(const Schedule& schedule);

/// E_f(l) of eq. 4.4 for one feature vector f, written plainly (no alpha, with the label's
/// bias); with a mixture (FeatureModel::components), -log sum_c w_c N_c(f) + bias. A NaN
/// feature (not measured) is left out: its factor of each Gaussian integrates to 1.
inline double feature_energy(const FeatureModel& model, const float* f, Terrain label) {
  const auto l = static_cast<std::size_t>(label);
  const int nf = model.num_features;
  auto gaussian_energy = [nf, f](const auto& mean, const auto& stddev) {
    double e = 0.0;
    for (int k = 0; k < nf; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      if (std::isnan(f[k])) continue;
      const double sigma = stddev[kk];
      const double d = static_cast<double>(f[k]) - mean[kk];
      e += d * d / (2.0 * sigma * sigma) + std::log(std::sqrt(2.0 * std::numbers::pi) * sigma);
    }
    return e;
  };
  const int nc = model.components[l];
  double e = 0.0;
  if (nc <= 1) {
    e = gaussian_energy(model.mean[l], model.stddev[l]);
  } else {
    // -log sum_c w_c exp(-g_c), taken relative to the smallest g_c: far from every component
    // (g_c above about 745) the density itself is 0 in double and its log -inf.
    std::array<double, kMaxComponents> g{};
    double gmin = std::numeric_limits<double>::infinity();
    for (int c = 0; c < nc; ++c) {
      const MixtureComponent& m = model.mixture[l][static_cast<std::size_t>(c)];
      g[static_cast<std::size_t>(c)] = gaussian_energy(m.mean, m.stddev);
      gmin = std::min(gmin, g[static_cast<std::size_t>(c)]);
    }
    double density = 0.0;
    for (int c = 0; c < nc; ++c) {
      const MixtureComponent& m = model.mixture[l][static_cast<std::size_t>(c)];
      density += static_cast<double>(m.weight) * std::exp(gmin - g[static_cast<std::size_t>(c)]);
    }
    e = gmin - std::log(density);
  }
  e += model.bias[l];
  // FeatureModel::unmeasured
  for (int k = 0; k < nf; ++k) {
    const double rate = model.unmeasured[l][static_cast<std::size_t>(k)];
    if (rate > 0.0) e -= std::isnan(f[k]) ? std::log(rate) : std::log1p(-rate);
  }
  return e;
}

/// E_f,i(l) of eq. 4.4 written plainly (no alpha); 0 for NoData and Fixed cells.
inline double feature_energy(const Problem& problem, int cell, Terrain label) {
  if (problem.state[static_cast<std::size_t>(cell)] != CellState::Data) return 0.0;
  const int nf = problem.model.num_features;
  return feature_energy(problem.model, problem.features.data() + static_cast<std::ptrdiff_t>(cell) * nf,
                        label);
}

/// E_c,i(l), the carry-over term (top of this file); 0 for Data and Fixed cells.
inline double carried_energy(const Problem& problem, int cell, Terrain label) {
  if (problem.carried.empty()) return 0.0;
  const auto c = static_cast<std::size_t>(cell);
  if (problem.state[c] != CellState::NoData) return 0.0;
  const Terrain k = problem.carried[c];
  if (sampled_index(k) < 0) return 0.0;
  return k == label ? 0.0 : static_cast<double>(problem.carry_weight);
}

/// delta' of eq. 6.6 (top of this file) for two equal labels `label` at cells i and j; -1
/// without a trail prior.
inline double equal_pair_delta(const Problem& problem, Terrain label, std::size_t i, std::size_t j) {
  if (problem.trail_prior.empty()) return -1.0;
  const double half = 0.5 * (static_cast<double>(problem.trail_prior[i]) + problem.trail_prior[j]);
  if (label == Terrain::Street) return -1.0 - half;
  if (label == Terrain::Rough) return -1.0 + half;
  return -1.0;
}

/// The neighbourhood term of eq. 4.3 at (ix, iy) for label l, each neighbour once (with the
/// trail prior of eq. 6.6 where the problem has one).
inline double neighbour_energy(const Problem& problem, std::span<const Terrain> labels, int ix,
                               int iy, Terrain label) {
  double e = 0.0;
  const auto i = static_cast<std::size_t>(iy * problem.width + ix);
  for (const Neighbour& n : kNeighbours) {
    const int jx = ix + n.dx;
    const int jy = iy + n.dy;
    if (jx < 0 || jy < 0 || jx >= problem.width || jy >= problem.height) continue;
    const double w = n.diagonal ? problem.beta_diag : problem.beta;
    const auto j = static_cast<std::size_t>(jy * problem.width + jx);
    const Terrain lj = labels[j];
    // delta of eq. 2.37 (6.6 with trails); a Fixed neighbour is Unknown: +w
    e += (lj == label) ? w * equal_pair_delta(problem, label, i, j) : w;
  }
  return e;
}

/// The site energy E_i(l) of eq. 4.5 written plainly (the feature term recomputed), with the
/// carry-over term.
inline double site_energy(const Problem& problem, std::span<const Terrain> labels, int ix, int iy,
                          Terrain label) {
  const int cell = iy * problem.width + ix;
  return neighbour_energy(problem, labels, ix, iy, label) +
         problem.alpha * feature_energy(problem, cell, label) + carried_energy(problem, cell, label);
}

/// Energy of a whole labelling, each neighbour pair counted once (see the top of this file).
/// Labels of Fixed cells are ignored.
double total_energy(const Problem& problem, std::span<const Terrain> labels);

/// Per-label constants of eq. 4.4, so that the feature term needs no log or division in a
/// sweep: alpha * E_f(l) = alpha * (sum_k (f_k - mean_lk)^2 * inv_two_var_lk + log_norm_l).
/// A label with a mixture has one such set per component c (log_norm including -log w_c), and
/// E_f(l) = -log sum_c exp(-e_c) + bias_l, evaluated from the smallest e_c.
struct UnaryCoefficients {
  float alpha = 0.0F;
  int num_features = 0;
  std::array<int, kNumSampled> components{1, 1, 1};
  std::array<std::array<std::array<float, kMaxFeatures>, kMaxComponents>, kNumSampled> mean{};
  std::array<std::array<std::array<float, kMaxFeatures>, kMaxComponents>, kNumSampled> inv_two_var{};
  /// sum_k log(sqrt(2 pi) sigma_lck) - log w_lc (+ bias_l for a single Gaussian)
  std::array<std::array<float, kMaxComponents>, kNumSampled> log_norm{};
  /// log(sqrt(2 pi) sigma_lck) of one feature: taken back out of log_norm where the feature
  /// is not measured (NaN), so a fully measured cell costs no extra rounding.
  std::array<std::array<std::array<float, kMaxFeatures>, kMaxComponents>, kNumSampled> feature_log_norm{};
  std::array<float, kNumSampled> bias{};  ///< added after the mixture's log-sum-exp
  /// -log(rate) / -log(1 - rate) of FeatureModel::unmeasured (0 where the rate is 0).
  std::array<std::array<float, kMaxFeatures>, kNumSampled> missing_energy{};
  std::array<std::array<float, kMaxFeatures>, kNumSampled> present_energy{};
  bool missingness = false;  ///< any rate > 0
};
UnaryCoefficients unary_coefficients(const Problem& problem);

/// alpha * E_f,i(l) of cell i for the sampled label index li, from the coefficients; a NaN
/// feature (not measured) has no term.
inline float unary_energy(const UnaryCoefficients& c, const float* features, int li) {
  const auto l = static_cast<std::size_t>(li);
  bool any_missing = false;
  for (int k = 0; k < c.num_features; ++k) any_missing |= std::isnan(features[k]);
  auto component = [&c, features, l, any_missing](std::size_t m) {
    float e = c.log_norm[l][m];
    if (!any_missing) {  // the common case, a loop without branches
      for (int k = 0; k < c.num_features; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        const float d = features[k] - c.mean[l][m][kk];
        e += d * d * c.inv_two_var[l][m][kk];
      }
      return e;
    }
    for (int k = 0; k < c.num_features; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      if (std::isnan(features[k])) {
        e -= c.feature_log_norm[l][m][kk];
        continue;
      }
      const float d = features[k] - c.mean[l][m][kk];
      e += d * d * c.inv_two_var[l][m][kk];
    }
    return e;
  };
  float missing = 0.0F;
  if (c.missingness) {
    for (int k = 0; k < c.num_features; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      missing += std::isnan(features[k]) ? c.missing_energy[l][kk] : c.present_energy[l][kk];
    }
  }
  const int nc = c.components[l];
  if (nc == 1) return c.alpha * (component(0) + missing);
  std::array<float, kMaxComponents> e{};
  int best = 0;
  for (int m = 0; m < nc; ++m) {
    e[static_cast<std::size_t>(m)] = component(static_cast<std::size_t>(m));
    if (e[static_cast<std::size_t>(m)] < e[static_cast<std::size_t>(best)]) best = m;
  }
  const float lowest = e[static_cast<std::size_t>(best)];
  // The lowest component adds exp(0) = 1; one more than 17 above it adds under exp(-17) =
  // 4.1e-8, less than half a float ulp of a sum >= 1, so it changes nothing and is skipped.
  float sum = 1.0F;
  for (int m = 0; m < nc; ++m) {
    const float d = lowest - e[static_cast<std::size_t>(m)];
    if (m != best && d > -17.0F) sum += std::exp(d);
  }
  return c.alpha * (lowest - (sum > 1.0F ? std::log(sum) : 0.0F) + c.bias[l] + missing);
}

/// alpha * E_f for the kNumSampled labels of the cells of rows [row_begin, row_end), into
/// out[cell * kNumSampled + li]; E_c for NoData cells (0 without a carried label), 0 for Fixed
/// cells.
void unary_table(const Problem& problem, const UnaryCoefficients& c, int row_begin, int row_end,
                 std::span<float> out);

/// Initial label of a sampled cell when there is no valid previous label: a Data cell, or a
/// NoData cell with a carried label, takes the label of least unary energy (ties to the first
/// of kSampledLabels); any other NoData cell one drawn uniformly by a hash of (seed, cell), so
/// that every sampler, thread count and start order gives the same initial labelling.
inline Terrain initial_label(CellState state, const float* unary3, std::uint64_t seed, int cell) {
  if (state == CellState::Data || unary3[0] != unary3[1] || unary3[1] != unary3[2]) {
    int best = 0;
    for (int li = 1; li < kNumSampled; ++li) {
      if (unary3[li] < unary3[best]) best = li;
    }
    return kSampledLabels[static_cast<std::size_t>(best)];
  }
  // mix64(seed) is loop-invariant where this is inlined into a loop over the cells.
  const std::uint64_t h = mix64(mix64(seed ^ 0x1417ULL) + static_cast<std::uint64_t>(cell));
  return kSampledLabels[static_cast<std::size_t>(h % kSampledLabels.size())];
}

}  // namespace terraind::mrf
