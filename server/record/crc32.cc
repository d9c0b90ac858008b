#include "record/crc32.h"

#include <zlib.h>

namespace ttv {

uint32_t Crc32Update(uint32_t state, const void* data, size_t size) {
  // zlib's crc32 takes and returns the finished value (initial 0); ours runs unfinished.
  return static_cast<uint32_t>(crc32_z(state ^ 0xFFFFFFFFu, static_cast<const Bytef*>(data), size)) ^
         0xFFFFFFFFu;
}

}  // namespace ttv
