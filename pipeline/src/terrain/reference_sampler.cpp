#include "reference_sampler.hpp"

#include <algorithm>
#include <cmath>

namespace terraind::terrain::detail {

namespace {

// splitmix64: small, fast, good enough for a heat-bath sampler; fixed seed -> repeatable.
struct Rng {
  std::uint64_t s;
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  float uniform() { return static_cast<float>(next() >> 40) * (1.0F / 16777216.0F); }
};

}  // namespace

void feature_energies(const mrf::Problem& p, std::span<float> energy) {
  const int k = p.model.num_features;
  const std::size_t cells = static_cast<std::size_t>(p.width) * static_cast<std::size_t>(p.height);
  constexpr float kLogSqrt2Pi = 0.91893853F;
  for (std::size_t c = 0; c < cells; ++c) {
    for (std::size_t li = 0; li < mrf::kSampledLabels.size(); ++li) {
      float e = 0.0F;
      if (p.state[c] == mrf::CellState::Data) {
        const auto l = static_cast<std::size_t>(mrf::kSampledLabels[li]);
        const float* f = p.features.data() + c * static_cast<std::size_t>(k);
        for (int j = 0; j < k; ++j) {
          const auto ju = static_cast<std::size_t>(j);
          const float sd = p.model.stddev[l][ju];
          const float d = f[j] - p.model.mean[l][ju];
          // eq. 4.4: (f - mu)^2 / (2 sigma^2) + log(sqrt(2 pi) sigma)
          e += d * d / (2.0F * sd * sd) + kLogSqrt2Pi + std::log(sd);
        }
        e *= p.alpha;  // eq. 4.5
      }
      energy[c * 3 + li] = e;
    }
  }
}

int reference_gibbs(const mrf::Problem& p, std::span<const float> energy,
                    const mrf::Schedule& schedule, std::uint64_t seed, std::span<Terrain> labels) {
  const int w = p.width;
  const int h = p.height;
  Rng rng{seed * 0x2545F4914F6CDD1DULL + 1};
  int sampled = 0;
  for (std::size_t c = 0; c < labels.size(); ++c) {
    if (p.state[c] == mrf::CellState::Fixed) labels[c] = Terrain::Unknown;
    else ++sampled;
  }
  static constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  static constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  int sweeps = 0;
  float t = schedule.t_start;
  for (int s = 0; s < schedule.sweeps; ++s) {
    // T_s = max(t_end, t_start * cooling^s)
    t = std::max(schedule.t_end, schedule.t_start * std::pow(schedule.cooling, static_cast<float>(s)));
    int changed = 0;
    for (int iy = 0; iy < h; ++iy) {
      for (int ix = 0; ix < w; ++ix) {
        const auto c = static_cast<std::size_t>(iy * w + ix);
        if (p.state[c] == mrf::CellState::Fixed) continue;
        // eq. 4.3: sum over the 8-neighbourhood of w * delta(l, l_j), delta -1 equal / +1
        // different. A Fixed (Unknown) neighbour differs from every label: it adds +w to all
        // three and so cancels; outside the grid there is no neighbour.
        float e[3] = {energy[c * 3], energy[c * 3 + 1], energy[c * 3 + 2]};
        for (int j = 0; j < 8; ++j) {
          const int nx = ix + kDx[j];
          const int ny = iy + kDy[j];
          if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
          const float wgt = j < 4 ? p.beta : p.beta_diag;
          const Terrain lj = labels[static_cast<std::size_t>(ny * w + nx)];
          for (int li = 0; li < 3; ++li) e[li] += lj == mrf::kSampledLabels[static_cast<std::size_t>(li)] ? -wgt : wgt;
        }
        // p(l) proportional to exp(-E_l / T) (heat bath)
        const float emin = std::min({e[0], e[1], e[2]});
        float pr[3];
        float sum = 0.0F;
        for (int li = 0; li < 3; ++li) {
          pr[li] = std::exp(-(e[li] - emin) / t);
          sum += pr[li];
        }
        const float u = rng.uniform() * sum;
        int pick = 2;
        if (u < pr[0]) pick = 0;
        else if (u < pr[0] + pr[1]) pick = 1;
        const Terrain nl = mrf::kSampledLabels[static_cast<std::size_t>(pick)];
        if (nl != labels[c]) {
          labels[c] = nl;
          ++changed;
        }
      }
    }
    ++sweeps;
    if (schedule.stop_change_fraction > 0.0F && sampled > 0 &&
        static_cast<float>(changed) < schedule.stop_change_fraction * static_cast<float>(sampled)) {
      break;
    }
  }
  return sweeps;
}

}  // namespace terraind::terrain::detail
