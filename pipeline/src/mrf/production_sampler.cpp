// The production sampler: exact Gibbs sampling in parallel by graph colouring [GLGG11]
// (thesis 4.4.1). The king's graph of the 8-neighbourhood needs 4 colours (a 2-colouring would
// put diagonal neighbours in one colour): cell (ix, iy) has colour (ix mod 2) + 2 (iy mod 2).
// A sweep updates the 4 colours in turn; the sites of one colour are conditionally independent
// given the others, so updating them all at once draws from exactly the same conditionals as
// a sequential scan in colour order. Layout and vector kernel: production_kernel.hpp/.cpp.
//
// Parallel schedule: a run is a sequence of phases (fill the planes, 4 colours per sweep,
// write the labels back), each cut into a fixed number of chunks of plane rows. Each thread
// owns a contiguous range of chunks (the same rows every phase, so its rows stay in its own
// cache) and claims a chunk of the current phase by a compare-exchange on the chunk's phase
// stamp; when its own are done it takes the others' unclaimed chunks from their far end. A
// chunk starts once the previous phase is complete; whoever completes a phase's last chunk
// opens the next one (and, after the last colour of a sweep, applies the stopping rule). The
// pool runs the job with run_shared(): a worker the scheduler does not get to in time claims
// nothing, and the caller does its chunks, where a barrier per colour would wait for it. The
// random numbers depend only on (seed, sweep, cell), so the labels are the same whichever
// thread does which chunk, for any number of threads.
//
// All storage is allocated at construction for the largest grid; a run allocates nothing.
#include <algorithm>
#include <atomic>
#include <bit>
#include <new>

#include "mrf/production_kernel.hpp"
#include "sampler_common.hpp"
#include "terraind/pipeline/mrf/random.hpp"
#include "terraind/pipeline/mrf/sampler.hpp"
#include "terraind/pipeline/worker_pool.hpp"

namespace terraind::mrf {
namespace {

template <class T>
struct AlignedDelete {
  void operator()(T* p) const { ::operator delete[](p, std::align_val_t{64}); }
};
template <class T>
using AlignedArray = std::unique_ptr<T[], AlignedDelete<T>>;
template <class T>
AlignedArray<T> make_aligned(std::size_t n) {
  auto* p = static_cast<T*>(::operator new[](n * sizeof(T), std::align_val_t{64}));
  std::fill_n(p, n, T{});
  return AlignedArray<T>(p);
}

std::uint32_t encode(Terrain t) {
  switch (t) {
    case Terrain::Street: return detail::kCodeStreet;
    case Terrain::Rough: return detail::kCodeRough;
    case Terrain::Obstacle: return detail::kCodeObstacle;
    case Terrain::Unknown: break;
  }
  return 0U;
}

// One-hot code (production_kernel.hpp) to label, without branches: Street 1 << 0, Rough 1 << 8,
// Obstacle 1 << 16 -> 1, 2, 3; 0 -> Unknown.
Terrain decode(std::uint32_t code) {
  const auto zeros = static_cast<unsigned>(std::countr_zero(code | (1U << 24U)));
  const auto index = static_cast<std::uint8_t>((zeros >> 3U) + 1U);
  return static_cast<Terrain>(index & 3U);  // 0 -> 4 & 3 = 0
}

// Sweep order of the colours; any fixed order is a valid deterministic-scan Gibbs sampler.
constexpr int kColourOrder[4] = {0, 1, 2, 3};

// Constants of one sweep's colour updates.
detail::SweepParams sweep_params(const Problem& problem, const Schedule& schedule,
                                 std::uint64_t seed, int sweep, bool frozen_shortcut) {
  const SweepKeys keys = sweep_keys(seed, sweep);
  detail::SweepParams params;
  params.inv_temperature = static_cast<float>(1.0 / temperature(schedule, sweep));
  params.beta = problem.beta;
  params.beta_diag = problem.beta_diag;
  params.key1 = keys.k1;
  params.key2 = keys.k2;
  params.frozen_shortcut = frozen_shortcut;
  params.never_heats = schedule.cooling <= 1.0F;
  return params;
}

}  // namespace

struct ProductionSampler::Impl {
  SamplerConfig config;
  std::unique_ptr<WorkerPool> owned_pool;
  WorkerPool* pool = nullptr;
  std::ptrdiff_t stride = 0;
  std::ptrdiff_t plane_size = 0;
  int lanes = 1;
  AlignedArray<std::uint32_t> codes;
  AlignedArray<std::uint32_t> active;
  AlignedArray<float> unary;
  AlignedArray<float> prior;  ///< [4][plane_size], used where the problem has a trail prior
  std::vector<int> span_begin;  ///< [4][max plane rows + 2]
  std::vector<int> span_end;
  std::ptrdiff_t span_stride = 0;
  std::vector<detail::PlaneRow> rows;  ///< [4][max plane rows + 2], as the spans
  AlignedArray<float> energies;  ///< only for conditional_energies(); allocated on first use
  int chunks = 1;                ///< chunks per phase

  std::vector<int> chunk_order;  ///< [threads][chunks]: the order in which a thread claims
  std::unique_ptr<std::atomic<std::uint32_t>[]> claims;  ///< per chunk: phase it is free in

  // State of the run in progress, shared by its threads (reset by the caller of each run).
  alignas(64) WaitWord<std::uint32_t> phases_done{0};
  alignas(64) std::atomic<std::uint32_t> chunks_done{0};
  alignas(64) std::atomic<int> sweep_changes{0};
  alignas(64) std::atomic<int> sweeps_to_run{0};
  alignas(64) std::atomic<long long> frozen_updates{0};
  // Written by the thread completing a sweep, read by the caller after the run.
  int sweeps_run = 0;
  int last_changes = 0;

  [[nodiscard]] detail::PlaneSet planes_for(const Problem& p) {
    detail::PlaneSet ps;
    ps.width = p.width;
    ps.height = p.height;
    ps.plane_width[0] = (p.width + 1) / 2;
    ps.plane_width[1] = p.width / 2;
    ps.plane_height[0] = (p.height + 1) / 2;
    ps.plane_height[1] = p.height / 2;
    ps.stride = stride;
    ps.plane_size = plane_size;
    ps.codes = codes.get();
    ps.active = active.get();
    ps.unary = unary.get();
    ps.prior = std::any_of(p.trail_prior.begin(), p.trail_prior.end(), [](float v) { return v != 0.0F; })
                   ? prior.get()
                   : nullptr;
    ps.span_begin = span_begin.data();
    ps.span_end = span_end.data();
    ps.span_stride = span_stride;
    ps.rows = rows.data();
    return ps;
  }

  // Fills the plane rows of grid rows [iy_begin, iy_end): codes (start labels; 0 for Fixed
  // cells and the columns past the plane), active mask (likewise), the unary energies
  // alpha * E_f of the sampled cells and the span of sampled cells per plane row; with
  // `borders`, also the border rows of every plane. Columns up to the widest plane + one
  // vector + border are written: all that the kernel reads. Unary entries of cells that are
  // not sampled keep whatever finite value they had (the kernel masks those lanes). The grid
  // rows are read in storage order (state, features and labels contiguous).
  void fill_grid_rows(const detail::PlaneSet& ps, const Problem& p, const UnaryCoefficients& c,
                      std::span<const Terrain> labels, bool warm, std::uint64_t seed,
                      int iy_begin, int iy_end, bool borders) const {
    const auto columns = std::min<std::ptrdiff_t>(
        ps.stride, std::max(ps.plane_width[0], ps.plane_width[1]) + lanes + 2);
    const int width = p.width;
    const int nf = p.model.num_features;
    if (borders) {
      for (int plane = 0; plane < 4; ++plane) {
        for (const int r : {0, ps.plane_height[plane >> 1] + 1}) {
          std::fill_n(ps.codes_row(plane, r), columns, 0U);
          std::fill_n(ps.active_row(plane, r), columns, 0U);
          if (ps.prior != nullptr) std::fill_n(ps.prior_row(plane, r), columns, 0.0F);
          const std::ptrdiff_t i = plane * ps.span_stride + r;
          ps.span_begin[i] = 0;
          ps.span_end[i] = 0;
          ps.rows[i] = detail::PlaneRow{};
        }
      }
    }
    for (int iy = iy_begin; iy < iy_end; ++iy) {
      const int py = iy & 1;
      const int r = (iy >> 1) + 1;
      std::uint32_t* code[2];
      std::uint32_t* act[2];
      float* u[2][3];
      int first[2] = {0, 0};
      int past[2] = {0, 0};
      int cells[2] = {0, 0};
      for (int px = 0; px < 2; ++px) {
        const int plane = px + 2 * py;
        code[px] = ps.codes_row(plane, r);
        act[px] = ps.active_row(plane, r);
        for (int li = 0; li < 3; ++li) u[px][li] = ps.unary_row(plane, li, r);
        std::fill_n(code[px], columns, 0U);
        std::fill_n(act[px], columns, 0U);
        if (ps.prior != nullptr) std::fill_n(ps.prior_row(plane, r), columns, 0.0F);
      }
      if (ps.prior != nullptr) {
        // every cell's value (a Fixed cell's is never read: its code 0 matches no label)
        const float* row = p.trail_prior.data() + static_cast<std::ptrdiff_t>(iy) * width;
        for (int ix = 0; ix < width; ++ix) ps.prior_row((ix & 1) + 2 * py, r)[(ix >> 1) + 1] = row[ix];
      }
      const CellState* state = p.state.data() + static_cast<std::ptrdiff_t>(iy) * width;
      const float* features = p.features.data() + static_cast<std::ptrdiff_t>(iy) * width * nf;
      const Terrain* previous = labels.data() + static_cast<std::ptrdiff_t>(iy) * width;
      for (int ix = 0; ix < width; ++ix) {
        const CellState st = state[ix];
        if (st == CellState::Fixed) continue;
        const int px = ix & 1;
        const int xp = (ix >> 1) + 1;
        float u3[kNumSampled] = {0.0F, 0.0F, 0.0F};
        if (st == CellState::Data) {
          for (int li = 0; li < kNumSampled; ++li) {
            u3[li] = std::min(unary_energy(c, features + ix * nf, li), 1e30F);  // as unary_table()
          }
        } else if (!p.carried.empty()) {
          for (int li = 0; li < kNumSampled; ++li) {
            u3[li] = static_cast<float>(
                carried_energy(p, iy * width + ix, kSampledLabels[static_cast<std::size_t>(li)]));
          }
        }
        for (int li = 0; li < kNumSampled; ++li) u[px][li][xp] = u3[li];
        act[px][xp] = ~0U;
        code[px][xp] = encode(
            detail::start_label(st, previous[ix], warm, u3, seed, iy * width + ix));
        if (past[px] == 0) first[px] = xp;
        past[px] = xp + 1;
        ++cells[px];
      }
      for (int px = 0; px < 2; ++px) {
        const int plane = px + 2 * py;
        const std::ptrdiff_t i = plane * ps.span_stride + r;
        ps.span_begin[i] = first[px];
        ps.span_end[i] = past[px];
        ps.rows[i] = detail::PlaneRow{.cells = cells[px]};
      }
    }
  }

  // Writes the labels of grid rows [iy_begin, iy_end) back from the planes.
  static void scatter_grid_rows(const detail::PlaneSet& ps, int iy_begin, int iy_end,
                                std::span<Terrain> labels) {
    for (int iy = iy_begin; iy < iy_end; ++iy) {
      const int py = iy & 1;
      const int r = (iy >> 1) + 1;
      const std::uint32_t* even = ps.codes_row(2 * py, r) + 1;
      const std::uint32_t* odd = ps.codes_row(1 + 2 * py, r) + 1;
      Terrain* out = labels.data() + static_cast<std::ptrdiff_t>(iy) * ps.width;
      for (int ix = 0; ix < ps.width; ++ix) {
        out[ix] = decode(((ix & 1) == 0 ? even : odd)[ix >> 1]);
      }
    }
  }
};

ProductionSampler::ProductionSampler(const SamplerConfig& config, WorkerPool* pool)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.config = config;
  if (pool == nullptr) {
    m.owned_pool = std::make_unique<WorkerPool>(config.threads);
    pool = m.owned_pool.get();
  }
  m.pool = pool;
  m.lanes = std::min(detail::kernel_lanes(), detail::kMaxLanes);
  const int max_pw = (std::max(config.max_width, 1) + 1) / 2;
  const int max_ph = (std::max(config.max_height, 1) + 1) / 2;
  // Border column + widest plane + a full vector past it + border, rounded to 64 bytes.
  m.stride = ((max_pw + 2 + detail::kMaxLanes + 15) / 16) * 16;
  m.plane_size = static_cast<std::ptrdiff_t>(max_ph + 2) * m.stride;
  const auto n = static_cast<std::size_t>(4 * m.plane_size);
  m.codes = make_aligned<std::uint32_t>(n);
  m.active = make_aligned<std::uint32_t>(n);
  m.unary = make_aligned<float>(3 * n);
  m.prior = make_aligned<float>(n);
  m.span_stride = max_ph + 2;
  m.span_begin.assign(static_cast<std::size_t>(4 * m.span_stride), 0);
  m.span_end.assign(static_cast<std::size_t>(4 * m.span_stride), 0);
  m.rows.assign(static_cast<std::size_t>(4 * m.span_stride), detail::PlaneRow{});
  // A few chunks per thread balance the load; at least one per thread (see run()).
  const int threads = pool->size();
  m.chunks = std::max(threads, std::min(4 * threads, max_ph));
  m.claims = std::make_unique<std::atomic<std::uint32_t>[]>(static_cast<std::size_t>(m.chunks));
  m.chunk_order.reserve(static_cast<std::size_t>(threads * m.chunks));
  const auto first_chunk = [&m, threads](int t) { return t * m.chunks / threads; };
  for (int t = 0; t < threads; ++t) {
    for (int c = first_chunk(t); c < first_chunk(t + 1); ++c) m.chunk_order.push_back(c);
    for (int k = 1; k < threads; ++k) {
      const int v = (t + k) % threads;
      for (int c = first_chunk(v + 1) - 1; c >= first_chunk(v); --c) m.chunk_order.push_back(c);
    }
  }
}

ProductionSampler::~ProductionSampler() = default;

void ProductionSampler::on_worker_threads(const std::function<void(int)>& fn) {
  impl_->pool->on_each_worker(fn);
}

int ProductionSampler::max_threads() const { return impl_->pool->size(); }

void ProductionSampler::set_pool_min_cells(int cells) { impl_->config.pool_min_cells = cells; }

const char* ProductionSampler::simd_target() { return detail::kernel_target_name(); }

SampleStats ProductionSampler::run(const Problem& problem, std::span<Terrain> labels,
                                   const Schedule& schedule, std::uint64_t seed) {
  Impl& m = *impl_;
  SampleStats stats;
  stats.status = detail::check_run(problem, labels.size(), schedule, m.config);
  if (!stats.ok()) return stats;
  stats.sampled_cells = detail::count_sampled(problem);

  const detail::PlaneSet ps = m.planes_for(problem);
  const UnaryCoefficients coefficients = unary_coefficients(problem);
  const auto chunks = static_cast<std::uint32_t>(m.chunks);
  for (std::uint32_t c = 0; c < chunks; ++c) m.claims[c].store(0, std::memory_order_relaxed);
  m.phases_done.value.store(0, std::memory_order_relaxed);
  m.chunks_done.store(0, std::memory_order_relaxed);
  m.sweep_changes.store(0, std::memory_order_relaxed);
  m.sweeps_to_run.store(schedule.sweeps, std::memory_order_relaxed);
  m.frozen_updates.store(0, std::memory_order_relaxed);
  m.sweeps_run = 0;
  m.last_changes = 0;
  const auto last_phase = [&m] {
    return 4U * static_cast<std::uint32_t>(m.sweeps_to_run.load(std::memory_order_relaxed)) + 1U;
  };
  // Rows [begin, end) of chunk c when `rows` rows are cut into `chunks` chunks.
  const auto chunk_rows = [chunks](int rows, std::uint32_t c, int& begin, int& end) {
    begin = static_cast<int>(c * static_cast<std::uint32_t>(rows) / chunks);
    end = static_cast<int>((c + 1) * static_cast<std::uint32_t>(rows) / chunks);
  };

  const auto run_chunk = [&](std::uint32_t phase, std::uint32_t chunk, std::uint32_t last) {
    int begin = 0;
    int end = 0;
    if (phase == 0) {
      chunk_rows(ps.height, chunk, begin, end);
      m.fill_grid_rows(ps, problem, coefficients, labels, schedule.warm_start, seed, begin, end,
                       chunk == 0);
    } else if (phase == last) {
      chunk_rows(ps.height, chunk, begin, end);
      Impl::scatter_grid_rows(ps, begin, end, labels);
    } else {
      const int sweep = static_cast<int>((phase - 1) / 4);
      const int plane = kColourOrder[(phase - 1) % 4];
      detail::SweepParams params =
          sweep_params(problem, schedule, seed, sweep, m.config.frozen_shortcut);
      params.phase = phase;
      chunk_rows(ps.plane_height[plane >> 1], chunk, begin, end);
      const detail::SweepCounts counts = detail::sweep_plane_rows(ps, plane, begin, end, params);
      if (counts.changes != 0) m.sweep_changes.fetch_add(counts.changes, std::memory_order_relaxed);
      if (counts.frozen != 0) m.frozen_updates.fetch_add(counts.frozen, std::memory_order_relaxed);
    }
    if (m.chunks_done.fetch_add(1, std::memory_order_acq_rel) + 1 == chunks) {
      // Last chunk of the phase: nobody touches chunks_done again before phases_done moves.
      m.chunks_done.store(0, std::memory_order_relaxed);
      if (phase >= 1 && phase < last && (phase - 1) % 4 == 3) {
        const int sweep = static_cast<int>((phase - 1) / 4);
        const int total = m.sweep_changes.exchange(0, std::memory_order_relaxed);
        m.sweeps_run = sweep + 1;
        m.last_changes = total;
        if (detail::should_stop(schedule, total, stats.sampled_cells)) {
          m.sweeps_to_run.store(sweep + 1, std::memory_order_relaxed);
        }
      }
      m.phases_done.value.store(phase + 1, std::memory_order_release);
      m.phases_done.notify();
    }
  };

  auto job = [&](int thread) {
    const int* order = &m.chunk_order[static_cast<std::size_t>(thread * m.chunks)];
    std::uint32_t phase = 0;
    for (;;) {
      // Start once the previous phase is complete, or leave once the run is over.
      m.phases_done.wait_until(
          [&](std::uint32_t done) { return done >= phase || done > last_phase(); });
      const std::uint32_t done = m.phases_done.value.load(std::memory_order_acquire);
      const std::uint32_t last = last_phase();
      if (done > last) return;
      phase = std::max(phase, done);  // a thread woken late skips what the others did
      for (std::uint32_t i = 0; i < chunks; ++i) {
        const auto c = static_cast<std::uint32_t>(order[i]);
        // claims[c] == phase: chunk c is still free in this phase (set to phase + 1 by the
        // thread that takes it); any other value: taken, or this thread is behind.
        std::uint32_t expected = phase;
        if (m.claims[c].load(std::memory_order_relaxed) != phase ||
            !m.claims[c].compare_exchange_strong(expected, phase + 1,
                                                 std::memory_order_acq_rel)) {
          continue;
        }
        run_chunk(phase, c, last);
      }
      ++phase;
    }
  };
  // A small grid (the 20 m one has 1521 cells) is done in tens of microseconds, less than
  // what waking and synchronising a second thread 80 times costs: the caller does it alone,
  // phase after phase without chunks or atomics (SamplerConfig::pool_min_cells; a pool of one
  // thread always). The labels are the same either way.
  const bool caller_only = m.pool->size() == 1 || problem.width * problem.height < m.config.pool_min_cells;
  stats.threads = caller_only ? 1 : m.pool->size();
  if (caller_only) {
    long long frozen = 0;
    m.fill_grid_rows(ps, problem, coefficients, labels, schedule.warm_start, seed, 0,
                     ps.height, true);
    for (int sweep = 0; sweep < schedule.sweeps; ++sweep) {
      detail::SweepParams params =
          sweep_params(problem, schedule, seed, sweep, m.config.frozen_shortcut);
      int changes = 0;
      for (int k = 0; k < 4; ++k) {
        const int plane = kColourOrder[k];
        params.phase = static_cast<std::uint32_t>(1 + 4 * sweep + k);
        const detail::SweepCounts counts =
            detail::sweep_plane_rows(ps, plane, 0, ps.plane_height[plane >> 1], params);
        changes += counts.changes;
        frozen += counts.frozen;
      }
      m.sweeps_run = sweep + 1;
      m.last_changes = changes;
      if (detail::should_stop(schedule, changes, stats.sampled_cells)) break;
    }
    Impl::scatter_grid_rows(ps, 0, ps.height, labels);
    m.frozen_updates.store(frozen, std::memory_order_relaxed);
  } else {
    m.pool->run_shared(job);
  }
  stats.sweeps = m.sweeps_run;
  stats.changes_last_sweep = m.last_changes;
  stats.stopped_early = m.sweeps_run < schedule.sweeps;
  stats.frozen_updates = m.frozen_updates.load(std::memory_order_relaxed);
  if (m.config.compute_energy) stats.energy = total_energy(problem, labels);
  return stats;
}

ProblemStatus ProductionSampler::conditional_energies(const Problem& problem,
                                                      std::span<const Terrain> labels,
                                                      std::span<double> out) {
  Impl& m = *impl_;
  if (const ProblemStatus s = validate(problem, labels.size()); s != ProblemStatus::Ok) return s;
  if (problem.width > m.config.max_width || problem.height > m.config.max_height) {
    return ProblemStatus::TooLarge;
  }
  if (out.size() < labels.size() * kNumSampled) return ProblemStatus::BadLabelsSize;
  if (!m.energies) m.energies = make_aligned<float>(static_cast<std::size_t>(12 * m.plane_size));
  const detail::PlaneSet ps = m.planes_for(problem);
  const UnaryCoefficients coefficients = unary_coefficients(problem);
  m.fill_grid_rows(ps, problem, coefficients, labels, true, 0, 0, problem.height, true);
  for (int plane = 0; plane < 4; ++plane) {
    const int px = plane & 1;
    const int py = plane >> 1;
    detail::plane_energies(ps, plane, 0, ps.plane_height[py], problem.beta, problem.beta_diag,
                           m.energies.get());
    for (int y = 0; y < ps.plane_height[py]; ++y) {
      for (int x = 0; x < ps.plane_width[px]; ++x) {
        const auto cell = static_cast<std::size_t>((2 * y + py) * problem.width + 2 * x + px);
        for (int li = 0; li < kNumSampled; ++li) {
          out[cell * kNumSampled + static_cast<std::size_t>(li)] =
              m.energies[static_cast<std::size_t>((plane * 3 + li) * m.plane_size +
                                                  (y + 1) * m.stride + x + 1)];
        }
      }
    }
  }
  return ProblemStatus::Ok;
}

std::unique_ptr<Sampler> make_sampler(std::string_view name, const SamplerConfig& config,
                                      WorkerPool* pool) {
  if (name == "basic") return std::make_unique<BasicSampler>(config);
  if (name == "feature") return std::make_unique<FeatureSampler>(config);
  if (name == "multicore") return std::make_unique<MulticoreSampler>(config, pool);
  if (name == "production") return std::make_unique<ProductionSampler>(config, pool);
  return nullptr;
}

}  // namespace terraind::mrf
