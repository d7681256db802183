#pragma once
// Sum tree and min tree over `capacity` non-negative leaf values (PER's p^alpha).
// Layout: implicit binary trees of 2 * leaves nodes, leaves = next power of two >= capacity,
// node i has children 2i and 2i+1, leaves start at index `leaves`. Siblings are stored
// together, sums and mins side by side (32 aligned bytes, one cache line): a descent reads and
// an update writes one line per level. Unset leaves count 0 in the sum and +inf in the min. Invariant: every internal node equals the sum (min) of its
// children, recomputed from the children on every update, so no floating drift accumulates.
// set, total, min: O(log n) / O(1) / O(1); find_prefix: O(log n).
#include <cstddef>
#include <cstdint>
#include <vector>

namespace replaycore {

class SumTree {
 public:
  explicit SumTree(int64_t capacity);

  void set(int64_t index, double value);  // value >= 0
  void clear(int64_t index);              // leaf leaves both trees (0 in sum, +inf in min)
  double get(int64_t index) const {
    const size_t node = static_cast<size_t>(leaves_ + index);
    return pairs_[node / 2].sum[node % 2];
  }
  double total() const { return pairs_[0].sum[1]; }
  double min() const { return pairs_[0].min[1]; }  // +inf when no leaf is set
  // The leaf i whose cumulative range [prefix(i), prefix(i) + value(i)) contains `mass`,
  // 0 <= mass < total(); never returns a zero-valued leaf while total() > 0.
  int64_t find_prefix(double mass) const;
  // find_prefix for each of `count` masses (the same results), descending all of a chunk
  // level by level so that their node reads overlap: O(count log n).
  void find_prefix_batch(const double* masses, int64_t count, int64_t* leaves) const;
  // Hints the nodes set(index) will write (the lower levels of its leaf-to-root path).
  void prefetch_path(int64_t index) const;
  int64_t capacity() const { return capacity_; }

 private:
  void update_parents(size_t node);
  int64_t capacity_;
  int64_t leaves_;
  struct alignas(32) Siblings {
    double sum[2];
    double min[2];
  };
  std::vector<Siblings> pairs_;  // pairs_[p]: nodes 2p, 2p + 1
};

}  // namespace replaycore
