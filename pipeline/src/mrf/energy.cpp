#include "terraind/pipeline/mrf/energy.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "terraind/pipeline/mrf/random.hpp"

namespace terraind::mrf {

const char* to_string(ProblemStatus status) {
  switch (status) {
    case ProblemStatus::Ok: return "ok";
    case ProblemStatus::BadDimensions: return "width and height must be at least 1";
    case ProblemStatus::TooLarge: return "grid larger than the sampler was built for";
    case ProblemStatus::BadStateSize: return "state.size() is not width * height";
    case ProblemStatus::BadFeatureCount: return "model.num_features outside 1..kMaxFeatures";
    case ProblemStatus::BadFeatureSize:
      return "features.size() is not width * height * model.num_features";
    case ProblemStatus::BadLabelsSize: return "labels.size() is not width * height";
    case ProblemStatus::BadModel:
      return "model: a sampled label has a mean that is not finite, a stddev that is not > 0, a "
             "mixture whose component count or weights are invalid, or an unmeasured rate outside [0, 1)";
    case ProblemStatus::BadFeatureValue: return "a Data cell has an infinite feature";
    case ProblemStatus::BadCellState: return "a cell state is not Fixed, NoData or Data";
    case ProblemStatus::BadWeights: return "alpha, beta or beta_diag is not finite";
    case ProblemStatus::BadCarried:
      return "carried labels not one valid code per cell, or carry weight not finite and >= 0";
    case ProblemStatus::BadPrior: return "trail prior not one finite value >= 0 per cell";
    case ProblemStatus::BadSchedule:
      return "schedule: sweeps < 0, or t_start, t_end, cooling not finite and > 0";
  }
  return "unknown status";
}

ProblemStatus validate(const Problem& p, std::size_t labels_size) {
  if (p.width < 1 || p.height < 1) return ProblemStatus::BadDimensions;
  const auto cells = static_cast<std::size_t>(p.width) * static_cast<std::size_t>(p.height);
  if (p.state.size() != cells) return ProblemStatus::BadStateSize;
  const int nf = p.model.num_features;
  if (nf < 1 || nf > kMaxFeatures) return ProblemStatus::BadFeatureCount;
  if (p.features.size() != cells * static_cast<std::size_t>(nf)) {
    return ProblemStatus::BadFeatureSize;
  }
  if (labels_size != cells) return ProblemStatus::BadLabelsSize;
  if (!std::isfinite(p.alpha) || !std::isfinite(p.beta) || !std::isfinite(p.beta_diag)) {
    return ProblemStatus::BadWeights;
  }
  if (!p.carried.empty()) {
    if (p.carried.size() != cells || !std::isfinite(p.carry_weight) || p.carry_weight < 0.0F) {
      return ProblemStatus::BadCarried;
    }
    for (const Terrain t : p.carried) {
      if (static_cast<unsigned>(t) >= kNumTerrain) return ProblemStatus::BadCarried;
    }
  }
  if (!p.trail_prior.empty()) {
    if (p.trail_prior.size() != cells) return ProblemStatus::BadPrior;
    for (const float v : p.trail_prior) {
      if (!std::isfinite(v) || v < 0.0F) return ProblemStatus::BadPrior;
    }
  }
  // Finite means, finite positive stddevs over the first nf features.
  auto gaussian_ok = [nf](const auto& mean, const auto& stddev) {
    for (int k = 0; k < nf; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      if (!std::isfinite(mean[kk]) || !std::isfinite(stddev[kk]) || !(stddev[kk] > 0.0F)) return false;
    }
    return true;
  };
  for (const Terrain l : kSampledLabels) {
    const auto li = static_cast<std::size_t>(l);
    if (!gaussian_ok(p.model.mean[li], p.model.stddev[li])) return ProblemStatus::BadModel;
    for (int k = 0; k < nf; ++k) {
      const float rate = p.model.unmeasured[li][static_cast<std::size_t>(k)];
      if (!(rate >= 0.0F && rate < 1.0F)) return ProblemStatus::BadModel;
    }
    const int nc = p.model.components[li];
    if (nc < 0 || nc > kMaxComponents) return ProblemStatus::BadModel;
    if (nc <= 1) continue;
    double weights = 0.0;
    for (int m = 0; m < nc; ++m) {
      const MixtureComponent& mc = p.model.mixture[li][static_cast<std::size_t>(m)];
      if (!std::isfinite(mc.weight) || !(mc.weight > 0.0F)) return ProblemStatus::BadModel;
      weights += mc.weight;
      if (!gaussian_ok(mc.mean, mc.stddev)) return ProblemStatus::BadModel;
    }
    if (std::abs(weights - 1.0) > 1e-3) return ProblemStatus::BadModel;
  }
  for (std::size_t i = 0; i < cells; ++i) {
    const CellState s = p.state[i];
    if (s == CellState::Data) {
      for (int k = 0; k < nf; ++k) {
        if (std::isinf(p.features[i * static_cast<std::size_t>(nf) + static_cast<std::size_t>(k)])) {
          return ProblemStatus::BadFeatureValue;
        }
      }
    } else if (s != CellState::NoData && s != CellState::Fixed) {
      return ProblemStatus::BadCellState;
    }
  }
  return ProblemStatus::Ok;
}

ProblemStatus validate(const Schedule& s) {
  const bool ok = s.sweeps >= 0 && std::isfinite(s.t_start) && s.t_start > 0.0F &&
                  std::isfinite(s.t_end) && s.t_end > 0.0F && std::isfinite(s.cooling) &&
                  s.cooling > 0.0F && std::isfinite(s.stop_change_fraction);
  return ok ? ProblemStatus::Ok : ProblemStatus::BadSchedule;
}

double total_energy(const Problem& p, std::span<const Terrain> labels) {
  // Each unordered pair once: from every cell, only the neighbours "after" it in raster order
  // (east, and the three in the next row).
  static constexpr std::array<Neighbour, 4> kForward = {
      {{1, 0, false}, {-1, 1, true}, {0, 1, false}, {1, 1, true}}};
  double e = 0.0;
  for (int iy = 0; iy < p.height; ++iy) {
    for (int ix = 0; ix < p.width; ++ix) {
      const int i = iy * p.width + ix;
      const CellState si = p.state[static_cast<std::size_t>(i)];
      if (si == CellState::Fixed) continue;
      const Terrain li = labels[static_cast<std::size_t>(i)];
      for (const Neighbour& n : kForward) {
        const int jx = ix + n.dx;
        const int jy = iy + n.dy;
        if (jx < 0 || jx >= p.width || jy >= p.height) continue;
        const auto j = static_cast<std::size_t>(jy * p.width + jx);
        if (p.state[j] == CellState::Fixed) continue;
        const double w = n.diagonal ? p.beta_diag : p.beta;
        e += (labels[j] == li) ? w * equal_pair_delta(p, li, static_cast<std::size_t>(i), j) : w;
      }
      if (si == CellState::Data) e += p.alpha * feature_energy(p, i, li);
      if (si == CellState::NoData) e += carried_energy(p, i, li);
    }
  }
  return e;
}

UnaryCoefficients unary_coefficients(const Problem& p) {
  UnaryCoefficients c;
  c.alpha = p.alpha;
  c.num_features = p.model.num_features;
  auto fill = [&c](std::size_t l, std::size_t m, const auto& mean, const auto& stddev) {
    double log_norm = 0.0;
    for (int k = 0; k < c.num_features; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      const double sigma = stddev[kk];
      c.mean[l][m][kk] = mean[kk];
      c.inv_two_var[l][m][kk] = static_cast<float>(1.0 / (2.0 * sigma * sigma));
      const double feature_log_norm = std::log(std::sqrt(2.0 * std::numbers::pi) * sigma);
      c.feature_log_norm[l][m][kk] = static_cast<float>(feature_log_norm);
      log_norm += feature_log_norm;
    }
    return log_norm;
  };
  for (int li = 0; li < kNumSampled; ++li) {
    const auto l = static_cast<std::size_t>(li);
    const auto label = static_cast<std::size_t>(kSampledLabels[l]);
    const int nc = p.model.components[label];
    c.bias[l] = p.model.bias[label];
    for (int k = 0; k < c.num_features; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      const double rate = p.model.unmeasured[label][kk];
      if (!(rate > 0.0)) continue;
      c.missing_energy[l][kk] = static_cast<float>(-std::log(rate));
      c.present_energy[l][kk] = static_cast<float>(-std::log1p(-rate));
      c.missingness = true;
    }
    if (nc <= 1) {
      c.components[l] = 1;
      const double log_norm = fill(l, 0, p.model.mean[label], p.model.stddev[label]);
      c.log_norm[l][0] = static_cast<float>(log_norm + p.model.bias[label]);  // FeatureModel docs
      continue;
    }
    c.components[l] = nc;
    for (int m = 0; m < nc; ++m) {
      const MixtureComponent& mc = p.model.mixture[label][static_cast<std::size_t>(m)];
      const double log_norm = fill(l, static_cast<std::size_t>(m), mc.mean, mc.stddev);
      c.log_norm[l][static_cast<std::size_t>(m)] =
          static_cast<float>(log_norm - std::log(static_cast<double>(mc.weight)));
    }
  }
  return c;
}

void unary_table(const Problem& p, const UnaryCoefficients& c, int row_begin, int row_end,
                 std::span<float> out) {
  const int nf = p.model.num_features;
  for (int i = row_begin * p.width; i < row_end * p.width; ++i) {
    float* u = out.data() + static_cast<std::ptrdiff_t>(i) * kNumSampled;
    if (p.state[static_cast<std::size_t>(i)] != CellState::Data) {
      for (int li = 0; li < kNumSampled; ++li) {
        u[li] = static_cast<float>(carried_energy(p, i, kSampledLabels[static_cast<std::size_t>(li)]));
      }
      continue;
    }
    const float* f = p.features.data() + static_cast<std::ptrdiff_t>(i) * nf;
    // A feature many sigmas off could overflow float to inf (and inf - inf is NaN in the
    // samplers); 1e30 is already "impossible" at any temperature.
    for (int li = 0; li < kNumSampled; ++li) u[li] = std::min(unary_energy(c, f, li), 1e30F);
  }
}

}  // namespace terraind::mrf
