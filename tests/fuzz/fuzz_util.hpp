// What the fuzz targets share: an invariant that stops the run where it fails, and raw values
// from the input's bytes (NaN, infinities and denormals included, as the bytes make them).
#pragma once

#include <cstdint>
#include <cstring>

namespace terraind::fuzz {

/// Traps (libFuzzer reports the input) when an invariant does not hold.
inline void check(bool ok) {
  if (!ok) __builtin_trap();
}

/// The float whose bytes start at p (4 bytes, host order).
inline float f32(const std::uint8_t* p) {
  float f = 0.0F;
  std::memcpy(&f, p, sizeof f);
  return f;
}

}  // namespace terraind::fuzz
