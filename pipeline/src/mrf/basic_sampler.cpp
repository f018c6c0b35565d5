// The thesis' Basic algorithm (4.4.1), written plainly: a sequential raster scan over the grid,
// one thread, scalar, and for every cell and every label the whole site energy of eq. 4.5 is
// computed anew (neighbourhood term of eq. 4.3 and feature term of eq. 4.4 with its log and
// division), followed by std::exp of each label's energy over the temperature.
#include <cmath>

#include "sampler_common.hpp"
#include "terraind/pipeline/mrf/sampler.hpp"

namespace terraind::mrf {

BasicSampler::BasicSampler(const SamplerConfig& config) : config_(config) {}

SampleStats BasicSampler::run(const Problem& problem, std::span<Terrain> labels,
                              const Schedule& schedule, std::uint64_t seed) {
  SampleStats stats;
  stats.status = detail::check_run(problem, labels.size(), schedule, config_);
  if (!stats.ok()) return stats;

  const int width = problem.width;
  const int height = problem.height;
  for (int i = 0; i < width * height; ++i) {
    const CellState state = problem.state[static_cast<std::size_t>(i)];
    float unary3[kNumSampled];
    for (int li = 0; li < kNumSampled; ++li) {
      const Terrain t = kSampledLabels[static_cast<std::size_t>(li)];
      unary3[li] = static_cast<float>(problem.alpha * feature_energy(problem, i, t) +
                                      carried_energy(problem, i, t));
    }
    Terrain& l = labels[static_cast<std::size_t>(i)];
    l = detail::start_label(state, l, schedule.warm_start, unary3, seed, i);
  }
  stats.sampled_cells = detail::count_sampled(problem);

  detail::raster_sweeps(problem, labels, schedule, seed, stats,
                        [&](int ix, int iy, std::size_t, double* e) {
                          for (int li = 0; li < kNumSampled; ++li) {
                            e[li] = site_energy(problem, labels, ix, iy,
                                                kSampledLabels[static_cast<std::size_t>(li)]);
                          }
                        });
  if (config_.compute_energy) stats.energy = total_energy(problem, labels);
  return stats;
}

ProblemStatus BasicSampler::conditional_energies(const Problem& problem,
                                                 std::span<const Terrain> labels,
                                                 std::span<double> out) {
  if (const ProblemStatus s = validate(problem, labels.size()); s != ProblemStatus::Ok) return s;
  if (out.size() < labels.size() * kNumSampled) return ProblemStatus::BadLabelsSize;
  for (int iy = 0; iy < problem.height; ++iy) {
    for (int ix = 0; ix < problem.width; ++ix) {
      const auto i = static_cast<std::size_t>(iy * problem.width + ix);
      for (int li = 0; li < kNumSampled; ++li) {
        out[i * kNumSampled + static_cast<std::size_t>(li)] =
            site_energy(problem, labels, ix, iy, kSampledLabels[static_cast<std::size_t>(li)]);
      }
    }
  }
  return ProblemStatus::Ok;
}

}  // namespace terraind::mrf
