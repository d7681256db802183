// Memory floor for sampling: (1) streaming read bandwidth; (2) the best random gather of
// 2 x 32 frames of 400 bytes from a 40 MB ring (all 64 frames prefetched, then copied);
// (3) the random line reads of an index-only sample at capacity 1e5 and 1e7 (inline records,
// and the frame layout before them), (4) those of an index-only PER sample, and (5) the cost
// of random lines as their region grows.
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
  // Dependent rounds of random lines, as a sample's index lookups make them. A round requests
  // every line it reads, then reads them; each region contributes `lines` random lines of its
  // `bytes` at byte offset `base` in `a`. The offsets are drawn before the clock starts, and
  // each round's addresses add a value read in the round before (0 at run time, since `a` is
  // all ones, but unknown until those lines arrive), so a round cannot start early.
  struct Region {
    size_t base, bytes;
    int lines;
  };
  using Round = vector<Region>;
  auto rounds_time = [&](const vector<Round>& rounds) {
    vector<double> t;
    vector<size_t> offsets;
    for (int r = 0; r < reps; ++r) {
      offsets.clear();
      for (const Round& round : rounds)
        for (const Region& region : round)
          for (int i = 0; i < region.lines; ++i) offsets.push_back(region.base + (rng() % (region.bytes / 64)) * 64);
      const uint8_t* at[128];
      size_t next = 0;
      uint64_t carried = 0;
      auto t0 = clk::now();
      for (const Round& round : rounds) {
        int k = 0;
        for (const Region& region : round) {
          for (int i = 0; i < region.lines; ++i, ++k) {
            at[k] = a + offsets[next++] + carried;
            __builtin_prefetch(at[k]);
          }
        }
        uint64_t sum = 0;
        for (int i = 0; i < k; ++i) sum += *at[i];
        carried = sum - static_cast<uint64_t>(k);
        s += sum;
      }
      t.push_back(chrono::duration<double, micro>(clk::now() - t0).count());
    }
    sort(t.begin(), t.end());
    return t[reps / 2];
  };
  // (3) The memory part of an index-only sample (16-byte observations) at capacity 1e5 and
  // 1e7. The ring keeps observations of at most 16 bytes inline: a transition is one random
  // 64-byte record line (capacity x 64 bytes). UER: one round of those 32 lines. USR: two
  // dependent rounds (32 bucket members, 4 bytes a slot, then the records they name), and its
  // 64 lines as one round, which no implementation beats (it ignores that the members name the
  // records). For comparison, the frame layout before it: 32 records (32 B) and 32 frames
  // (16 B) in separate regions, 64 lines a sample.
  for (const size_t capacity : {size_t(100000), size_t(10000000)}) {
    const Round records = {{0, capacity * 64, 32}};
    const Region members = {capacity * 64, capacity * 4, 32};
    const Round framed = {{0, capacity * 32, 32}, {capacity * 32, capacity * 16, 32}};
    printf("index-only sample memory, capacity %zu: UER's round of 32 lines %.2f us, USR's two rounds %.2f us, "
           "USR's lines in one round %.2f us; frame layout: UER %.2f us, USR %.2f us (medians)\n",
           capacity, rounds_time({records}), rounds_time({{members}, records}),
           rounds_time({{members, records[0]}}), rounds_time({framed}), rounds_time({{members}, framed}));
  }
  // (4) The memory part of an index-only PER sample: three dependent rounds, as the sum tree
  // descends (sum_tree.hpp): 32 random lines in its level-1 array (capacity / 16 doubles),
  // then 32 in its float32 leaf array (4 bytes a leaf), then the 32 record lines of the drawn
  // slots. At 1e7 also the frame layout's last round (64 record and frame lines), and the
  // rounds without the level-1 one (what no layout reaches).
  for (const size_t capacity : {size_t(100000), size_t(10000000)}) {
    const Round level1 = {{0, capacity / 2, 32}}, leaves = {{capacity, capacity * 4, 32}};
    const Round records = {{capacity * 8, capacity * 64, 32}};
    printf("index-only PER sample memory, capacity %zu, three dependent rounds: median %.2f us\n", capacity,
           rounds_time({level1, leaves, records}));
    if (capacity < 10000000) continue;
    printf("  with the frame layout's records and frames: median %.2f us\n",
           rounds_time({level1, leaves, {{capacity * 8, capacity * 48, 64}}}));
    printf("  without the level-1 round: median %.2f us\n", rounds_time({leaves, records}));
  }
  // (5) One round of 64 random lines as its region grows: where the cache ends for a random
  // access pattern on this machine.
  for (const size_t mb : {2, 8, 32, 128, 512}) {
    printf("64 random lines in a %zu MB region: median %.2f us\n", mb, rounds_time({{{0, mb << 20, 64}}}));
  }
  printf("(checksum %llu)\n", (unsigned long long)s);
  return 0;
}
