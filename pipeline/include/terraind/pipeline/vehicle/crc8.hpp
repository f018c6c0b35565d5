// CRC-8/SAE-J1850 (polynomial 0x1D, initial value 0xFF, final XOR 0xFF, not reflected), the
// CRC of AUTOSAR E2E profile 1 that protects the drive command frames (DESIGN.md "CAN").
// Catalogue check value: crc8_sae_j1850("123456789") = 0x4B.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace terraind::vehicle {

namespace detail {
constexpr std::array<std::uint8_t, 256> make_crc8_table(std::uint8_t poly) {
  std::array<std::uint8_t, 256> t{};
  for (int i = 0; i < 256; ++i) {
    auto c = static_cast<std::uint8_t>(i);
    for (int b = 0; b < 8; ++b) {
      c = (c & 0x80U) != 0 ? static_cast<std::uint8_t>((c << 1) ^ poly)
                           : static_cast<std::uint8_t>(c << 1);
    }
    t[static_cast<std::size_t>(i)] = c;
  }
  return t;
}
inline constexpr std::array<std::uint8_t, 256> kCrc8Table = make_crc8_table(0x1D);
}  // namespace detail

inline constexpr std::uint8_t kCrc8Init = 0xFF;
inline constexpr std::uint8_t kCrc8XorOut = 0xFF;

/// Continues a CRC over `n` bytes. `state` is the raw register (start with kCrc8Init); the
/// final XOR is applied by crc8_finish. Chaining calls equals one call over the concatenation,
/// which is how E2E profile 1 feeds the data id and then the payload.
constexpr std::uint8_t crc8_update(std::uint8_t state, const std::uint8_t* p, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) state = detail::kCrc8Table[state ^ p[i]];
  return state;
}
constexpr std::uint8_t crc8_finish(std::uint8_t state) {
  return static_cast<std::uint8_t>(state ^ kCrc8XorOut);
}
/// CRC-8/SAE-J1850 of one buffer.
constexpr std::uint8_t crc8_sae_j1850(const std::uint8_t* p, std::size_t n) {
  return crc8_finish(crc8_update(kCrc8Init, p, n));
}

/// E2E profile 1 style CRC of an 8-byte-or-shorter frame whose byte 0 carries the CRC:
/// CRC over the 16-bit data id (low byte first, then high byte) followed by bytes 1..n-1.
constexpr std::uint8_t e2e_crc(std::uint16_t data_id, const std::uint8_t* frame, std::size_t n) {
  const std::uint8_t id[2] = {static_cast<std::uint8_t>(data_id & 0xFFU),
                              static_cast<std::uint8_t>(data_id >> 8)};
  std::uint8_t s = crc8_update(kCrc8Init, id, 2);
  if (n > 1) s = crc8_update(s, frame + 1, n - 1);
  return crc8_finish(s);
}

}  // namespace terraind::vehicle
