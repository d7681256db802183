#include "priority_index.hpp"

#include <cstdio>
#include <stdexcept>
#include <string>

#include "importance_weights.hpp"

namespace replaycore {

void PriorityIndex::insert(const NewTransition& t) {
  ring_.priority(t.slot) = max_priority_;
  if (max_priority_ != pow_base_) {  // max_priority_^alpha, recomputed only when it changes
    pow_base_ = max_priority_;
    pow_value_ = leaf_of(max_priority_);
  }
  tree_.set(t.slot, pow_value_);
}

void PriorityIndex::load(Reader& in) {
  ring_.load_priorities(in);
  if (!(max_priority_ > 0.0) || !(leaf_of(max_priority_) <= SumTree::kMaxLeaf)) {
    Reader::fail("the largest priority is out of range");
  }
  for (uint64_t index = ring_.oldest_index(); index < ring_.total_added(); ++index) {
    const int64_t slot = ring_.slot_of(index);
    const double priority = ring_.priority(slot);
    const double leaf = leaf_of(priority);
    if (!(priority > 0.0) || !(leaf <= SumTree::kMaxLeaf)) Reader::fail("a priority is out of range");
    tree_.set(slot, leaf);
  }
}

void PriorityIndex::draw(Rng& rng, double beta, int64_t count, uint64_t* indices, float* weights) {
  mass_scratch_.resize(static_cast<size_t>(count));
  slot_scratch_.resize(static_cast<size_t>(count));
  tree_.stratified_masses(count, [&rng] { return rng.uniform(); }, mass_scratch_.data());
  // Each found leaf's transition is requested at once, so the gather's misses overlap the
  // rest of the descents.
  tree_.find_prefix_batch(mass_scratch_.data(), count, slot_scratch_.data(), TransitionRing::prefetch_hook, &ring_);
  // w_i = (p_i^alpha / min_j p_j^alpha)^-beta.
  const double min_leaf = weight_denominator(tree_, slot_scratch_.data(), count, normalization_);
  const float exponent = static_cast<float>(-beta);
  for (int64_t i = 0; i < count; ++i) {
    const int64_t slot = slot_scratch_[static_cast<size_t>(i)];
    indices[i] = ring_.index_of_slot(slot);
    weights[i] = importance_weight(tree_.get(slot), min_leaf, exponent);
  }
}

void PriorityIndex::update(int64_t count, const uint64_t* indices, const double* td_errors) {
  const size_t n = static_cast<size_t>(count);
  slot_scratch_.resize(n);
  leaf_scratch_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    slot_scratch_[i] = ring_.live_slot(indices[i]);
    tree_.prefetch_path(slot_scratch_[i]);
  }
  // Every leaf is checked before anything changes, so a refused update changes nothing.
  for (size_t i = 0; i < n; ++i) {
    leaf_scratch_[i] = leaf_of(priority_of(td_errors[i]));
    if (!(leaf_scratch_[i] <= SumTree::kMaxLeaf)) {
      char got[32];
      std::snprintf(got, sizeof got, "%.6g", td_errors[i]);
      throw std::invalid_argument(
          "td_error: (|td_error| + eps) ** alpha must be at most 3.4e38 (float32's largest), "
          "got td_error " +
          std::string(got) + " at position " + std::to_string(i));
    }
  }
  for (size_t i = 0; i < n; ++i) {
    const double priority = priority_of(td_errors[i]);
    ring_.priority(slot_scratch_[i]) = priority;
    if (priority > max_priority_) max_priority_ = priority;
  }
  tree_.set_batch(slot_scratch_.data(), leaf_scratch_.data(), count);
}

}  // namespace replaycore
