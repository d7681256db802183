#include "sum_tree.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include "huge_pages.hpp"
#include "prefetch.hpp"

namespace replaycore {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr size_t kFan = static_cast<size_t>(SumTree::kFanout);
static_assert(kFan == 8, "sum8 and min8 reduce one line of eight children");

// Pairwise reductions of a line's eight values: trees of depth 3 rather than chains of 7.
inline double sum8(const double* v) { return ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7])); }
inline double min8(const double* v) {
  return std::min(std::min(std::min(v[0], v[1]), std::min(v[2], v[3])),
                  std::min(std::min(v[4], v[5]), std::min(v[6], v[7])));
}
}  // namespace

SumTree::SumTree(int64_t capacity) : capacity_(capacity) {
  if (capacity <= 0) throw std::invalid_argument("SumTree: capacity must be positive");
  // Level k has `nodes` nodes in ceil(nodes / 8) lines; those lines are the nodes of level k + 1.
  level_line_.assign(1, 0);
  size_t nodes = static_cast<size_t>(capacity);
  for (int level = 0;; ++level) {
    const size_t lines = (nodes + kFan - 1) / kFan;
    level_line_.push_back(level_line_.back() + lines);
    if (level >= 1 && nodes == 1) {
      top_ = level;
      break;
    }
    nodes = lines;
  }
  Line zeros;
  Line infinities;
  std::fill(zeros.value, zeros.value + kFan, 0.0);
  std::fill(infinities.value, infinities.value + kFan, kInf);
  assign_huge(sums_, level_line_.back(), zeros);
  assign_huge(mins_, level_line_.back() - level_line_[1], infinities);
}

inline void SumTree::refresh(int level, size_t parent) {
  // parent's children are line `parent` of level - 1.
  const double* children = sums_[level_line_[static_cast<size_t>(level) - 1] + parent].value;
  double low;
  if (level == 1) {
    double positive[kFan];  // zero leaves count +inf in the min
    for (size_t c = 0; c < kFan; ++c) positive[c] = children[c] > 0.0 ? children[c] : kInf;
    low = min8(positive);
  } else {
    low = min8(mins_[min_line(level - 1) + parent].value);
  }
  sums_[level_line_[static_cast<size_t>(level)] + parent / kFan].value[parent % kFan] = sum8(children);
  mins_[min_line(level) + parent / kFan].value[parent % kFan] = low;
}

void SumTree::set(int64_t index, double value) {
  size_t n = static_cast<size_t>(index);
  sums_[n / kFan].value[n % kFan] = value;
  for (int level = 1; level <= top_; ++level) {
    n /= kFan;
    refresh(level, n);
  }
}

void SumTree::set_batch(const int64_t* indices, const double* values, int64_t count) {
  constexpr int64_t kChunk = 32;
  size_t n[kChunk];
  for (int64_t start = 0; start < count; start += kChunk) {
    const int64_t k = std::min(count - start, kChunk);
    for (int64_t i = 0; i < k; ++i) {
      n[i] = static_cast<size_t>(indices[start + i]);
      sums_[n[i] / kFan].value[n[i] % kFan] = values[start + i];
    }
    // Level by level: the refreshes of one level read only the finished level below, so
    // they are independent and overlap. A node shared by several paths is recomputed once
    // per path, each time from the same children, to the same value.
    for (int level = 1; level <= top_; ++level) {
      for (int64_t i = 0; i < k; ++i) {
        n[i] /= kFan;
        refresh(level, n[i]);
      }
    }
  }
}

int SumTree::descend(const Line& children, double& mass) {
  // The chosen child is the number of children whose prefix sum is <= mass (prefix sums never
  // decrease, so they are exactly the children before it): eight independent compares, no
  // data-dependent branch. A zero child has the prefix of the child before it and so is
  // never chosen. When mass reaches past the line (rounding, rare), the last positive child
  // is taken, and the cascade continues below it.
  double prefix[kFanout + 1];
  prefix[0] = 0.0;
  int below = 0;
  for (int c = 0; c < kFanout; ++c) {
    prefix[c + 1] = prefix[c] + children.value[c];
    below += prefix[c + 1] <= mass ? 1 : 0;
  }
  if (below == kFanout) {
    below = kFanout - 1;
    while (below > 0 && !(children.value[below] > 0.0)) --below;
  }
  mass -= prefix[below];
  return below;
}

int64_t SumTree::find_prefix(double mass) const {
  size_t n = 0;  // the root, node 0 of the top level
  for (int level = top_; level >= 1; --level) {
    const Line& children = sums_[level_line_[static_cast<size_t>(level) - 1] + n];
    n = n * kFan + static_cast<size_t>(descend(children, mass));
  }
  return static_cast<int64_t>(n);
}

void SumTree::find_prefix_batch(const double* masses, int64_t count, int64_t* leaves, LeafHook on_leaf,
                                const void* context) const {
  constexpr int64_t kChunk = 32;
  size_t n[kChunk];
  double mass[kChunk];
  for (int64_t start = 0; start < count; start += kChunk) {
    const int64_t k = std::min(count - start, kChunk);
    for (int64_t i = 0; i < k; ++i) {
      n[i] = 0;
      mass[i] = masses[start + i];
    }
    for (int level = top_; level >= 1; --level) {
      const Line* children = sums_.data() + level_line_[static_cast<size_t>(level) - 1];
      const Line* below = level >= 2 ? sums_.data() + level_line_[static_cast<size_t>(level) - 2] : nullptr;
      for (int64_t i = 0; i < k; ++i) {  // exactly find_prefix's step, for every descent
        n[i] = n[i] * kFan + static_cast<size_t>(descend(children[n[i]], mass[i]));
        if (below) {
          prefetch(below + n[i]);
        } else if (on_leaf) {
          on_leaf(context, static_cast<int64_t>(n[i]));
        }
      }
    }
    for (int64_t i = 0; i < k; ++i) leaves[start + i] = static_cast<int64_t>(n[i]);
  }
}

void SumTree::prefetch_path(int64_t index) const {
  // Levels of at most 64 lines (4 KiB) stay cached; request the lines below them.
  size_t n = static_cast<size_t>(index);
  for (int level = 0; level < top_; ++level) {
    const size_t lines = level_line_[static_cast<size_t>(level) + 1] - level_line_[static_cast<size_t>(level)];
    if (lines <= 64) break;
    const size_t line = n / kFan;
    prefetch_for_write(&sums_[level_line_[static_cast<size_t>(level)] + line]);
    if (level >= 1) prefetch_for_write(&mins_[min_line(level) + line]);
    n = line;
  }
}

}  // namespace replaycore
