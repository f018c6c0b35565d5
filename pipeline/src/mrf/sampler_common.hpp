// Pieces shared by the sampler variants (internal to the pipeline library).
#pragma once

#include <cmath>
#include <cstddef>
#include <span>
#include <vector>

#include "terraind/pipeline/mrf/energy.hpp"
#include "terraind/pipeline/mrf/problem.hpp"
#include "terraind/pipeline/mrf/random.hpp"
#include "terraind/pipeline/mrf/sampler.hpp"

namespace terraind::mrf::detail {

/// Everything a run checks before it touches the labels.
inline ProblemStatus check_run(const Problem& problem, std::size_t labels_size,
                               const Schedule& schedule, const SamplerConfig& config) {
  if (const ProblemStatus s = validate(problem, labels_size); s != ProblemStatus::Ok) return s;
  if (const ProblemStatus s = validate(schedule); s != ProblemStatus::Ok) return s;
  if (problem.width > config.max_width || problem.height > config.max_height) {
    return ProblemStatus::TooLarge;
  }
  return ProblemStatus::Ok;
}

/// Starting label of one cell (sampler.hpp: warm start keeps a valid sampled label).
inline Terrain start_label(CellState state, Terrain previous, bool warm, const float* unary3,
                           std::uint64_t seed, int cell) {
  if (state == CellState::Fixed) return Terrain::Unknown;
  if (warm && sampled_index(previous) >= 0) return previous;
  return initial_label(state, unary3, seed, cell);
}

/// The stopping rule of Schedule: fewer than stop_change_fraction of the sampled cells changed.
inline bool should_stop(const Schedule& schedule, int changes, int sampled_cells) {
  return schedule.stop_change_fraction > 0.0F &&
         static_cast<double>(changes) <
             static_cast<double>(schedule.stop_change_fraction) * sampled_cells;
}

inline int count_sampled(const Problem& problem) {
  int n = 0;
  for (const CellState s : problem.state) n += (s != CellState::Fixed) ? 1 : 0;
  return n;
}

/// Draws label index 0..2 from unnormalised weights w with u uniform in [0, 1).
inline int draw(const double* w, double u) {
  const double t = u * (w[0] + w[1] + w[2]);
  if (t < w[0]) return 0;
  if (t < w[0] + w[1]) return 1;
  return 2;
}

/// Site energies of the Feature and Multicore variants: neighbourhood term of eq. 4.3 read
/// from `labels` plus the precomputed unary term.
inline void feature_site_energies(const Problem& problem, std::span<const Terrain> labels,
                                  const float* unary3, int ix, int iy, double* e) {
  for (int li = 0; li < kNumSampled; ++li) {
    e[li] = neighbour_energy(problem, labels, ix, iy, kSampledLabels[static_cast<std::size_t>(li)]) +
            unary3[li];
  }
}

/// Conditional energies of every cell for the variants that precompute alpha * E_f (Feature,
/// Multicore): fills `unary` (preallocated, max cells * 3) from the problem, then writes
/// out[cell * 3 + label] with feature_site_energies.
inline ProblemStatus precomputed_conditional_energies(const Problem& problem,
                                                      std::span<const Terrain> labels,
                                                      const SamplerConfig& config,
                                                      std::vector<float>& unary,
                                                      std::span<double> out) {
  if (const ProblemStatus s = validate(problem, labels.size()); s != ProblemStatus::Ok) return s;
  if (problem.width > config.max_width || problem.height > config.max_height) {
    return ProblemStatus::TooLarge;
  }
  if (out.size() < labels.size() * kNumSampled) return ProblemStatus::BadLabelsSize;
  unary_table(problem, unary_coefficients(problem), 0, problem.height, unary);
  for (int iy = 0; iy < problem.height; ++iy) {
    for (int ix = 0; ix < problem.width; ++ix) {
      const auto i = static_cast<std::size_t>(iy * problem.width + ix);
      feature_site_energies(problem, labels, &unary[i * kNumSampled], ix, iy,
                            &out[i * kNumSampled]);
    }
  }
  return ProblemStatus::Ok;
}

/// Heat-bath draw at temperature t from the site energies e (std::exp per label; the least
/// energy is subtracted first so that nothing underflows at low temperature).
inline int heat_bath(const double* e, double t, double u) {
  double emin = e[0];
  for (int li = 1; li < kNumSampled; ++li) emin = e[li] < emin ? e[li] : emin;
  double w[kNumSampled];
  for (int li = 0; li < kNumSampled; ++li) w[li] = std::exp(-(e[li] - emin) / t);
  return draw(w, u);
}

/// The sequential raster scan of Basic and Feature (thesis 4.4.1): sweeps over the cells in
/// storage order with the annealing schedule and its stopping rule, drawing each sampled cell
/// by heat bath from the kNumSampled site energies that site_energies(ix, iy, i, e) writes into
/// e; one SplitMix64 stream per seed, started from the seed's hash: SplitMix64 steps its state
/// by the golden-ratio constant that run_seed() steps the seeds of a consensus by, so seeded
/// with the raw seed, run r would draw run 0's numbers shifted by r. Fills sweeps,
/// changes_last_sweep and stopped_early of `stats` (whose sampled_cells must be set).
template <class SiteEnergies>
void raster_sweeps(const Problem& problem, std::span<Terrain> labels, const Schedule& schedule,
                   std::uint64_t seed, SampleStats& stats, SiteEnergies site_energies) {
  SplitMix64 rng(stream_seed(seed, 0, 0));
  for (int sweep = 0; sweep < schedule.sweeps; ++sweep) {
    const double t = temperature(schedule, sweep);
    int changes = 0;
    for (int iy = 0; iy < problem.height; ++iy) {
      for (int ix = 0; ix < problem.width; ++ix) {
        const auto i = static_cast<std::size_t>(iy * problem.width + ix);
        if (problem.state[i] == CellState::Fixed) continue;
        double e[kNumSampled];
        site_energies(ix, iy, i, e);
        const Terrain drawn =
            kSampledLabels[static_cast<std::size_t>(heat_bath(e, t, rng.uniform()))];
        changes += (drawn != labels[i]) ? 1 : 0;
        labels[i] = drawn;
      }
    }
    stats.sweeps = sweep + 1;
    stats.changes_last_sweep = changes;
    if (should_stop(schedule, changes, stats.sampled_cells)) {
      stats.stopped_early = sweep + 1 < schedule.sweeps;
      break;
    }
  }
}

}  // namespace terraind::mrf::detail
