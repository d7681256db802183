#include "episode_index.hpp"

namespace replaycore {

EpisodeIndex::EpisodeIndex(const TransitionRing& ring)
    : start_(static_cast<size_t>(ring.capacity()), 0),
      last_(static_cast<size_t>(ring.capacity()), 0),
      open_start_(static_cast<size_t>(ring.num_envs()), 0),
      open_(static_cast<size_t>(ring.num_envs()), 0) {
  // Replaying the live transitions' appends from the oldest, with no episode open: each
  // stream's oldest live transition starts an episode (what came before is gone).
  for (uint64_t index = ring.oldest_index(); index < ring.total_added(); ++index) append(ring, index);
}

void EpisodeIndex::evict(const TransitionRing& ring) {
  const uint64_t oldest = ring.oldest_index();  // the head of its episode: nothing older is live
  const size_t slot = static_cast<size_t>(ring.live_slot(oldest));
  const uint64_t last = last_[slot];
  if (last != oldest) {
    // The episode goes on: its next transition (live, as last > oldest) becomes the head.
    last_[static_cast<size_t>(ring.live_slot(oldest + static_cast<uint64_t>(ring.num_envs())))] = last;
  }
}

void EpisodeIndex::append(const TransitionRing& ring, uint64_t index) {
  const size_t stream = static_cast<size_t>(index % static_cast<uint64_t>(ring.num_envs()));
  const uint64_t start = open_[stream] ? open_start_[stream] : index;
  const size_t slot = static_cast<size_t>(ring.live_slot(index));
  start_[slot] = start;
  last_[static_cast<size_t>(ring.live_slot(head_of(ring, start, index)))] = index;
  if (finished(ring, index)) {
    open_[stream] = 0;
  } else {
    open_[stream] = 1;
    open_start_[stream] = start;
  }
}

}  // namespace replaycore
