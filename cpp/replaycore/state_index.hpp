#pragma once
// The state index: live transitions grouped by state key and by (state key, action). Kept by
// every buffer that has a state encoder; USR and USAR draw from it, and it gives the state and
// state-action replay counts of every sampler.
// Eviction is FIFO, so slots leave every bucket oldest first (KeyIndex::Removal::oldest_first).
// insert and evict are O(1) expected.
#include <cstdint>

#include "hashing.hpp"
#include "index_part.hpp"
#include "key_index.hpp"
#include "transition_ring.hpp"

namespace replaycore {

class StateIndex final : public IndexPart {
 public:
  explicit StateIndex(TransitionRing& ring)
      : ring_(ring),
        states_(ring.capacity(), KeyIndex::Removal::oldest_first),
        state_actions_(ring.capacity(), KeyIndex::Removal::oldest_first) {}

  static uint64_t state_action_key(uint64_t state_key, uint64_t action_key) {
    return hash_combine(state_key, action_key);
  }

  void insert(const NewTransition& t) override {
    states_.insert(t.slot, t.state_key);
    state_actions_.insert(t.slot, state_action_key(t.state_key, ring_.action_key(t.slot)));
  }
  void evict(int64_t slot) override {
    const int64_t replays = ring_.replays(slot);  // the key buckets keep what it was replayed
    states_.credit_replays(slot, replays);
    state_actions_.credit_replays(slot, replays);
    states_.erase(slot);
    state_actions_.erase(slot);
  }
  void save(Writer& out) const override {
    states_.save(out);
    state_actions_.save(out);
  }
  void load(Reader& in) override {
    states_.load(in);
    state_actions_.load(in);
  }

  const KeyIndex& states() const { return states_; }
  const KeyIndex& state_actions() const { return state_actions_; }

 private:
  TransitionRing& ring_;
  KeyIndex states_;         // slot -> state key
  KeyIndex state_actions_;  // slot -> hash(state key, action)
};

}  // namespace replaycore
