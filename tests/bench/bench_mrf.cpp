// BM_Mrf_<Variant>/<grid size in m>: the thesis' Table 4.4 (4.4.1.1) on this machine. Every
// variant runs the same schedule (the defaults of the config's mrf section, which the shipped
// configurations use) on the same problem, built by the terrain classifier of the pipeline
// (levelled grid, features, fill radius) from a real KITTI HDL-64E scan (SemanticKITTI
// sequence 00, scan 0) with a hand-set model, cold-started every iteration like a first scan.
//
// Counters: ns_per_site_update, the CPU time of the whole process (all threads, spinning
// included) per site update (sampled cells x sweeps run); cpu_ms, that CPU time per run;
// frozen_share (Production), the share of site updates the kernel's frozen shortcut drew. The
// Time column is wall time (for Multicore and Production: the latency a scan sees), the CPU
// column the CPU time of the calling thread only. Run with --benchmark_repetitions=N for
// mean, stddev, min and max (min and max are registered here).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <ctime>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "mrf_test_problems.hpp"
#include "terraind/config/terrain_section.hpp"
#include "terraind/pipeline/mrf/sampler.hpp"
#include "test_data.hpp"

namespace {

using terraind::Terrain;
namespace mrf = terraind::mrf;

double process_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e9 + static_cast<double>(ts.tv_nsec);
}

const mrf::Problem& problem_for(int size_m) {
  static std::map<int, mrf::Problem> cache;
  auto it = cache.find(size_m);
  if (it == cache.end()) {
    it = cache
             .emplace(size_m, terraind::test::pipeline_scan_problem(
                                  terraind::test::data("semantickitti/sequences/00/velodyne/000000.bin"),
                                  size_m))
             .first;
  }
  return it->second;
}

mrf::Schedule shipped_schedule() {
  const terraind::config::MrfConfig c;
  mrf::Schedule s;
  s.sweeps = c.sweeps;
  s.t_start = static_cast<float>(c.t_start);
  s.cooling = static_cast<float>(c.cooling);
  s.t_end = static_cast<float>(c.t_end);
  s.stop_change_fraction = static_cast<float>(c.stop_change_fraction);
  s.warm_start = false;
  return s;
}

void bench_variant(benchmark::State& state, const char* variant, int threads, int pool_min_cells) {
  const mrf::Problem& p = problem_for(static_cast<int>(state.range(0)));
  mrf::SamplerConfig config;
  config.max_width = p.width;
  config.max_height = p.height;
  config.threads = threads;
  config.pool_min_cells = pool_min_cells;
  const std::unique_ptr<mrf::Sampler> sampler = mrf::make_sampler(variant, config);
  const mrf::Schedule schedule = shipped_schedule();
  std::vector<Terrain> labels(p.state.size(), Terrain::Unknown);
  double updates = 0.0;
  double frozen = 0.0;
  int threads_used = 0;
  const double cpu_begin = process_cpu_ns();
  for (auto _ : state) {
    const mrf::SampleStats st = sampler->run(p, labels, schedule, 1);
    if (!st.ok()) {
      state.SkipWithError(mrf::to_string(st.status));
      break;
    }
    benchmark::DoNotOptimize(labels.data());
    benchmark::ClobberMemory();
    updates += static_cast<double>(st.sweeps) * st.sampled_cells;
    frozen += static_cast<double>(st.frozen_updates);
    threads_used = st.threads;
  }
  const double cpu_ns = process_cpu_ns() - cpu_begin;
  state.counters["ns_per_site_update"] = updates > 0.0 ? cpu_ns / updates : 0.0;
  state.counters["cpu_ms"] = cpu_ns * 1e-6 / static_cast<double>(std::max<benchmark::IterationCount>(state.iterations(), 1));
  if (std::string(variant) == "production") {
    state.counters["frozen_share"] = updates > 0.0 ? frozen / updates : 0.0;
  }
  state.counters["cells"] = static_cast<double>(p.width * p.height);
  int sampled = 0;
  for (const mrf::CellState c : p.state) sampled += c != mrf::CellState::Fixed ? 1 : 0;
  state.counters["sampled"] = sampled;
  std::string label = "sweeps=" + std::to_string(schedule.sweeps);
  if (std::string(variant) == "production") label += " simd=" + std::string(mrf::ProductionSampler::simd_target());
  if (std::string(variant) == "multicore" || std::string(variant) == "production") {
    label += " threads=" + std::to_string(threads_used);
  }
  state.SetLabel(label);
}

const terraind::config::MrfConfig kShipped;

void BM_Mrf_Basic(benchmark::State& state) { bench_variant(state, "basic", 1, kShipped.pool_min_cells); }
void BM_Mrf_Feature(benchmark::State& state) { bench_variant(state, "feature", 1, kShipped.pool_min_cells); }
void BM_Mrf_Multicore(benchmark::State& state) {
  bench_variant(state, "multicore", kShipped.threads, kShipped.pool_min_cells);
}
void BM_Mrf_Production(benchmark::State& state) {
  bench_variant(state, "production", kShipped.threads, kShipped.pool_min_cells);
}
// BM_SamplerThreads/<grid size in m>/<threads>: Production on that many threads at every size
// (mrf.pool_min_cells 0; one thread runs on the caller alone), to find where a second thread
// starts to pay on this computer: set mrf.pool_min_cells between the two sizes where the
// ratio of wall times crosses 1.
void BM_SamplerThreads(benchmark::State& state) {
  bench_variant(state, "production", static_cast<int>(state.range(1)), 0);
}

double stat_min(const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); }
double stat_max(const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); }

void sizes(benchmark::internal::Benchmark* b) {
  b->Arg(20)->Arg(40)->Arg(60)->Arg(80)->Arg(100)->Unit(benchmark::kMillisecond);
  b->ComputeStatistics("min", stat_min)->ComputeStatistics("max", stat_max);
}

BENCHMARK(BM_Mrf_Basic)->Apply(sizes);
BENCHMARK(BM_Mrf_Feature)->Apply(sizes);
// No UseRealTime()/MeasureProcessCPUTime() here: they would append "/real_time" and
// "/process_time" to the names, which DESIGN.md fixes. The Time column is wall time anyway,
// and the counters below give process CPU time.
BENCHMARK(BM_Mrf_Multicore)->Apply(sizes);
BENCHMARK(BM_Mrf_Production)->Apply(sizes);
BENCHMARK(BM_SamplerThreads)
    ->ArgsProduct({{20, 30, 40, 60, 80, 100}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->ComputeStatistics("min", stat_min)
    ->ComputeStatistics("max", stat_max);

}  // namespace
