// The thesis' Multicore algorithm (4.4.1): the grid is cut into slices of whole rows, one per
// thread, and each thread samples its rows from a copy of the labels made at the start of the
// sweep, so that no thread sees labels of a different instant. Every site is therefore drawn
// given its neighbours' labels of the previous sweep: a synchronous (Jacobi-like) update, not a
// Gibbs sampler, and its chain does not have exp(-E/T)/Z as stationary distribution (at low
// temperature, a checkerboard of two labels flips back and forth for ever). docs/mrf.md gives
// how far its results land from the exact samplers on a real scan.
//
// Random numbers: one SplitMix64 stream per (seed, sweep, row), so the labels do not depend
// on the number of threads either.
#include "sampler_common.hpp"
#include "terraind/pipeline/mrf/random.hpp"
#include "terraind/pipeline/mrf/sampler.hpp"
#include "terraind/pipeline/worker_pool.hpp"

namespace terraind::mrf {

void MulticoreSampler::on_worker_threads(const std::function<void(int)>& fn) {
  pool_->on_each_worker(fn);
}

int MulticoreSampler::max_threads() const { return pool_->size(); }

MulticoreSampler::MulticoreSampler(const SamplerConfig& config, WorkerPool* pool)
    : config_(config),
      unary_(static_cast<std::size_t>(config.max_width) *
             static_cast<std::size_t>(config.max_height) * kNumSampled),
      copy_(static_cast<std::size_t>(config.max_width) *
            static_cast<std::size_t>(config.max_height)) {
  if (pool == nullptr) {
    owned_pool_ = std::make_unique<WorkerPool>(config.threads);
    pool = owned_pool_.get();
  }
  pool_ = pool;
  changes_.assign(2 * static_cast<std::size_t>(pool_->size()), 0);
}

MulticoreSampler::~MulticoreSampler() = default;

SampleStats MulticoreSampler::run(const Problem& problem, std::span<Terrain> labels,
                                  const Schedule& schedule, std::uint64_t seed) {
  SampleStats stats;
  stats.status = detail::check_run(problem, labels.size(), schedule, config_);
  if (!stats.ok()) return stats;
  stats.sampled_cells = detail::count_sampled(problem);

  const int width = problem.width;
  const int height = problem.height;
  const int threads = pool_->size();
  stats.threads = threads;
  const UnaryCoefficients coefficients = unary_coefficients(problem);
  const std::span<const Terrain> copy(copy_.data(), labels.size());

  auto job = [&](int thread) {
    const int row_begin = thread * height / threads;
    const int row_end = (thread + 1) * height / threads;
    const auto cell_begin = static_cast<std::size_t>(row_begin * width);
    const auto cell_end = static_cast<std::size_t>(row_end * width);
    unary_table(problem, coefficients, row_begin, row_end, unary_);
    for (std::size_t i = cell_begin; i < cell_end; ++i) {
      labels[i] = detail::start_label(problem.state[i], labels[i], schedule.warm_start,
                                      &unary_[i * kNumSampled], seed, static_cast<int>(i));
    }
    for (int sweep = 0; sweep < schedule.sweeps; ++sweep) {
      // The copy of the labels at the start of the sweep: every thread copies its own rows,
      // and nobody reads it before all rows are there.
      for (std::size_t i = cell_begin; i < cell_end; ++i) copy_[i] = labels[i];
      pool_->barrier();
      const double t = temperature(schedule, sweep);
      int changes = 0;
      for (int iy = row_begin; iy < row_end; ++iy) {
        SplitMix64 rng(stream_seed(seed, static_cast<std::uint64_t>(sweep),
                                   static_cast<std::uint64_t>(iy)));
        for (int ix = 0; ix < width; ++ix) {
          const auto i = static_cast<std::size_t>(iy * width + ix);
          if (problem.state[i] == CellState::Fixed) continue;
          double e[kNumSampled];
          detail::feature_site_energies(problem, copy, &unary_[i * kNumSampled], ix, iy, e);
          const Terrain drawn =
              kSampledLabels[static_cast<std::size_t>(detail::heat_bath(e, t, rng.uniform()))];
          changes += (drawn != copy_[i]) ? 1 : 0;
          labels[i] = drawn;
        }
      }
      // Sweep parity double-buffers the counts: a thread can be one sweep ahead at most.
      int* slot = &changes_[static_cast<std::size_t>((sweep & 1) * threads)];
      slot[thread] = changes;
      pool_->barrier();  // also: no thread overwrites the copy while another still reads it
      int total = 0;
      for (int k = 0; k < threads; ++k) total += slot[k];
      if (thread == 0) {
        stats.sweeps = sweep + 1;
        stats.changes_last_sweep = total;
      }
      if (detail::should_stop(schedule, total, stats.sampled_cells)) {
        if (thread == 0) stats.stopped_early = sweep + 1 < schedule.sweeps;
        break;
      }
    }
  };
  pool_->run(job);
  if (config_.compute_energy) stats.energy = total_energy(problem, labels);
  return stats;
}

ProblemStatus MulticoreSampler::conditional_energies(const Problem& problem,
                                                     std::span<const Terrain> labels,
                                                     std::span<double> out) {
  return detail::precomputed_conditional_energies(problem, labels, config_, unary_, out);
}

}  // namespace terraind::mrf
