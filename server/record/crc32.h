// CRC-32 as MCAP uses it (the zlib / ISO-HDLC polynomial 0xEDB88320, reflected, initial value and
// final xor 0xFFFFFFFF): Crc32("123456789") == 0xCBF43926. zlib's crc32 computes it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace ttv {

// Running form: start with kCrc32Init, feed bytes with Crc32Update, finish with Crc32Final.
inline constexpr uint32_t kCrc32Init = 0xFFFFFFFFu;
uint32_t Crc32Update(uint32_t state, const void* data, size_t size);
inline uint32_t Crc32Final(uint32_t state) { return state ^ 0xFFFFFFFFu; }

inline uint32_t Crc32(std::string_view bytes) {
  return Crc32Final(Crc32Update(kCrc32Init, bytes.data(), bytes.size()));
}

}  // namespace ttv
