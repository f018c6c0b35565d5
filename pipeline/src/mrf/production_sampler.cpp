// The production sampler: exact Gibbs sampling in parallel by graph colouring [GLGG11]
// (thesis 4.4.1). The king's graph of the 8-neighbourhood needs 4 colours (a 2-colouring would
// put diagonal neighbours in one colour): cell (ix, iy) has colour (ix mod 2) + 2 (iy mod 2).
// A sweep updates the 4 colours in turn; the sites of one colour are conditionally independent
// given the others, so updating them all at once (split into row ranges over the threads of
// the pool, a barrier after each colour) draws from exactly the same conditionals as a
// sequential scan in colour order. Layout and vector kernel: production_kernel.hpp/.cpp.
//
// All storage is allocated at construction for the largest grid; a run allocates nothing.
#include <algorithm>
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

Terrain decode(std::uint32_t code) {
  switch (code) {
    case detail::kCodeStreet: return Terrain::Street;
    case detail::kCodeRough: return Terrain::Rough;
    case detail::kCodeObstacle: return Terrain::Obstacle;
    default: break;
  }
  return Terrain::Unknown;
}

// Sweep order of the colours; any fixed order is a valid deterministic-scan Gibbs sampler.
constexpr int kColourOrder[4] = {0, 1, 2, 3};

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
  AlignedArray<float> energies;  ///< only for conditional_energies(); allocated on first use
  std::vector<int> changes;      ///< [2][threads], by sweep parity

  [[nodiscard]] detail::PlaneSet planes_for(const Problem& p) const {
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
    return ps;
  }

  // Fills padded rows [r_begin, r_end) of one plane: codes (start labels), active mask and the
  // unary energies alpha * E_f; the border and the columns past the plane get zeros. Columns
  // up to the widest plane + one vector + border are written: all that the kernel reads.
  void fill_rows(const detail::PlaneSet& ps, const Problem& p, const UnaryCoefficients& c,
                 std::span<const Terrain> labels, bool warm, std::uint64_t seed, int plane,
                 int r_begin, int r_end) const {
    const int px = plane & 1;
    const int py = plane >> 1;
    const int pw = ps.plane_width[px];
    const int ph = ps.plane_height[py];
    const auto columns = std::min<std::ptrdiff_t>(
        ps.stride, std::max(ps.plane_width[0], ps.plane_width[1]) + lanes + 2);
    const int nf = p.model.num_features;
    for (int r = r_begin; r < r_end; ++r) {
      std::uint32_t* code = ps.codes_row(plane, r);
      std::uint32_t* act = ps.active_row(plane, r);
      float* u[3] = {ps.unary_row(plane, 0, r), ps.unary_row(plane, 1, r),
                     ps.unary_row(plane, 2, r)};
      std::fill_n(code, columns, 0U);
      std::fill_n(act, columns, 0U);
      for (float* ul : u) std::fill_n(ul, columns, 0.0F);
      if (r < 1 || r > ph) continue;
      const int iy = 2 * (r - 1) + py;
      for (int xp = 1; xp <= pw; ++xp) {
        const int ix = 2 * (xp - 1) + px;
        const int cell = iy * p.width + ix;
        const CellState state = p.state[static_cast<std::size_t>(cell)];
        if (state == CellState::Fixed) continue;
        float u3[kNumSampled] = {0.0F, 0.0F, 0.0F};
        if (state == CellState::Data) {
          const float* f = p.features.data() + static_cast<std::ptrdiff_t>(cell) * nf;
          for (int li = 0; li < kNumSampled; ++li) {
            u3[li] = std::min(unary_energy(c, f, li), 1e30F);  // as unary_table()
          }
        }
        for (int li = 0; li < kNumSampled; ++li) u[li][xp] = u3[li];
        act[xp] = ~0U;
        code[xp] = encode(detail::start_label(state, labels[static_cast<std::size_t>(cell)],
                                              warm, u3, seed, cell));
      }
    }
  }

  static void scatter_rows(const detail::PlaneSet& ps, int plane, int y_begin, int y_end,
                           std::span<Terrain> labels) {
    const int px = plane & 1;
    const int py = plane >> 1;
    for (int y = y_begin; y < y_end; ++y) {
      const std::uint32_t* code = ps.codes_row(plane, y + 1);
      const int iy = 2 * y + py;
      for (int x = 0; x < ps.plane_width[px]; ++x) {
        labels[static_cast<std::size_t>(iy * ps.width + 2 * x + px)] = decode(code[x + 1]);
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
  m.changes.assign(2 * static_cast<std::size_t>(pool->size()), 0);
}

ProductionSampler::~ProductionSampler() = default;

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
  const int threads = m.pool->size();
  WorkerPool& pool = *m.pool;

  auto job = [&](int thread) {
    const auto slice = [thread, threads](int rows, int& begin, int& end) {
      begin = thread * rows / threads;
      end = (thread + 1) * rows / threads;
    };
    int begin = 0;
    int end = 0;
    for (int plane = 0; plane < 4; ++plane) {
      slice(ps.plane_height[plane >> 1] + 2, begin, end);
      m.fill_rows(ps, problem, coefficients, labels, schedule.warm_start, seed, plane, begin,
                  end);
    }
    pool.barrier();
    for (int sweep = 0; sweep < schedule.sweeps; ++sweep) {
      const SweepKeys keys = sweep_keys(seed, sweep);
      detail::SweepParams params;
      params.inv_temperature = static_cast<float>(1.0 / temperature(schedule, sweep));
      params.beta = problem.beta;
      params.beta_diag = problem.beta_diag;
      params.key1 = keys.k1;
      params.key2 = keys.k2;
      int changes = 0;
      int* slot = &m.changes[static_cast<std::size_t>((sweep & 1) * threads)];
      for (const int plane : kColourOrder) {
        slice(ps.plane_height[plane >> 1], begin, end);
        changes += detail::sweep_plane_rows(ps, plane, begin, end, params);
        if (plane == kColourOrder[3]) slot[thread] = changes;
        pool.barrier();
      }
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
    for (int plane = 0; plane < 4; ++plane) {
      slice(ps.plane_height[plane >> 1], begin, end);
      Impl::scatter_rows(ps, plane, begin, end, labels);
    }
  };
  pool.run(job);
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
  for (int plane = 0; plane < 4; ++plane) {
    m.fill_rows(ps, problem, coefficients, labels, true, 0, plane, 0,
                ps.plane_height[plane >> 1] + 2);
  }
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
