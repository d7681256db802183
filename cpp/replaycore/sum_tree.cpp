#include "sum_tree.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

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

}  // namespace replaycore
