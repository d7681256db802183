#pragma once
// 64-bit hashing used for state keys. All functions are pure, O(length), and
// platform-independent (little- and big-endian machines read words the same way via memcpy
// on the byte order of the host; keys are not meant to be portable across byte orders).
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace replaycore {

// SplitMix64 finaliser: a bijection on 64-bit words with full avalanche.
inline uint64_t mix64(uint64_t x) {
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

inline uint64_t hash_combine(uint64_t seed, uint64_t value) {
  return mix64(seed ^ (value + 0x9E3779B97F4A7C15ULL + (seed << 6) + (seed >> 2)));
}

// Hash of a byte string, eight bytes at a time.
inline uint64_t hash_bytes(const uint8_t* data, size_t length, uint64_t seed) {
  uint64_t h = mix64(seed ^ (length * 0x9E3779B97F4A7C15ULL));
  size_t i = 0;
  for (; i + 8 <= length; i += 8) {
    uint64_t word;
    std::memcpy(&word, data + i, 8);
    h = (h ^ word) * 0xFF51AFD7ED558CCDULL;
    h ^= h >> 32;
  }
  if (i < length) {
    uint64_t word = 0;
    std::memcpy(&word, data + i, length - i);
    h = (h ^ word) * 0xC4CEB9FE1A85EC53ULL;
    h ^= h >> 32;
  }
  return mix64(h);
}

}  // namespace replaycore
