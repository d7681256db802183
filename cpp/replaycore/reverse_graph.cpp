#include "reverse_graph.hpp"

#include <algorithm>
#include <utility>

#include "hashing.hpp"
#include "prefetch.hpp"

namespace replaycore {

namespace {
uint64_t edge_key(uint64_t next_key, uint64_t state_key) { return hash_combine(next_key, state_key); }
}  // namespace

ReverseGraph::ReverseGraph(int64_t capacity)
    : edges_(capacity, KeyIndex::Removal::oldest_first),  // transitions leave in FIFO order
      nodes_(capacity),                                   // edges empty in any order
      state_key_of_slot_(static_cast<size_t>(capacity), 0) {}

void ReverseGraph::insert(int64_t slot, uint64_t state_key, uint64_t next_key) {
  bool new_edge = false;
  const int32_t edge = edges_.insert(slot, edge_key(next_key, state_key), &new_edge);
  if (new_edge) nodes_.insert(edge, next_key);
  state_key_of_slot_[static_cast<size_t>(slot)] = state_key;
}

void ReverseGraph::erase(int64_t slot) {
  bool edge_gone = false;
  const int32_t edge = edges_.erase(slot, &edge_gone);
  if (edge_gone) nodes_.erase(edge);
}

int64_t ReverseGraph::in_degree(uint64_t key) const {
  const int32_t node = nodes_.find(key);
  return node == KeyIndex::kAbsent ? 0 : static_cast<int64_t>(nodes_.members_of(node).size);
}

void ReverseGraph::expand(uint64_t key, int max_predecessors, Rng& rng, std::vector<Predecessor>& out) const {
  const int32_t node = nodes_.find(key);
  if (node == KeyIndex::kAbsent) return;
  const KeyIndex::Members incoming = nodes_.members_of(node);  // edge bucket ids
  const size_t degree = incoming.size;
  const size_t take = std::min(degree, static_cast<size_t>(max_predecessors));
  auto emit = [&](int32_t edge) {
    const int64_t slot = edges_.draw_slot_in(edge, rng);
    out.push_back({state_key_of_slot(slot), slot});
  };
  if (take == 1) {
    emit(incoming.data[rng.below(degree)]);
    return;
  }
  // Partial Fisher-Yates over a copy: `take` distinct edges, uniformly.
  std::vector<int32_t> pool(incoming.data, incoming.data + degree);
  for (size_t i = 0; i < take; ++i) {
    const size_t j = i + static_cast<size_t>(rng.below(degree - i));
    std::swap(pool[i], pool[j]);
    emit(pool[i]);
  }
}

void ReverseGraph::expand_batch(const uint64_t* keys, int64_t count, int max_predecessors, Rng& rng,
                                std::vector<Predecessor>& out) const {
  constexpr int64_t kMaxBatch = 32;
  if (max_predecessors != 1 || count > kMaxBatch) {
    for (int64_t i = 0; i < count; ++i) expand(keys[i], max_predecessors, rng, out);
    return;
  }
  int32_t node[kMaxBatch];
  int32_t edge[kMaxBatch];
  int64_t slot[kMaxBatch];
  const int32_t* picked[kMaxBatch];
  for (int64_t i = 0; i < count; ++i) nodes_.prefetch_key(keys[i]);
  for (int64_t i = 0; i < count; ++i) {
    node[i] = nodes_.find(keys[i]);
    if (node[i] != KeyIndex::kAbsent) nodes_.prefetch_bucket(node[i]);
  }
  for (int64_t i = 0; i < count; ++i) {  // a uniform incoming edge of each node
    if (node[i] != KeyIndex::kAbsent) picked[i] = nodes_.pick_member(node[i], rng);
  }
  for (int64_t i = 0; i < count; ++i) {
    if (node[i] == KeyIndex::kAbsent) continue;
    edge[i] = *picked[i];
    edges_.prefetch_bucket(edge[i]);
  }
  for (int64_t i = 0; i < count; ++i) {  // a uniform transition on that edge
    if (node[i] != KeyIndex::kAbsent) picked[i] = edges_.pick_member(edge[i], rng);
  }
  for (int64_t i = 0; i < count; ++i) {
    if (node[i] == KeyIndex::kAbsent) continue;
    slot[i] = *picked[i];
    prefetch(&state_key_of_slot_[static_cast<size_t>(slot[i])]);
  }
  for (int64_t i = 0; i < count; ++i) {
    if (node[i] != KeyIndex::kAbsent) out.push_back({state_key_of_slot(slot[i]), slot[i]});
  }
}

void ReverseGraph::save(Writer& out) const {
  edges_.save(out);
  nodes_.save(out);
  out.vector(state_key_of_slot_);
}

void ReverseGraph::load(Reader& in) {
  edges_.load(in);
  nodes_.load(in);
  auto keys = in.vector<uint64_t>();
  if (keys.size() != state_key_of_slot_.size()) Reader::fail("the graph has another capacity than its buffer");
  state_key_of_slot_ = std::move(keys);
}

}  // namespace replaycore
