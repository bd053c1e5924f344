#pragma once
// CRC-32 (IEEE 802.3 polynomial, reflected, as in zlib and PNG).
#include <cstddef>
#include <cstdint>

namespace airhockey::sac::detail {
/// Continues a CRC over `n` bytes; start with crc = 0.
std::uint32_t crc32(const void* data, std::size_t n, std::uint32_t crc = 0);
}  // namespace airhockey::sac::detail
