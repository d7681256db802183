#include "sum_tree.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include "prefetch.hpp"

namespace replaycore {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

SumTree::SumTree(int64_t capacity) : capacity_(capacity), leaves_(1) {
  if (capacity <= 0) throw std::invalid_argument("SumTree: capacity must be positive");
  while (leaves_ < capacity) leaves_ *= 2;
  sum_.assign(static_cast<size_t>(2 * leaves_), 0.0);
  min_.assign(static_cast<size_t>(2 * leaves_), kInf);
}

void SumTree::update_parents(size_t node) {
  for (node /= 2; node >= 1; node /= 2) {
    sum_[node] = sum_[2 * node] + sum_[2 * node + 1];
    min_[node] = std::min(min_[2 * node], min_[2 * node + 1]);
  }
}

void SumTree::set(int64_t index, double value) {
  const size_t node = static_cast<size_t>(leaves_ + index);
  sum_[node] = value;
  min_[node] = value;
  update_parents(node);
}

void SumTree::clear(int64_t index) {
  const size_t node = static_cast<size_t>(leaves_ + index);
  sum_[node] = 0.0;
  min_[node] = kInf;
  update_parents(node);
}

int64_t SumTree::find_prefix(double mass) const {
  size_t node = 1;
  while (node < static_cast<size_t>(leaves_)) {
    const size_t left = 2 * node;
    const double left_sum = sum_[left];
    // Go right only when the mass lies beyond the left subtree and the right subtree has mass;
    // the second condition absorbs rounding at the upper end.
    if (mass >= left_sum && sum_[left + 1] > 0.0) {
      mass -= left_sum;
      node = left + 1;
    } else {
      node = left;
    }
  }
  return static_cast<int64_t>(node) - leaves_;
}

void SumTree::find_prefix_batch(const double* masses, int64_t count, int64_t* leaves) const {
  constexpr int64_t kChunk = 32;
  size_t node[kChunk];
  double mass[kChunk];
  const size_t first_leaf = static_cast<size_t>(leaves_);
  for (int64_t start = 0; start < count; start += kChunk) {
    const int64_t n = std::min(count - start, kChunk);
    for (int64_t i = 0; i < n; ++i) {
      node[i] = 1;
      mass[i] = masses[start + i];
    }
    // The tree is complete, so every descent of a chunk is at the same depth.
    while (node[0] < first_leaf) {
      for (int64_t i = 0; i < n; ++i) {
        const size_t left = 2 * node[i];
        const double left_sum = sum_[left];
        if (mass[i] >= left_sum && sum_[left + 1] > 0.0) {  // exactly find_prefix's step
          mass[i] -= left_sum;
          node[i] = left + 1;
        } else {
          node[i] = left;
        }
        if (node[i] < first_leaf) prefetch(&sum_[2 * node[i]]);
      }
    }
    for (int64_t i = 0; i < n; ++i) leaves[start + i] = static_cast<int64_t>(node[i]) - leaves_;
  }
}

void SumTree::prefetch_path(int64_t index) const {
  // The top 1,024 nodes of both trees (16 KiB) stay cached; request the levels below.
  for (size_t node = static_cast<size_t>(leaves_ + index); node >= 1024; node /= 2) {
    prefetch(&sum_[node]);
    prefetch(&min_[node]);
  }
}

}  // namespace replaycore
