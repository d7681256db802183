#pragma once
// The frame storage layout, for observations larger than InlineLayout::kBytes: a ring of
// F = capacity + num_envs observation frames (ring_positions.hpp), each in one unit with the
// record of the transition whose obs it is, [record | frame], plus an overflow pool.
// Why: an observation is stored once when it is the next_obs of the previous step of its
// stream (images: about one frame per transition instead of two), and a sampled transition's
// record, obs and (usually adjacent) next_obs are one contiguous run of lines.
//
// Sharing: a transition's next_obs is written, provisionally, to the frame its stream's next
// obs will take. When that obs equals the frame byte for byte, the frame is shared; when it
// differs (an episode ended, or a reset), the provisional next_obs first moves to the pool.
// The frame a new next_obs overwrites always belongs to the transition being evicted.
// Invariant: every live transition's obs and next_obs read back exactly as given; storage is
// about one frame per transition plus one pooled frame per live episode end.
// A unit is left unwritten (untouched pages cost no resident memory) until a transition's obs
// takes its frame and append() creates its record.
// append and gather of one transition: O(frame bytes).
#include <cstdint>
#include <vector>

#include "ring_positions.hpp"
#include "serialization.hpp"
#include "transition_record.hpp"

namespace replaycore {

class FrameLayout {
 public:
  FrameLayout() = default;  // an unused layout: holds nothing
  FrameLayout(int64_t num_frames, int64_t frame_bytes);

  // A live slot's record: in the unit of its transition's obs frame.
  TransitionRecord& record(const RingPositions& at, int64_t slot) {
    return unit_record(at.live_frame(at.index_of_slot(slot)));
  }
  const TransitionRecord& record(const RingPositions& at, int64_t slot) const {
    return unit_record(at.live_frame(at.index_of_slot(slot)));
  }
  // The record of a live index (one unit lookup, no slot-to-index step).
  const TransitionRecord& record_of(const RingPositions& at, uint64_t index) const {
    return unit_record(at.live_frame(index));
  }
  // A new record in the unit of `frame` (what a load creates for each live slot).
  TransitionRecord& new_record(int64_t frame) { return *new (&unit_record(frame)) TransitionRecord{}; }

  // Stores the observations of the transition the next append adds (positions `at` are
  // before it) and returns its new record, its next_frame set (the caller fills the scalars).
  TransitionRecord& append(const RingPositions& at, const uint8_t* obs, const uint8_t* next_obs);
  // After an append: requests the line the next append's eviction reads and overwrites.
  void after_append(const RingPositions& at) const;
  void gather(const RingPositions& at, const uint64_t* indices, int64_t count, uint8_t* obs, uint8_t* next_obs,
              uint8_t* actions, size_t action_bytes, float* rewards, bool* terminated, bool* truncated) const;
  // The first lines gather() reads for the slot: its record and the first line of its obs and
  // provisional next_obs frames (the gather requests the rest: requesting whole frames from a
  // draw's hook fills the line-fill buffers while the batch's other draws still read).
  void prefetch_slot(const RingPositions& at, int64_t slot) const;

  const uint8_t* frame(int64_t frame_ref) const;  // a ring frame (< F) or F + a pool frame
  uint8_t* ring_frame(int64_t frame) { return units_.get() + frame * unit_bytes_ + sizeof(TransitionRecord); }
  const std::vector<uint8_t>& pool() const { return pool_; }
  const std::vector<int64_t>& free_pool_frames() const { return free_pool_frames_; }
  int64_t pooled_frames() const { return pooled_in_use_; }
  void restore_pool(std::vector<uint8_t> pool, std::vector<int64_t> free_pool_frames, int64_t pooled_in_use);

  int64_t observation_bytes(int64_t num_frames) const {
    return num_frames * frame_bytes_ + static_cast<int64_t>(pool_.capacity());
  }

 private:
  TransitionRecord& unit_record(int64_t frame) {
    return *reinterpret_cast<TransitionRecord*>(units_.get() + frame * unit_bytes_);
  }
  const TransitionRecord& unit_record(int64_t frame) const {
    return *reinterpret_cast<const TransitionRecord*>(units_.get() + frame * unit_bytes_);
  }
  const uint8_t* ring_frame(int64_t frame) const {
    return units_.get() + frame * unit_bytes_ + sizeof(TransitionRecord);
  }
  int64_t take_pool_frame();

  int64_t frame_bytes_ = 0;
  int64_t num_frames_ = 0;
  int64_t unit_bytes_ = 0;  // sizeof(record) + frame bytes, rounded up to 16
  AlignedBytes units_;

  std::vector<uint8_t> pool_;
  std::vector<int64_t> free_pool_frames_;
  int64_t pooled_in_use_ = 0;
};

}  // namespace replaycore
