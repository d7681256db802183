#include "exact_hash.hpp"

#include "hashing.hpp"

namespace replaycore {

void ExactHash::encode(const void* data, ObsDtype dtype, int64_t count, uint64_t* keys) const {
  require_bound();
  const size_t frame_bytes = static_cast<size_t>(features()) * itemsize(dtype);
  const auto* bytes = static_cast<const uint8_t*>(data);
  for (int64_t i = 0; i < count; ++i) {
    keys[i] = hash_bytes(bytes + static_cast<size_t>(i) * frame_bytes, frame_bytes, 0x5EEDULL);
  }
}

}  // namespace replaycore
