#pragma once
// TER's reverse transition graph over state keys (Hong et al., 2021).
// Each live transition (s, a, s') is one slot on the edge s' <- s, held at node s'.
// Two KeyIndex levels: `edges_` groups transition slots by edge key hash(s', s); `nodes_`
// groups edge buckets by their node key s'. A node exists while it has an incoming edge,
// an edge while it holds a live transition.
// Invariant: nodes, edges and slots are exactly those of the transitions inserted and not
// yet erased (eager removal on eviction). insert/erase are O(1) expected.
#include <cstdint>
#include <vector>

#include "key_index.hpp"
#include "rng.hpp"

namespace replaycore {

class ReverseGraph {
 public:
  explicit ReverseGraph(int64_t capacity);

  void insert(int64_t slot, uint64_t state_key, uint64_t next_key);
  void erase(int64_t slot);

  int64_t num_nodes() const { return nodes_.num_keys(); }
  int64_t num_edges() const { return edges_.num_keys(); }
  uint64_t node_key_at(int64_t dense_position) const { return nodes_.key_at(dense_position); }
  bool has_node(uint64_t key) const { return nodes_.find(key) != KeyIndex::kAbsent; }
  void prefetch_node(uint64_t key) const { nodes_.prefetch_key(key); }  // hints expand(key)
  // Number of distinct predecessor nodes of `key` (0 when the node does not exist).
  int64_t in_degree(uint64_t key) const;

  struct Predecessor {
    uint64_t key;  // the predecessor state s
    int64_t slot;  // one uniformly drawn transition s -> s'
  };
  // Up to `max_predecessors` distinct predecessor nodes of `key`, drawn uniformly without
  // replacement, each with one uniformly drawn transition on its edge. Appends to `out`.
  void expand(uint64_t key, int max_predecessors, Rng& rng, std::vector<Predecessor>& out) const;
  // expand() of each of `count` distinct keys, appending in key order. With one predecessor
  // per node (TER's default) the walks advance together, step by step, so the dependent
  // cache misses of one expansion (node entry, edge list, edge, slot, state key) overlap
  // those of the others; the draws then come in another order than count expand() calls.
  void expand_batch(const uint64_t* keys, int64_t count, int max_predecessors, Rng& rng,
                    std::vector<Predecessor>& out) const;

  uint64_t state_key_of_slot(int64_t slot) const { return state_key_of_slot_[static_cast<size_t>(slot)]; }

  void save(Writer& out) const;
  void load(Reader& in);

 private:
  KeyIndex edges_;  // slot -> edge bucket, key = hash(s', s)
  KeyIndex nodes_;  // edge bucket id -> node bucket, key = s'
  std::vector<uint64_t> state_key_of_slot_;
};

}  // namespace replaycore
