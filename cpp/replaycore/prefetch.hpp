#pragma once
// Software prefetch hints. A hint never changes results; it lets the independent cache
// misses of one batch (random frames, per-slot columns, tree nodes) overlap instead of being
// paid one after another. No-ops on compilers without __builtin_prefetch.
#include <cstddef>
#include <cstdint>

namespace replaycore {

// __builtin_prefetch(address, kWrite, kLocality): both must be compile-time constants.
template <int kWrite, int kLocality>
inline void prefetch_hint(const void* address) {
#if defined(__GNUC__) || defined(__clang__)
  __builtin_prefetch(address, kWrite, kLocality);
#else
  (void)address;
#endif
}

inline void prefetch(const void* address) { prefetch_hint<0, 3>(address); }

// For a line that will be read once and not again soon (a random record of a ring far larger
// than the cache): requested without a place in the outer caches (x86: prefetchnta).
inline void prefetch_once(const void* address) { prefetch_hint<0, 0>(address); }

inline void prefetch_for_write(const void* address) { prefetch_hint<1, 3>(address); }

// Every cache line of [data, data + bytes). O(bytes / 64).
inline void prefetch_range(const void* data, size_t bytes) {
  const uintptr_t begin = reinterpret_cast<uintptr_t>(data) & ~static_cast<uintptr_t>(63);
  const uintptr_t end = reinterpret_cast<uintptr_t>(data) + bytes;
  for (uintptr_t line = begin; line < end; line += 64) prefetch(reinterpret_cast<const void*>(line));
}

}  // namespace replaycore
