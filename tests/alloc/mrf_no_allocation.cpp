// After construction, no sampler allocates on the heap per run (DESIGN.md: nothing allocates
// on the perception path after start-up). A separate binary, because it replaces the global
// operator new to count allocations. Exit status 0: no allocation seen.
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <vector>

#include "mrf_test_problems.hpp"
#include "terraind/pipeline/mrf/sampler.hpp"
#include "test_data.hpp"

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  const auto al = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

int main() {
  using namespace terraind;
  const mrf::Problem p =
      test::scan_problem(test::data("semantickitti/sequences/00/velodyne/000000.bin"));
  mrf::Schedule schedule;
  schedule.stop_change_fraction = 0.001F;
  int failures = 0;
  for (const char* name : {"basic", "feature", "multicore", "production"}) {
    mrf::SamplerConfig config;
    config.threads = 2;
    config.compute_energy = true;
    const auto sampler = mrf::make_sampler(name, config);
    std::vector<Terrain> labels(p.state.size(), Terrain::Unknown);
    sampler->run(p, labels, schedule, 1);  // first run: lazy set-up of the library, if any
    const long before = g_allocations.load();
    for (std::uint64_t seed = 2; seed < 6; ++seed) {
      schedule.warm_start = (seed % 2) == 0;
      if (!sampler->run(p, labels, schedule, seed).ok()) ++failures;
    }
    const long n = g_allocations.load() - before;
    std::printf("%-10s %ld heap allocations in 4 runs\n", name, n);
    if (n != 0) ++failures;
  }
  return failures == 0 ? 0 : 1;
}
