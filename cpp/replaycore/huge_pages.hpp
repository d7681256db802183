#pragma once
// Transparent huge pages for the big per-slot arrays. Sampling touches random slots of arrays
// that reach gigabytes at capacity 10^7; with 4 KiB pages nearly every access is also a TLB
// miss (a page walk, in a VM a two-dimensional one). A hint only: it never changes contents,
// and untouched memory stays unbacked. No-op off Linux or for arrays under 4 MiB.
#include <cstddef>
#include <cstdint>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace replaycore {

inline void advise_huge_pages(const void* data, size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr uintptr_t kHuge = uintptr_t{2} << 20;
  if (data == nullptr || bytes < 2 * kHuge) return;
  const uintptr_t begin = (reinterpret_cast<uintptr_t>(data) + kHuge - 1) & ~(kHuge - 1);
  const uintptr_t end = (reinterpret_cast<uintptr_t>(data) + bytes) & ~(kHuge - 1);
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);  // best effort
#else
  (void)data;
  (void)bytes;
#endif
}

// v = n copies of value, with the storage advised before it is first touched.
template <typename T>
void assign_huge(std::vector<T>& v, size_t n, const T& value) {
  std::vector<T>().swap(v);
  v.reserve(n);
  advise_huge_pages(v.data(), n * sizeof(T));
  v.assign(n, value);
}

// For storage that arrived already written (a loaded checkpoint): the kernel may collapse it.
template <typename T>
void advise_huge(const std::vector<T>& v) {
  advise_huge_pages(v.data(), v.size() * sizeof(T));
}

}  // namespace replaycore
