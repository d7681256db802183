#include "state_priority_index.hpp"

#include <algorithm>
#include <cfloat>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "importance_weights.hpp"

namespace replaycore {

StatePriorityIndex::StatePriorityIndex(TransitionRing& ring, double alpha, double eps,
                                       WeightNormalization normalization)
    : ring_(ring),
      states_(ring.capacity(), KeyIndex::Removal::oldest_first),
      tree_(ring.capacity()),
      sums_(static_cast<size_t>(ring.capacity()), 0.0),
      compensations_(static_cast<size_t>(ring.capacity()), 0.0),
      changes_(static_cast<size_t>(ring.capacity()), 0),
      alpha_(alpha),
      eps_(eps),
      normalization_(normalization) {
  // A leaf is a mean of priorities, so it is at most the largest member's p^alpha.
  const double by_leaf = alpha > 0.0 ? std::pow(SumTree::kMaxLeaf, 1.0 / alpha) : DBL_MAX;
  largest_priority_ = std::min(by_leaf, DBL_MAX / static_cast<double>(ring.capacity()));
}

double StatePriorityIndex::leaf_of(int32_t bucket) const {
  const size_t b = static_cast<size_t>(bucket);
  const double count = static_cast<double>(states_.members_of(bucket).size);
  // Every member's priority is >= eps, so the exact mean is too; the max() keeps rounding
  // from taking a leaf to 0. The min() absorbs rounding above the largest member's leaf.
  const double mean = std::max((sums_[b] + compensations_[b]) / count, eps_);
  return std::min(std::pow(mean, alpha_), SumTree::kMaxLeaf);
}

double StatePriorityIndex::change(int32_t bucket, double removed, double added) {
  const size_t b = static_cast<size_t>(bucket);
  const KeyIndex::Members members = states_.members_of(bucket);
  if (members.size == 1) {
    sums_[b] = ring_.priority(members.data[0]);
    compensations_[b] = 0.0;
    changes_[b] = 0;
  } else if (static_cast<size_t>(++changes_[b]) >= members.size) {
    // Compensated too: a plain sum would round the small members to the ulp of a large one,
    // which stays behind when the large one later leaves.
    sums_[b] = 0.0;
    compensations_[b] = 0.0;
    changes_[b] = 0;
    for (size_t k = 0; k < members.size; ++k) add_compensated(b, ring_.priority(members.data[k]));
  } else {  // the two terms separately: their difference would be rounded before it is added
    add_compensated(b, -removed);
    add_compensated(b, added);
  }
  return leaf_of(bucket);
}

void StatePriorityIndex::add_compensated(size_t bucket, double value) {
  // Neumaier: the compensation collects what the rounded addition lost.
  const double sum = sums_[bucket];
  const double next = sum + value;
  compensations_[bucket] += std::fabs(sum) >= std::fabs(value) ? (sum - next) + value : (value - next) + sum;
  sums_[bucket] = next;
}

void StatePriorityIndex::insert(const NewTransition& t) {
  ring_.priority(t.slot) = max_priority_;
  bool created = false;
  const int32_t bucket = states_.insert(t.slot, t.state_key, &created);
  if (created) {
    sums_[static_cast<size_t>(bucket)] = 0.0;
    compensations_[static_cast<size_t>(bucket)] = 0.0;
    changes_[static_cast<size_t>(bucket)] = 0;
  }
  tree_.set(bucket, change(bucket, 0.0, max_priority_));
}

void StatePriorityIndex::evict(int64_t slot) {
  const double priority = ring_.priority(slot);
  bool removed = false;
  const int32_t bucket = states_.erase(slot, &removed);
  if (removed) {  // the state's last transition left: its leaf leaves with it
    sums_[static_cast<size_t>(bucket)] = 0.0;
    compensations_[static_cast<size_t>(bucket)] = 0.0;
    changes_[static_cast<size_t>(bucket)] = 0;
    tree_.set(bucket, 0.0);
    return;
  }
  tree_.set(bucket, change(bucket, priority, 0.0));
}

void StatePriorityIndex::save(Writer& out) const {
  ring_.save_priorities(out);
  states_.save(out);
  out.vector(sums_);
  out.vector(compensations_);
  out.vector(changes_);
}

void StatePriorityIndex::load(Reader& in) {
  ring_.load_priorities(in);
  states_.load(in);
  auto sums = in.vector<double>();
  auto compensations = in.vector<double>();
  auto changes = in.vector<int32_t>();
  const size_t capacity = static_cast<size_t>(ring_.capacity());
  if (sums.size() != capacity || compensations.size() != capacity || changes.size() != capacity) {
    Reader::fail("state priorities do not match the capacity");
  }
  if (!(max_priority_ > 0.0) || !(max_priority_ <= largest_priority_)) {
    Reader::fail("the largest priority is out of range");
  }
  if (states_.num_slots() != ring_.size()) Reader::fail("the state priorities do not match the ring");
  for (uint64_t index = ring_.oldest_index(); index < ring_.total_added(); ++index) {
    const int64_t slot = ring_.slot_of(index);
    const double priority = ring_.priority(slot);
    if (!(priority >= eps_) || !(priority <= largest_priority_)) Reader::fail("a priority is out of range");
    if (!states_.contains(slot)) Reader::fail("the state priorities do not match the ring");
  }
  sums_ = std::move(sums);
  compensations_ = std::move(compensations);
  changes_ = std::move(changes);
  for (int64_t k = 0; k < states_.num_keys(); ++k) {
    const int32_t bucket = states_.find(states_.key_at(k));
    const double sum = bucket_sum(bucket);
    if (!(sum > 0.0) || !std::isfinite(sum)) Reader::fail("a state's priority sum is out of range");
    tree_.set(bucket, leaf_of(bucket));
  }
}

void StatePriorityIndex::draw(const TransitionRing& ring, Rng& rng, double beta, int64_t count, uint64_t* indices,
                              float* weights) {
  mass_scratch_.resize(static_cast<size_t>(count));
  bucket_scratch_.resize(static_cast<size_t>(count));
  tree_.stratified_masses(count, [&rng] { return rng.uniform(); }, mass_scratch_.data());
  tree_.find_prefix_batch(mass_scratch_.data(), count, bucket_scratch_.data());
  // w = (leaf_s / min_u leaf_u)^-beta.
  const double min_leaf = weight_denominator(tree_, bucket_scratch_.data(), count, normalization_);
  const float exponent = static_cast<float>(-beta);
  for (int64_t i = 0; i < count; ++i) {
    const int32_t bucket = static_cast<int32_t>(bucket_scratch_[static_cast<size_t>(i)]);
    const int64_t slot = states_.draw_slot_in(bucket, rng);
    ring.prefetch_slot(slot);
    indices[i] = ring.index_of_slot(slot);
    weights[i] = importance_weight(tree_.get(bucket), min_leaf, exponent);
  }
}

void StatePriorityIndex::update(int64_t count, const uint64_t* indices, const double* td_errors) {
  // Every priority is checked before anything changes, so a refused update changes nothing.
  for (int64_t i = 0; i < count; ++i) {
    if (!(priority_of(td_errors[i]) <= largest_priority_)) {
      char got[32];
      char limit[32];
      std::snprintf(got, sizeof got, "%.6g", td_errors[i]);
      std::snprintf(limit, sizeof limit, "%.6g", largest_priority_ - eps_);
      throw std::invalid_argument(
          "td_error: expected |td_error| at most " + std::string(limit) +
          " (a state's (mean priority) ** alpha must fit a float32 and its sum a float64), got " + std::string(got) +
          " at position " + std::to_string(i));
    }
  }
  const size_t n = static_cast<size_t>(count);
  leaf_ids_.resize(n);
  leaf_values_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const int64_t slot = ring_.live_slot(indices[i]);
    const double priority = priority_of(td_errors[i]);
    const double previous = ring_.priority(slot);
    ring_.priority(slot) = priority;
    if (priority > max_priority_) max_priority_ = priority;
    const int32_t bucket = states_.bucket_of_slot(slot);
    leaf_ids_[i] = bucket;
    leaf_values_[i] = change(bucket, previous, priority);
  }
  tree_.set_batch(leaf_ids_.data(), leaf_values_.data(), count);
}

}  // namespace replaycore
