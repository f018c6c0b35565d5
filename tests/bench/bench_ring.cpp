// SpscRing against boost::lockfree::spsc_queue (the suggestion): a producer thread pushes
// packet-sized slots (the rx -> perception edge) or 8-byte items through a small ring while the
// benchmark thread pops. Counter: items_per_second. The ring is kept only if it measures at least
// as well (docs/architecture.md, "Rings").
#include <benchmark/benchmark.h>

#include <array>
#include <atomic>
#include <boost/lockfree/spsc_queue.hpp>
#include <cstdint>
#include <thread>

#include "terraind/pipeline/spsc_ring.hpp"

namespace {

struct Slot {  // same size as a hal::Datagram packet slot
  std::array<std::uint8_t, 1600> bytes{};
  std::uint64_t seq = 0;
};

constexpr std::size_t kCapacity = 1024;
constexpr std::uint64_t kItems = 200'000;

template <typename T>
void set_seq(T& v, std::uint64_t s) {
  if constexpr (std::is_same_v<T, Slot>) v.seq = s; else v = s;
}
template <typename T>
std::uint64_t get_seq(const T& v) {
  if constexpr (std::is_same_v<T, Slot>) return v.seq; else return v;
}

template <typename T>
void BM_Ring_Terraind(benchmark::State& state) {
  for (auto _ : state) {
    terraind::SpscRing<T> ring(kCapacity);
    std::thread producer([&] {
      T v{};
      for (std::uint64_t i = 0; i < kItems;) {
        set_seq(v, i);
        if (ring.try_push(v)) ++i;
      }
    });
    std::uint64_t sum = 0;
    for (std::uint64_t n = 0; n < kItems;) {
      if (T* f = ring.front()) {
        sum += get_seq(*f);
        ring.pop();
        ++n;
      }
    }
    producer.join();
    benchmark::DoNotOptimize(sum);
  }
  state.counters["items_per_second"] = benchmark::Counter(
      static_cast<double>(kItems) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
}

template <typename T>
void BM_Ring_BoostLockfree(benchmark::State& state) {
  for (auto _ : state) {
    boost::lockfree::spsc_queue<T> ring(kCapacity);
    std::thread producer([&] {
      T v{};
      for (std::uint64_t i = 0; i < kItems;) {
        set_seq(v, i);
        if (ring.push(v)) ++i;
      }
    });
    std::uint64_t sum = 0;
    for (std::uint64_t n = 0; n < kItems;) {
      // consume_one reads in place, like front()/pop() above.
      if (ring.consume_one([&](const T& x) { sum += get_seq(x); })) ++n;
    }
    producer.join();
    benchmark::DoNotOptimize(sum);
  }
  state.counters["items_per_second"] = benchmark::Counter(
      static_cast<double>(kItems) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
}

}  // namespace

BENCHMARK_TEMPLATE(BM_Ring_Terraind, std::uint64_t)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_Ring_BoostLockfree, std::uint64_t)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_Ring_Terraind, Slot)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_Ring_BoostLockfree, Slot)->UseRealTime()->Unit(benchmark::kMillisecond);
