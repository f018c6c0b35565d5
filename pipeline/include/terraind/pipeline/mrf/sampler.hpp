// Gibbs samplers with annealing for the terrain MRF (thesis 2.9, 4.4.1). The energy they
// sample is written down in energy.hpp and docs/mrf.md.
//
// The four variants of the thesis' Table 4.4, behind one interface:
//   Basic       sequential raster scan, scalar, one thread, feature energy recomputed in the
//               loop for every label (log and division included), std::exp per label.
//   Feature     Basic with the unary energies alpha * E_f precomputed once per problem.
//   Multicore   row slices per thread, every thread reading the labels as they were at the start
//               of the sweep (a synchronous update: NOT an exact Gibbs sampler; docs/mrf.md gives
//               how far it lands from the exact ones).
//   Production  exact parallel Gibbs by a 4-colouring of the 8-neighbourhood (sites of one
//               colour are never neighbours), vectorised energies, exponentials and random
//               numbers (Google Highway, dispatched at run time), counter-based random numbers,
//               a fixed worker pool, no allocation per call.
//
// All variants: a fixed seed gives the same labels for a given thread count (the random numbers
// depend on seed, sweep and position only). Basic, Feature and Production sample the Gibbs
// distribution exp(-E/T)/Z of energy.hpp (tested against brute force on a 3x3 grid).
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "terraind/pipeline/mrf/energy.hpp"
#include "terraind/pipeline/mrf/problem.hpp"
#include "terraind/pipeline/terrain.hpp"

namespace terraind {
class WorkerPool;
}

namespace terraind::mrf {

/// Built once at start-up; storage for grids up to max_width x max_height is allocated then.
struct SamplerConfig {
  int max_width = 195;   ///< cells; 195 = 100 m at 0.51282 m (thesis 4.3.1)
  int max_height = 195;
  int threads = 2;       ///< Multicore and Production (a pool of this size is started)
  /// Production: grids of fewer cells run on the calling thread alone, without the pool
  /// (waking and synchronising the other threads for every phase costs more than they save
  /// there; the labels are the same either way). 0: always the pool. Where the crossover lies
  /// depends on the computer: `terraind_bench --benchmark_filter=BM_SamplerThreads` measures it.
  int pool_min_cells = 4096;
  bool compute_energy = false;  ///< fill SampleStats::energy (one more pass over the grid)
  /// Production: draw sites whose heat bath can give only one label without the exponentials
  /// (production_kernel.cpp). false: every site takes the full draw; the labels are the same.
  bool frozen_shortcut = true;
};

struct SampleStats {
  ProblemStatus status = ProblemStatus::Ok;  ///< anything else: labels left untouched
  int sweeps = 0;               ///< sweeps run (fewer than Schedule::sweeps if stopped early)
  int changes_last_sweep = 0;   ///< labels changed by the last sweep
  int sampled_cells = 0;        ///< cells that are not Fixed (site updates per sweep)
  bool stopped_early = false;   ///< the stopping rule of Schedule ended the run
  long long frozen_updates = 0; ///< Production: site updates drawn by the frozen shortcut
  int threads = 1;              ///< threads the run was offered (Multicore, Production: the pool's size, or 1)
  double energy = std::numeric_limits<double>::quiet_NaN();  ///< total_energy, if asked for
  [[nodiscard]] bool ok() const { return status == ProblemStatus::Ok; }
};

/// labels: width * height cells. On return every Fixed cell is Unknown and every other cell
/// holds one of kSampledLabels. With schedule.warm_start, valid sampled labels passed in are
/// the starting point; other cells start from initial_label() (energy.hpp). A sampler object
/// serves one run at a time (it owns the run's buffers); use one object per calling thread.
class Sampler {
 public:
  virtual ~Sampler() = default;
  virtual SampleStats run(const Problem& problem, std::span<Terrain> labels,
                          const Schedule& schedule, std::uint64_t seed) = 0;
  /// Runs fn(index) once on each worker thread the sampler owns or borrows (index 1..; the
  /// calling thread is not one of them) and returns when all are done: for thread settings
  /// (priority, CPU set) that the workers, started at construction, cannot take from the
  /// thread that calls run(). No-op for the single-thread variants. Not during a run.
  virtual void on_worker_threads(const std::function<void(int)>& fn) { (void)fn; }
  /// The threads a run may use, the calling one included (Multicore, Production: the pool's
  /// size; 1 for the single-thread variants).
  [[nodiscard]] virtual int max_threads() const { return 1; }
  /// Production: SamplerConfig::pool_min_cells from the next run on (the labels do not depend
  /// on it); no-op for the other variants. Not during a run.
  virtual void set_pool_min_cells(int cells) { (void)cells; }
  [[nodiscard]] virtual std::string_view name() const = 0;
  /// Conditional site energies of this variant for every cell, out[cell * 3 + li] for the
  /// label kSampledLabels[li], up to a constant per cell (only differences between labels of
  /// one cell matter to the sampler); Fixed cells unspecified. For tests: it runs the same
  /// energy code as the sweeps. Not for the hot path (may be slow).
  virtual ProblemStatus conditional_energies(const Problem& problem,
                                             std::span<const Terrain> labels,
                                             std::span<double> out) = 0;
};

class BasicSampler final : public Sampler {
 public:
  explicit BasicSampler(const SamplerConfig& config = {});
  SampleStats run(const Problem& problem, std::span<Terrain> labels, const Schedule& schedule,
                  std::uint64_t seed) override;
  [[nodiscard]] std::string_view name() const override { return "basic"; }
  ProblemStatus conditional_energies(const Problem& problem, std::span<const Terrain> labels,
                                     std::span<double> out) override;

 private:
  SamplerConfig config_;
};

class FeatureSampler final : public Sampler {
 public:
  explicit FeatureSampler(const SamplerConfig& config = {});
  SampleStats run(const Problem& problem, std::span<Terrain> labels, const Schedule& schedule,
                  std::uint64_t seed) override;
  [[nodiscard]] std::string_view name() const override { return "feature"; }
  ProblemStatus conditional_energies(const Problem& problem, std::span<const Terrain> labels,
                                     std::span<double> out) override;

 private:
  SamplerConfig config_;
  std::vector<float> unary_;  ///< max cells * 3: alpha * E_f per cell and label
};

class MulticoreSampler final : public Sampler {
 public:
  /// pool: an existing pool to borrow (not owned, must outlive the sampler), or nullptr to
  /// start one of config.threads threads.
  explicit MulticoreSampler(const SamplerConfig& config = {}, WorkerPool* pool = nullptr);
  ~MulticoreSampler() override;
  MulticoreSampler(const MulticoreSampler&) = delete;
  MulticoreSampler& operator=(const MulticoreSampler&) = delete;
  SampleStats run(const Problem& problem, std::span<Terrain> labels, const Schedule& schedule,
                  std::uint64_t seed) override;
  void on_worker_threads(const std::function<void(int)>& fn) override;
  [[nodiscard]] int max_threads() const override;
  [[nodiscard]] std::string_view name() const override { return "multicore"; }
  ProblemStatus conditional_energies(const Problem& problem, std::span<const Terrain> labels,
                                     std::span<double> out) override;

 private:
  SamplerConfig config_;
  std::unique_ptr<WorkerPool> owned_pool_;
  WorkerPool* pool_ = nullptr;
  std::vector<float> unary_;
  std::vector<Terrain> copy_;  ///< the labels at the start of the sweep
  std::vector<int> changes_;   ///< [2][threads] changes per thread, by sweep parity
};

class ProductionSampler final : public Sampler {
 public:
  explicit ProductionSampler(const SamplerConfig& config = {}, WorkerPool* pool = nullptr);
  ~ProductionSampler() override;
  ProductionSampler(const ProductionSampler&) = delete;
  ProductionSampler& operator=(const ProductionSampler&) = delete;
  SampleStats run(const Problem& problem, std::span<Terrain> labels, const Schedule& schedule,
                  std::uint64_t seed) override;
  void on_worker_threads(const std::function<void(int)>& fn) override;
  [[nodiscard]] int max_threads() const override;
  void set_pool_min_cells(int cells) override;
  [[nodiscard]] std::string_view name() const override { return "production"; }
  ProblemStatus conditional_energies(const Problem& problem, std::span<const Terrain> labels,
                                     std::span<double> out) override;
  /// The SIMD target the kernel dispatched to on this CPU (e.g. "AVX3", "AVX2", "NEON").
  [[nodiscard]] static const char* simd_target();

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// "basic", "feature", "multicore" or "production" (config mrf.sampler); nullptr otherwise.
std::unique_ptr<Sampler> make_sampler(std::string_view name, const SamplerConfig& config = {},
                                      WorkerPool* pool = nullptr);

}  // namespace terraind::mrf
