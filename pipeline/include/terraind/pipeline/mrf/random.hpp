// Random numbers of the Gibbs samplers. Every stream is derived from the caller's seed and the
// position in the work (sweep, row, cell), never from which thread does the work, so that a
// fixed seed gives the same labels for a given thread count however the threads are scheduled.
#pragma once

#include <cstdint>

namespace terraind::mrf {

/// The finaliser of SplitMix64 (Steele, Lea, Flood 2014): a bijective 64-bit mix.
inline std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31U);
}

/// Seed of the stream for (seed, a, b), e.g. (seed, sweep, row).
inline std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t a, std::uint64_t b) {
  return mix64(mix64(seed ^ 0x6A09E667F3BCC909ULL) + mix64(a * 0x9E3779B97F4A7C15ULL + b));
}

/// SplitMix64: the sequential stream of the scalar samplers (one draw per site update).
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    state_ += 0x9E3779B97F4A7C15ULL;
    return mix64(state_);
  }
  /// Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next() >> 11U) * 0x1.0p-53; }

 private:
  std::uint64_t state_;
};

/// A 32-bit integer hash with low bias (the "lowbias32" constants found by C. Wellons' hash
/// prospector). The production sampler applies it lane by lane, see counter_uniform().
inline std::uint32_t hash32(std::uint32_t x) {
  x ^= x >> 16U;
  x *= 0x7FEB352DU;
  x ^= x >> 15U;
  x *= 0x846CA68BU;
  x ^= x >> 16U;
  return x;
}

/// Keys of one sweep of the counter-based stream of the production sampler.
struct SweepKeys {
  std::uint32_t k1;
  std::uint32_t k2;
};
inline SweepKeys sweep_keys(std::uint64_t seed, int sweep) {
  const std::uint64_t s = stream_seed(seed, static_cast<std::uint64_t>(sweep), 0x5EEDULL);
  return {static_cast<std::uint32_t>(s), static_cast<std::uint32_t>(s >> 32U)};
}

/// Counter-based uniform for one site update: two keyed rounds of hash32 over the cell index,
/// whose top 23 bits pick one of the 2^23 midpoints (k + 1/2) 2^-23, so 2^-24 <= u <= 1 - 2^-24
/// (never 0: the frozen shortcut of the vector kernel relies on it). Needs no state, so any
/// thread and any SIMD lane can draw the number of any cell; the vector kernel computes exactly
/// this function.
inline float counter_uniform(SweepKeys k, std::uint32_t cell) {
  const std::uint32_t h = hash32(hash32(cell ^ k.k1) + k.k2);
  return static_cast<float>(h >> 9U) * 0x1.0p-23F + 0x1.0p-24F;
}

}  // namespace terraind::mrf
