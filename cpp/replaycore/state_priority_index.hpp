#pragma once
// Prioritized state replay (PSR; thesis section 6.2): a state key is drawn with probability
// P(s) = q_s^alpha / sum_u q_u^alpha, where q_s is the mean of the raw priorities
// p_i = |td_i| + eps of s's live transitions (so q_s = mean |td| + eps), then one of s's live
// transitions uniformly. A new transition enters with the largest priority seen so far (1 at
// first), as in PER, and its state's mean counts it at that value.
//
// The part keeps its own KeyIndex of the live transitions by state key (FIFO eviction, so
// each bucket loses its oldest member first), the double sum of its members' raw priorities
// per bucket id, and a SumTree over bucket ids whose leaf is q_s^alpha. The raw priority of
// each transition is kept in its ring record, as PER's is.
//
// Invariants, after every buffer call:
//  * the present buckets are exactly the distinct state keys of the live transitions; a
//    bucket's leaf is (sum / count)^alpha, and every other leaf is 0 (a bucket id that
//    leaves takes its leaf out of the draw and the min; KeyIndex gives the id to the next
//    new key);
//  * a bucket's sum is kept in double with a compensation term (Neumaier's compensated
//    summation; an update adds the old priority's negation and the new priority as two
//    terms, not their rounded difference), so that changes which cancel (priorities
//    falling from 1e6 to 1e-3) do not leave the rounding of the large values in a small
//    sum; and it is recomputed from its members (in member order, compensated as well) as
//    soon as the incremental changes since the last recomputation reach its member count,
//    so the compensated error, of order count * ulp^2 * (the magnitudes added), cannot
//    build up over a long run. The recomputation costs O(1) amortised per change. A bucket
//    of one member takes its member's priority, exactly. (cpp/tests/test_core.cpp checks
//    every sum against a recomputation from the live transitions to 1e-12 relative, through
//    such swings and many wraps.)
// insert, evict: O(log8 n) (one leaf-to-root pass) + O(1) amortised; update: the same per
// transition; a draw of `count` is O(count log8 n).
//
// Weights correct toward USR's state-uniform distribution: a transition of s is drawn with
// P(s) / n_s, USR draws it with 1 / (|S| n_s), so w = (|S| P(s))^-beta, divided by the largest
// weight any live transition could get (the state with the smallest leaf):
// w = (leaf_s / min_u leaf_u)^-beta; or, with WeightNormalization::batch, by the largest
// weight of the drawn rows (importance_weights.hpp).
#include <cmath>
#include <cstdint>
#include <vector>

#include "index_part.hpp"
#include "key_index.hpp"
#include "replay_config.hpp"
#include "rng.hpp"
#include "samplers.hpp"
#include "sum_tree.hpp"
#include "transition_ring.hpp"

namespace replaycore {

class StatePriorityIndex final : public IndexPart {
 public:
  StatePriorityIndex(TransitionRing& ring, double alpha, double eps, WeightNormalization normalization);

  void insert(const NewTransition& t) override;
  void evict(int64_t slot) override;
  // The raw priorities of every slot, the key index, and the bucket sums, compensations and
  // change counters (exactly as they are); the tree is a function of those and is rebuilt.
  void save(Writer& out) const override;
  void load(Reader& in) override;

  // `count` stratified draws of a state (one in each of `count` equal slices of the tree's
  // total), each followed by a uniform transition of that state, with the weights above.
  void draw(const TransitionRing& ring, Rng& rng, double beta, int64_t count, uint64_t* indices, float* weights);
  // p_i = |td_i| + eps for live indices (td errors already checked finite), in order (a
  // repeated index keeps its last value). Checks every priority first and throws
  // std::invalid_argument without changing anything.
  void update(int64_t count, const uint64_t* indices, const double* td_errors);

  double priority(int64_t slot) const { return ring_.priority(slot); }
  double max_priority() const { return max_priority_; }
  // The largest priority, which checkpoints keep apart from the part; load() checks it.
  void restore_max_priority(double value) { max_priority_ = value; }

  // For tests and the drift check: the state's bucket sum and leaf, by state key.
  const KeyIndex& states() const { return states_; }
  double bucket_sum(int32_t bucket) const {
    return sums_[static_cast<size_t>(bucket)] + compensations_[static_cast<size_t>(bucket)];
  }
  double leaf(int32_t bucket) const { return tree_.get(bucket); }

 private:
  double priority_of(double td_error) const { return std::fabs(td_error) + eps_; }
  // The largest raw priority accepted: its leaf fits a float32 leaf, and a sum of `capacity`
  // of them stays finite in double.
  double largest_priority() const { return largest_priority_; }
  // One incremental change of the bucket's sum: `removed` leaves it and `added` enters it
  // (a member's old and new priority; 0 for none). Recomputes the sum from the members
  // instead when the changes since the last recomputation reach the member count; returns
  // the bucket's new leaf.
  double change(int32_t bucket, double removed, double added);
  void add_compensated(size_t bucket, double value);
  double leaf_of(int32_t bucket) const;

  TransitionRing& ring_;
  KeyIndex states_;                    // slot -> state key, this part's own
  SumTree tree_;                       // q_s^alpha per bucket id
  std::vector<double> sums_;           // per bucket id: sum of its members' raw priorities ...
  std::vector<double> compensations_;  // ... and the rounding error of sums_'s additions
  std::vector<int32_t> changes_;       // per bucket id: incremental changes since the last recomputation
  double alpha_;
  double eps_;
  WeightNormalization normalization_;
  double largest_priority_;
  double max_priority_ = 1.0;
  std::vector<double> mass_scratch_;
  std::vector<int64_t> bucket_scratch_;
  std::vector<int64_t> leaf_ids_;
  std::vector<double> leaf_values_;
};

// PSR: draws from its StatePriorityIndex, and forwards the priority capability to it.
class PrioritizedStateSampler final : public Sampler {
 public:
  PrioritizedStateSampler(const ReplayConfig& config, TransitionRing& ring)
      : index_(ring, config.alpha, config.eps, config.weight_normalization) {
    parts_ = {&index_};
  }
  void draw(const DrawInputs& in, int64_t count, uint64_t* indices, float* weights) override {
    index_.draw(in.ring, in.rng, in.beta, count, indices, weights);
  }
  bool has_priorities() const override { return true; }
  void update_priorities(int64_t count, const uint64_t* indices, const double* td_errors) override {
    index_.update(count, indices, td_errors);
  }
  double priority(int64_t slot) const override { return index_.priority(slot); }
  double max_priority() const override { return index_.max_priority(); }
  void restore_max_priority(double value) override { index_.restore_max_priority(value); }

 private:
  StatePriorityIndex index_;
};

}  // namespace replaycore
