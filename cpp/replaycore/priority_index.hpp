#pragma once
// PER's priorities (Schaul et al., 2016): the raw priority p_i = |td_i| + eps of each live
// transition, kept in its ring record, and a sum tree over the leaves p_i^alpha.
// A new transition enters with the largest priority seen so far (1 at first).
// insert and update are O(log n) per transition; a stratified draw of `count` is
// O(count log n).
#include <cmath>
#include <cstdint>
#include <vector>

#include "index_part.hpp"
#include "replay_config.hpp"
#include "rng.hpp"
#include "sum_tree.hpp"
#include "transition_ring.hpp"

namespace replaycore {

class PriorityIndex final : public IndexPart {
 public:
  PriorityIndex(TransitionRing& ring, double alpha, double eps, WeightNormalization normalization)
      : ring_(ring), tree_(ring.capacity()), alpha_(alpha), eps_(eps), normalization_(normalization) {}

  void insert(const NewTransition& t) override;
  // The sum tree keeps the evicted leaf: the next insert gives the same slot to the new
  // transition and sets its leaf before anything reads the tree (one leaf-to-root pass).
  void evict(int64_t) override {}
  // The priorities, as Writer::vector's std::vector<double> of every slot; the tree is a
  // function of its leaves and is rebuilt on load, exactly.
  void save(Writer& out) const override { ring_.save_priorities(out); }
  void load(Reader& in) override;

  // `count` stratified draws, one in each of `count` equal slices of the total mass, with
  // the importance weights w_i = (N P(i))^-beta / max_j (N P(j))^-beta, j over the live
  // transitions or over the drawn rows (importance_weights.hpp).
  void draw(Rng& rng, double beta, int64_t count, uint64_t* indices, float* weights);
  // p_i = |td_i| + eps for live indices (td errors already checked finite). Checks every leaf
  // against SumTree::kMaxLeaf first and throws std::invalid_argument without changing anything.
  void update(int64_t count, const uint64_t* indices, const double* td_errors);

  double priority(int64_t slot) const { return ring_.priority(slot); }
  double max_priority() const { return max_priority_; }
  // The largest priority, which checkpoints keep apart from the leaves; load() checks it.
  void restore_max_priority(double value) { max_priority_ = value; }

 private:
  double priority_of(double td_error) const { return std::fabs(td_error) + eps_; }
  double leaf_of(double priority) const { return std::pow(priority, alpha_); }

  TransitionRing& ring_;
  SumTree tree_;  // p^alpha per slot
  double alpha_;
  double eps_;
  WeightNormalization normalization_;
  double max_priority_ = 1.0;
  double pow_base_ = -1.0;  // cache: pow_value_ == leaf_of(pow_base_); -1 never matches
  double pow_value_ = 0.0;
  std::vector<double> mass_scratch_;
  std::vector<double> leaf_scratch_;
  std::vector<int64_t> slot_scratch_;
};

}  // namespace replaycore
