// Multi-byte values off the wire, byte order decoded explicitly (STYLE.md habit 2: never a
// struct or pointer cast over a buffer). Private to hal/src; the caller bounds-checks `p`.
#pragma once

#include <bit>
#include <cstdint>

namespace terraind::hal::bytes {

[[nodiscard]] inline std::uint16_t le16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
[[nodiscard]] inline std::uint32_t le32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8U) |
         (static_cast<std::uint32_t>(p[2]) << 16U) | (static_cast<std::uint32_t>(p[3]) << 24U);
}
[[nodiscard]] inline float le_float(const std::uint8_t* p) { return std::bit_cast<float>(le32(p)); }

[[nodiscard]] inline std::uint16_t be16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
}
[[nodiscard]] inline std::uint32_t be32(const std::uint8_t* p) {
  return (static_cast<std::uint32_t>(p[0]) << 24U) | (static_cast<std::uint32_t>(p[1]) << 16U) |
         (static_cast<std::uint32_t>(p[2]) << 8U) | static_cast<std::uint32_t>(p[3]);
}
[[nodiscard]] inline std::uint64_t be64(const std::uint8_t* p) {
  return (static_cast<std::uint64_t>(be32(p)) << 32U) | be32(p + 4);
}

}  // namespace terraind::hal::bytes
