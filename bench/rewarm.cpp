// What a large buffer re-warms after other work (docs/performance.md, *Capacity 10^7*), without
// the library: a "sample" is 32 random lines of a region, all requested, then read, each sample's
// addresses depending on the one before (as an index-only UER sample at capacity 10^7 reads 32
// random record lines of 640 MB). Each condition: 4,000 samples (steady state), then the work
// under test, then 4,000 timed samples; printed as the mean us per sample of each 500, the
// median of 3 trials.
//
//   g++ -O2 -std=c++17 bench/rewarm.cpp -o /tmp/rewarm && /tmp/rewarm
//
// What it separates: the data lines a warm-up can bring back are at most the ones it reads
// (4,000 x 32 lines, 8 MB), a percent of a 640 MB region, so a warm-up that scales with the
// region's size is not its data. Guest page tables of a huge-page region are one entry per
// 2 MB (40 lines for 640 MB); the 4 KiB-page rows show what the guest's own translations cost.
#include <sys/mman.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;
constexpr size_t kMB = size_t{1} << 20;
constexpr int kLines = 32, kWindows = 8, kWindowSamples = 500, kTrials = 3;

std::mt19937_64 rng(7);
uint64_t carried = 0;  // a value read by the previous sample (0 at run time; unknown until read)

struct Region {
  uint8_t* data;
  size_t bytes;
};

Region make_region(size_t bytes, bool huge_pages) {
  auto* data = static_cast<uint8_t*>(std::aligned_alloc(2 * kMB, bytes));
  if (data == nullptr) std::abort();
  madvise(data, bytes, huge_pages ? MADV_HUGEPAGE : MADV_NOHUGEPAGE);
  std::memset(data, 0, bytes);
  return {data, bytes};
}

void sample(const Region& r) {
  size_t offset[kLines];
  for (size_t& o : offset) o = (rng() % (r.bytes / 64)) * 64 + carried;
  for (size_t o : offset) __builtin_prefetch(r.data + o);
  uint64_t sum = 0;
  for (size_t o : offset) sum += r.data[o];
  carried = sum;
}

double mean_us(const Region& r, int samples) {
  const auto t0 = Clock::now();
  for (int i = 0; i < samples; ++i) sample(r);
  return std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / samples;
}

uint64_t stream(const Region& r, size_t bytes) {
  const auto* words = reinterpret_cast<const uint64_t*>(r.data);
  uint64_t sum = 0;
  for (size_t i = 0; i < bytes / 8; i += 8) sum += words[i];  // one word a line
  return sum;
}

uint64_t idle_ms(double ms) {  // busy on registers only: no memory traffic of this process
  const auto t0 = Clock::now();
  uint64_t x = 1;
  while (std::chrono::duration<double, std::milli>(Clock::now() - t0).count() < ms) x = x * 6364136223846793005ULL + 1;
  return x;
}

void condition(const char* name, const Region& target, const std::function<void()>& between) {
  std::vector<double> before;
  std::vector<std::vector<double>> windows(kWindows);
  for (int trial = 0; trial < kTrials; ++trial) {
    mean_us(target, 4000 - kWindowSamples);
    before.push_back(mean_us(target, kWindowSamples));
    between();
    for (auto& w : windows) w.push_back(mean_us(target, kWindowSamples));
  }
  std::sort(before.begin(), before.end());
  std::printf("%-48s %6.2f |", name, before[kTrials / 2]);
  for (auto& w : windows) {
    std::sort(w.begin(), w.end());
    std::printf(" %5.2f", w[kTrials / 2]);
  }
  std::printf("\n");
  std::fflush(stdout);
}

}  // namespace

int main() {
  uint64_t sink = 0;
  const Region other = make_region(1024 * kMB, true), small = make_region(6 * kMB + 400 * 1024, true);
  std::printf("us per sample of 32 random lines (median of %d trials): the mean of the last 500 of 4,000\n", kTrials);
  std::printf("samples before the work named | the means of each 500 samples after it\n\n");
  {
    const Region target = make_region(640 * kMB, true);
    condition("640 MB, huge pages; nothing between", target, [] {});
    condition("  after 2,000 samples of another 1 GB region", target, [&] { for (int i = 0; i < 2000; ++i) sample(other); });
    condition("  after 2,000 samples of a 6.4 MB region", target, [&] { for (int i = 0; i < 2000; ++i) sample(small); });
    condition("  after streaming 64 MB", target, [&] { sink += stream(other, 64 * kMB); });
    condition("  after streaming 1 GB", target, [&] { sink += stream(other, 1024 * kMB); });
    for (double ms : {10.0, 100.0, 1000.0}) {
      char name[64];
      std::snprintf(name, sizeof name, "  after %.0f ms idle", ms);
      condition(name, target, [&] { sink += idle_ms(ms); });
    }
    std::free(target.data);
  }
  for (size_t mb : {size_t{64}, size_t{256}, size_t{2048}}) {
    const Region target = make_region(mb * kMB, true);
    char name[64];
    std::snprintf(name, sizeof name, "%zu MB, huge pages; streaming 1 GB between", mb);
    condition(name, target, [&] { sink += stream(other, 1024 * kMB); });
    std::free(target.data);
  }
  {
    const Region target = make_region(640 * kMB, false);
    condition("640 MB, 4 KiB pages; nothing between", target, [] {});
    condition("  after streaming 1 GB", target, [&] { sink += stream(other, 1024 * kMB); });
  }
  std::printf("\n(checksum %llu)\n", static_cast<unsigned long long>(sink + carried));
  return 0;
}
