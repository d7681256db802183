#pragma once
// Which live transitions form an episode, per stream, kept beside the transition ring.
//
// Streams are interleaved (ring_positions.hpp): index t belongs to stream t % K (K = num_envs),
// and its stream successor is t + K. An episode is a maximal run of one stream's transitions
// that ends at a transition whose terminated or truncated flag is set, or is still in progress
// at the stream's newest transition. For a live index t the index answers, each in O(1):
//   first(t)    the first live index of t's episode: its first transition, or, when FIFO
//               eviction has removed the episode's beginning, its oldest live transition;
//   last(t)     the episode's last index so far: its end when finished, else the stream's
//               newest transition;
//   finished(t) whether last(t) has terminated or truncated set.
// Every index from first(t) to last(t) in steps of K is live and in t's episode.
//
// State, per slot (index s % capacity): start_[s], the index at which the episode of the
// transition in s began (it may have been evicted since; first(t) is start clipped to the
// stream's oldest live transition); and last_[s], meaningful only at the slot of an episode's
// first live transition (its "head"), the episode's last index so far. Per stream: whether an
// episode is open (its newest transition ended none) and where it started.
//
// Invariant after every call: for every live episode, last_ at its head's slot is its last
// index so far. append keeps it (the new transition becomes its episode's last, written at
// the head); evict keeps it by moving an episode's last_ one stream step on when its head
// leaves (the successor is then the head). Both O(1); memory 16 bytes a slot plus 9 a stream.
//
// The index holds no state that the ring's flags do not determine for the live transitions:
// build() derives it from them in O(size), taking each stream's oldest live transition as
// the start of its episode (where the episode began before it is not known after a checkpoint
// load, and no answer depends on it). So checkpoints do not store it.
#include <cstdint>
#include <vector>

#include "prefetch.hpp"
#include "transition_ring.hpp"

namespace replaycore {

class EpisodeIndex {
 public:
  // An index over `ring`'s live transitions as they are now. O(size).
  explicit EpisodeIndex(const TransitionRing& ring);

  // The ring's oldest transition is about to leave (call before the ring overwrites it). O(1).
  void evict(const TransitionRing& ring);
  // The ring has just appended transition `index` (its newest). O(1).
  void append(const TransitionRing& ring, uint64_t index);
  // The episode open on `stream` is ended by flags the caller has just set on its newest
  // transition (truncate_episodes). O(1).
  void close(int64_t stream) { open_[static_cast<size_t>(stream)] = 0; }

  // Queries of a live index (the caller checks liveness). O(1) each.
  uint64_t first(const TransitionRing& ring, uint64_t index) const {
    return head_of(ring, start_[static_cast<size_t>(ring.live_slot(index))], index);
  }
  uint64_t last(const TransitionRing& ring, uint64_t index) const {
    return last_[static_cast<size_t>(ring.live_slot(first(ring, index)))];
  }
  // The two lines last() reads, as hints, in two steps: the start of `index`'s slot, then (once
  // that has arrived) the head's entry. Callers overlap a batch's misses with them.
  void prefetch_start(const TransitionRing& ring, uint64_t index) const {
    prefetch(&start_[static_cast<size_t>(ring.live_slot(index))]);
  }
  void prefetch_last(const TransitionRing& ring, uint64_t index) const {
    prefetch(&last_[static_cast<size_t>(ring.live_slot(first(ring, index)))]);
  }
  static bool finished(const TransitionRing& ring, uint64_t last) {
    const TransitionRecord& record = ring.record_of(last);
    return record.terminated != 0 || record.truncated != 0;
  }

 private:
  // The first live index of the stream of `index` at or after `start` (start <= index, same
  // stream): start itself when live, else the stream's oldest live transition. O(1).
  static uint64_t head_of(const TransitionRing& ring, uint64_t start, uint64_t index) {
    const uint64_t oldest = ring.oldest_index();
    if (start >= oldest) return start;
    const uint64_t stride = static_cast<uint64_t>(ring.num_envs());
    return index - (index - oldest) / stride * stride;
  }

  std::vector<uint64_t> start_;       // by slot
  std::vector<uint64_t> last_;        // by slot, at episode heads
  std::vector<uint64_t> open_start_;  // by stream: where its open episode began
  std::vector<uint8_t> open_;         // by stream: 1 while an episode is open
};

}  // namespace replaycore
