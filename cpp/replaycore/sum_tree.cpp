#include "sum_tree.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include "huge_pages.hpp"
#include "prefetch.hpp"

namespace replaycore {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

SumTree::SumTree(int64_t capacity) : capacity_(capacity), leaves_(1) {
  if (capacity <= 0) throw std::invalid_argument("SumTree: capacity must be positive");
  while (leaves_ < capacity) leaves_ *= 2;
  // Pair p holds nodes 2p and 2p + 1; pair 0 holds the root (node 1) on side 1.
  Siblings empty;
  empty.sum[0] = empty.sum[1] = 0.0;
  empty.min[0] = empty.min[1] = kInf;
  assign_huge(pairs_, static_cast<size_t>(leaves_), empty);
}

void SumTree::update_parents(size_t node) {
  for (size_t parent = node / 2; parent >= 1; parent /= 2) {
    const Siblings& children = pairs_[parent];
    Siblings& up = pairs_[parent / 2];
    up.sum[parent % 2] = children.sum[0] + children.sum[1];
    up.min[parent % 2] = std::min(children.min[0], children.min[1]);
  }
}

void SumTree::set(int64_t index, double value) {
  const size_t node = static_cast<size_t>(leaves_ + index);
  pairs_[node / 2].sum[node % 2] = value;
  pairs_[node / 2].min[node % 2] = value;
  update_parents(node);
}

void SumTree::clear(int64_t index) {
  const size_t node = static_cast<size_t>(leaves_ + index);
  pairs_[node / 2].sum[node % 2] = 0.0;
  pairs_[node / 2].min[node % 2] = kInf;
  update_parents(node);
}

int64_t SumTree::find_prefix(double mass) const {
  size_t node = 1;
  while (node < static_cast<size_t>(leaves_)) {
    const Siblings& children = pairs_[node];  // nodes 2 node and 2 node + 1
    const double left_sum = children.sum[0];
    // Go right only when the mass lies beyond the left subtree and the right subtree has mass;
    // the second condition absorbs rounding at the upper end.
    if (mass >= left_sum && children.sum[1] > 0.0) {
      mass -= left_sum;
      node = 2 * node + 1;
    } else {
      node = 2 * node;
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
        const Siblings& children = pairs_[node[i]];
        const double left_sum = children.sum[0];
        if (mass[i] >= left_sum && children.sum[1] > 0.0) {  // exactly find_prefix's step
          mass[i] -= left_sum;
          node[i] = 2 * node[i] + 1;
        } else {
          node[i] = 2 * node[i];
        }
        if (node[i] < first_leaf) prefetch(&pairs_[node[i]]);
      }
    }
    for (int64_t i = 0; i < n; ++i) leaves[start + i] = static_cast<int64_t>(node[i]) - leaves_;
  }
}

void SumTree::prefetch_path(int64_t index) const {
  // The top 512 pairs (16 KiB) stay cached; request the levels below.
  for (size_t node = static_cast<size_t>(leaves_ + index); node >= 1024; node /= 2) prefetch(&pairs_[node / 2]);
}

}  // namespace replaycore
