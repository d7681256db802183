#pragma once
// The importance weights of one prioritized draw: w_i = (N P(i))^-beta divided by a maximum.
// With P(i) proportional to a sum-tree leaf, (N P(i))^-beta / max_j (N P(j))^-beta
// = (leaf_i / min_j leaf_j)^-beta, so each normalisation is a choice of the smallest leaf j
// ranges over: the whole tree (memory) or the rows drawn (batch). O(count).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "replay_config.hpp"
#include "sum_tree.hpp"

namespace replaycore {

// The denominator leaf for the rows whose tree ids are `ids[0..count)`.
inline double weight_denominator(const SumTree& tree, const int64_t* ids, int64_t count,
                                 WeightNormalization normalization) {
  if (normalization == WeightNormalization::memory) return tree.min();
  double smallest = std::numeric_limits<double>::infinity();
  for (int64_t i = 0; i < count; ++i) smallest = std::min(smallest, tree.get(ids[i]));
  return smallest;
}

// In float (powf: within an ulp or two of the double formula rounded to float, at half the
// cost); the weights are float32.
inline float importance_weight(double leaf, double denominator, float exponent) {
  return std::pow(static_cast<float>(leaf / denominator), exponent);
}

}  // namespace replaycore
