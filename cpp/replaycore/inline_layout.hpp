#pragma once
// The inline storage layout, for observations of at most kBytes (classic-control vectors,
// the index-only benchmarks): each slot is one 64-byte line [record | obs | next_obs].
// Why: a sampled transition is then one random line, where the frame layout reads a record
// line and one or two frame lines; for small observations those extra lines, not the bytes,
// are the cost. The price is storing such an observation twice (64 bytes a transition
// instead of the frame layout's 48) and no sharing; there is no pool.
// Checkpoints are written in the frame layout's format (frame_image below), so they do not
// depend on the layout.
// append and gather of one transition: O(kBytes).
#include <cstdint>
#include <vector>

#include "ring_positions.hpp"
#include "serialization.hpp"
#include "transition_record.hpp"

namespace replaycore {

class InlineLayout {
 public:
  static constexpr int64_t kBytes = 16;

  InlineLayout() = default;  // an unused layout: holds nothing
  InlineLayout(int64_t capacity, int64_t frame_bytes);

  TransitionRecord& record(int64_t slot) { return line(slot).record; }
  const TransitionRecord& record(int64_t slot) const { return line(slot).record; }

  // Stores the observations of the transition the next append puts in `slot`; returns its
  // record (the caller fills the scalars).
  TransitionRecord& append(int64_t slot, const uint8_t* obs, const uint8_t* next_obs);
  void gather(const RingPositions& at, const uint64_t* indices, int64_t count, uint8_t* obs, uint8_t* next_obs,
              uint8_t* actions, size_t action_bytes, float* rewards, bool* terminated, bool* truncated) const;
  // A record drawn at random from a large ring is read once by this sample: requested without
  // a place in the outer caches.
  void prefetch_slot(int64_t slot) const;

  // What a frame ring given the same transitions would hold: each live slot's next_obs
  // reference (shared with the stream's successor's obs when equal, else a pool frame) and
  // the pool, compacted.
  struct FrameImage {
    std::vector<int64_t> next_frame;
    std::vector<uint8_t> pool;
  };
  FrameImage frame_image(const RingPositions& at) const;
  const uint8_t* obs(int64_t slot) const { return line(slot).obs; }
  const uint8_t* next_obs(int64_t slot) const { return line(slot).next_obs; }
  // Copies in the observations of every live slot from a checkpoint's frames.
  void load_observations(const RingPositions& at, const std::vector<int64_t>& next_frame,
                         const std::vector<uint8_t>& ring_frames, const std::vector<uint8_t>& pool);

  int64_t observation_bytes(int64_t capacity) const { return capacity * 2 * kBytes; }

 private:
  struct alignas(64) Line {
    TransitionRecord record;
    uint8_t obs[kBytes];
    uint8_t next_obs[kBytes];
  };
  static_assert(sizeof(Line) == 64, "an inline slot is one cache line");

  Line& line(int64_t slot) { return reinterpret_cast<Line*>(lines_.get())[slot]; }
  const Line& line(int64_t slot) const { return reinterpret_cast<const Line*>(lines_.get())[slot]; }

  int64_t frame_bytes_ = 0;
  AlignedBytes lines_;
};

}  // namespace replaycore
