// Memory floor for sampling: (1) streaming read bandwidth; (2) the best random gather of
// 2 x 32 frames of 400 bytes from a 40 MB ring (all 64 frames prefetched, then copied);
// (3) the random line reads of an index-only sample at capacity 1e5 and 1e7, and (4) those of
// an index-only PER sample.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>
#include <algorithm>
#include <tuple>
#include <sys/mman.h>
using namespace std;
using clk = chrono::steady_clock;
static inline void pf(const uint8_t* p, size_t n) {
  for (uintptr_t a = reinterpret_cast<uintptr_t>(p) & ~uintptr_t(63); a < reinterpret_cast<uintptr_t>(p) + n; a += 64)
    __builtin_prefetch(reinterpret_cast<const void*>(a));
}
int main() {
  const size_t big = size_t(1) << 30;
  uint8_t* a = static_cast<uint8_t*>(aligned_alloc(1 << 21, big));
  madvise(a, big, MADV_HUGEPAGE);
  memset(a, 1, big);
  double best = 1e9; uint64_t s = 0;
  for (int r = 0; r < 3; ++r) {
    auto t0 = clk::now();
    const uint64_t* w = reinterpret_cast<const uint64_t*>(a);
    uint64_t x0 = 0, x1 = 0, x2 = 0, x3 = 0;
    for (size_t i = 0; i < big / 8; i += 4) { x0 += w[i]; x1 += w[i + 1]; x2 += w[i + 2]; x3 += w[i + 3]; }
    s += x0 + x1 + x2 + x3;
    best = min(best, chrono::duration<double>(clk::now() - t0).count());
  }
  printf("stream read bandwidth: %.1f GB/s\n", big / best / 1e9);
  const size_t cap = 100000, F = 400, B = 32;
  vector<uint64_t> ids(2 * B);
  vector<uint8_t> out(2 * B * F);
  mt19937_64 rng(1);
  const int reps = 20000;
  vector<double> times;
  for (int r = 0; r < reps; ++r) {
    for (auto& id : ids) id = rng() % cap;
    auto t0 = clk::now();
    for (size_t i = 0; i < 2 * B; ++i) pf(a + ids[i] * F, F);
    for (size_t i = 0; i < 2 * B; ++i) memcpy(&out[i * F], a + ids[i] * F, F);
    times.push_back(chrono::duration<double, micro>(clk::now() - t0).count());
    s += out[r % out.size()];
    // touch 8 MB elsewhere so the ring is not all in L2 between batches
    for (size_t k = 0; k < (8u << 20); k += 64) s += a[(600u << 20) + k + (r & 63)];
  }
  sort(times.begin(), times.end());
  printf("random gather of 64 x 400 B from a 40 MB ring: median %.2f us (%.1f GB/s), p10 %.2f us\n",
         times[reps / 2], 2 * B * F / times[reps / 2] / 1e3, times[reps / 10]);
  // (3) The memory part of an index-only sample (16-byte frames) at capacity 1e5 and 1e7:
  // 32 slot records (32 B) and 32 frames (16 B) at random, every line requested first, then
  // read: one round of 64 independent misses (UER), and two dependent rounds (USR: a bucket
  // member first, then the record and frame it names). Regions of capacity x 48 bytes.
  for (const size_t capacity : {size_t(100000), size_t(10000000)}) {
    const size_t records = 0, frames = capacity * 32;
    for (const int rounds : {1, 2}) {
      vector<double> t;
      for (int r = 0; r < reps; ++r) {
        const uint8_t* at[64];
        auto t0 = clk::now();
        for (int round = 0; round < rounds; ++round) {
          for (size_t i = 0; i < 32; ++i) {
            at[2 * i] = a + records + (rng() % capacity) * 32;
            at[2 * i + 1] = a + frames + (rng() % capacity) * 16;
            __builtin_prefetch(at[2 * i]);
            __builtin_prefetch(at[2 * i + 1]);
          }
          for (size_t i = 0; i < 64; ++i) s += *at[i];
        }
        t.push_back(chrono::duration<double, micro>(clk::now() - t0).count());
      }
      sort(t.begin(), t.end());
      printf("index-only sample memory, capacity %zu, %d round(s) of 64 random lines: median %.2f us\n", capacity,
             rounds, t[reps / 2]);
    }
  }
  // (4) The memory part of an index-only PER sample: three dependent rounds, as the sum tree
  // descends (sum_tree.hpp): 32 random lines in its level-1 array (capacity / 16 doubles),
  // then 32 in its float32 leaf array (4 bytes a leaf), then the 64 record and frame lines of
  // the drawn slots. (Before float32 leaves: capacity / 8 doubles and 8 bytes a leaf.)
  for (const size_t capacity : {size_t(100000), size_t(10000000)}) {
    const size_t level1 = 0, leaves = capacity, slots = capacity * 8;  // byte offsets in `a`
    vector<double> t;
    for (int r = 0; r < reps; ++r) {
      const uint8_t* at[64];
      auto t0 = clk::now();
      for (const auto& [base, bytes, lines] : {std::tuple<size_t, size_t, int>{level1, capacity / 2, 32},
                                               std::tuple<size_t, size_t, int>{leaves, capacity * 4, 32},
                                               std::tuple<size_t, size_t, int>{slots, capacity * 48, 64}}) {
        for (int i = 0; i < lines; ++i) {
          at[i] = a + base + (rng() % (bytes / 64)) * 64;
          __builtin_prefetch(at[i]);
        }
        for (int i = 0; i < lines; ++i) s += *at[i];
      }
      t.push_back(chrono::duration<double, micro>(clk::now() - t0).count());
    }
    sort(t.begin(), t.end());
    printf("index-only PER sample memory, capacity %zu, three dependent rounds: median %.2f us\n", capacity,
           t[reps / 2]);
  }
  printf("(checksum %llu)\n", (unsigned long long)s);
  return 0;
}
