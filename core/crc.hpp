// Checksums used on files and the wire: CRC-32 (IEEE 802.3, reflected, as zlib's crc32) for
// policy files, CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection) for CAN transfers.
// Table-driven, tables built at compile time.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace aware {

namespace detail {
constexpr std::array<std::uint32_t, 256> crc32_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}
constexpr std::array<std::uint16_t, 256> crc16_table() {
  std::array<std::uint16_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint16_t c = static_cast<std::uint16_t>(i << 8);
    for (int k = 0; k < 8; ++k) c = static_cast<std::uint16_t>((c & 0x8000u) ? (c << 1) ^ 0x1021u : c << 1);
    t[i] = c;
  }
  return t;
}
inline constexpr auto kCrc32Table = crc32_table();
inline constexpr auto kCrc16Table = crc16_table();
}  // namespace detail

// Continue with `crc` = the previous result (start with 0).
constexpr std::uint32_t crc32(const std::uint8_t* p, std::size_t n, std::uint32_t crc = 0) {
  crc = ~crc;
  for (std::size_t i = 0; i < n; ++i) crc = detail::kCrc32Table[(crc ^ p[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

// Continue with `crc` = the previous result (start with 0xFFFF).
constexpr std::uint16_t crc16_ccitt_false(const std::uint8_t* p, std::size_t n, std::uint16_t crc = 0xFFFF) {
  for (std::size_t i = 0; i < n; ++i)
    crc = static_cast<std::uint16_t>((crc << 8) ^ detail::kCrc16Table[((crc >> 8) ^ p[i]) & 0xFFu]);
  return crc;
}

}  // namespace aware
