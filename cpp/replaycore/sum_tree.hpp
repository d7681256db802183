#pragma once
// Sum tree and min tree over `capacity` non-negative leaf values (PER's p^alpha), 8-ary.
//
// Layout: level 0 holds the leaves; node n of level k + 1 sums the eight nodes 8n .. 8n + 7 of
// level k, up to a top level of one node (the root). Every level is stored as 64-byte lines
// of eight doubles, so a node's children are one cache line: a descent reads one line per
// level, ceil(log8 n) lines (6 at 10^5 leaves, 8 at 10^7) instead of log2 n, and an update
// writes one node per level. The min levels mirror the sum levels above the leaves.
//
// Invariants: every internal node equals the sum (min) of its eight children, recomputed from
// the children on every update, so no floating drift accumulates. Padding and unset leaves
// are 0 in the sums. A zero leaf (unset, or set to 0) counts +inf in the min: it can never be
// drawn, so it does not bound PER's importance weights.
// Memory: ~8.2 bytes per leaf (sums of all levels) + ~1.2 (mins above the leaves).
// set, clear: O(log8 n); total, min, get: O(1); find_prefix: O(log8 n), 8 compares a level.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace replaycore {

class SumTree {
 public:
  static constexpr int kFanout = 8;

  explicit SumTree(int64_t capacity);

  void set(int64_t index, double value);  // value >= 0; 0 takes the leaf out of both draws and min
  // set() of each (indices[i], values[i]) in order (a repeated index keeps its last value),
  // with the paths refreshed level by level together: O(count log8 n).
  void set_batch(const int64_t* indices, const double* values, int64_t count);
  double get(int64_t index) const { return node(sums_, 0, static_cast<size_t>(index)); }
  double total() const { return sums_[level_line_[top_]].value[0]; }
  double min() const { return mins_[min_line(top_)].value[0]; }  // +inf when no leaf is > 0
  // The leaf i whose cumulative range [prefix(i), prefix(i) + value(i)) contains `mass`,
  // 0 <= mass < total(); never returns a zero-valued leaf while total() > 0.
  int64_t find_prefix(double mass) const;
  // find_prefix for each of `count` masses (the same results), descending all of a chunk
  // level by level so that their line reads overlap: O(count log8 n). on_leaf(context, leaf),
  // when given, runs as each leaf is found, so a caller can request the leaf's data while the
  // other descents finish.
  using LeafHook = void (*)(const void* context, int64_t leaf);
  void find_prefix_batch(const double* masses, int64_t count, int64_t* leaves, LeafHook on_leaf = nullptr,
                         const void* context = nullptr) const;
  // Hints the lines set(index) will read and write below the cached top of the tree.
  void prefetch_path(int64_t index) const;
  int64_t capacity() const { return capacity_; }

 private:
  struct alignas(64) Line {
    double value[kFanout];
  };
  // Child of a node's line that holds `mass`, with mass reduced by the children before it;
  // the last child with mass > 0 absorbs rounding at the upper end.
  static int descend(const Line& children, double& mass);
  // Recomputes node `parent` of `level` (>= 1) from its eight children.
  void refresh(int level, size_t parent);
  double node(const std::vector<Line>& lines, int level, size_t n) const {
    return lines[level_line_[static_cast<size_t>(level)] + n / kFanout].value[n % kFanout];
  }
  size_t min_line(int level) const { return level_line_[static_cast<size_t>(level)] - level_line_[1]; }

  int64_t capacity_;
  int top_ = 0;                     // index of the root's level (>= 1)
  std::vector<size_t> level_line_;  // first line of each level in sums_
  std::vector<Line> sums_;          // every level, leaves first
  std::vector<Line> mins_;          // levels 1 .. top_, at level_line_[k] - level_line_[1]
};

}  // namespace replaycore
