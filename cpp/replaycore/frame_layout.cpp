#include "frame_layout.hpp"

#include <algorithm>
#include <cstring>

#include "huge_pages.hpp"
#include "prefetch.hpp"

namespace replaycore {

namespace {
// Chunks of this many indices: the gather requests a chunk's lines, then copies them (the lines of
// 16 transitions, 16 x 2 frames, stay within L1/L2).
constexpr int64_t kGatherChunk = 16;
}  // namespace

FrameLayout::FrameLayout(int64_t num_frames, int64_t frame_bytes)
    : frame_bytes_(frame_bytes),
      num_frames_(num_frames),
      unit_bytes_((int64_t{sizeof(TransitionRecord)} + frame_bytes + 15) / 16 * 16) {
  const size_t bytes = static_cast<size_t>(num_frames * unit_bytes_);
  units_ = allocate_aligned(bytes);
  advise_huge_pages(units_.get(), bytes);  // before the units are first written
}

int64_t FrameLayout::take_pool_frame() {
  ++pooled_in_use_;
  if (!free_pool_frames_.empty()) {
    const int64_t frame = free_pool_frames_.back();
    free_pool_frames_.pop_back();
    return frame;
  }
  const int64_t frame = static_cast<int64_t>(pool_.size()) / frame_bytes_;
  pool_.resize(pool_.size() + static_cast<size_t>(frame_bytes_));
  return frame;
}

const uint8_t* FrameLayout::frame(int64_t frame_ref) const {
  if (frame_ref < num_frames_) return ring_frame(frame_ref);
  return pool_.data() + (frame_ref - num_frames_) * frame_bytes_;
}

TransitionRecord& FrameLayout::append(const RingPositions& at, const uint8_t* obs, const uint8_t* next_obs) {
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  const uint64_t envs = static_cast<uint64_t>(at.num_envs);
  const int64_t slot = at.next_slot();
  const int64_t obs_frame = at.next_frame();
  const int64_t size_after = at.full() ? at.size : at.size + 1;
  if (at.full()) {  // evict the oldest transition, which lives in this slot
    const int64_t old_next = record(at, slot).next_frame;
    if (old_next >= num_frames_) {
      free_pool_frames_.push_back(old_next - num_frames_);
      --pooled_in_use_;
    }
  }
  // obs_frame holds the provisional next_obs of transition total - num_envs, which stays
  // live after this append iff size_after > num_envs. Its unit's record is free: it belonged
  // to transition total - F, evicted before.
  bool shared = false;
  if (at.total >= envs && size_after > at.num_envs) {
    const int64_t previous_slot = RingPositions::wrap(static_cast<uint64_t>(slot + at.capacity) - envs, at.capacity);
    if (std::memcmp(ring_frame(obs_frame), obs, bytes) == 0) {
      shared = true;
    } else {
      const int64_t pool_frame = take_pool_frame();
      std::memcpy(pool_.data() + pool_frame * frame_bytes_, ring_frame(obs_frame), bytes);
      record(at, previous_slot).next_frame = static_cast<int32_t>(num_frames_ + pool_frame);
    }
  }
  if (!shared) std::memcpy(ring_frame(obs_frame), obs, bytes);
  // Frame for next_obs: it held the obs of the transition just evicted (or nothing yet); that
  // transition's record, in the same unit, is dead.
  const int64_t next_frame = at.provisional_frame(obs_frame);
  std::memcpy(ring_frame(next_frame), next_obs, bytes);
  // A new record in the obs frame's unit (the one there belonged to transition index - F, long
  // evicted).
  TransitionRecord& written = new_record(obs_frame);
  written.next_frame = static_cast<int32_t>(next_frame);
  return written;
}

void FrameLayout::after_append(const RingPositions& at) const {
  // The next append evicts the transition now oldest: its record is read then (and its unit's
  // frame overwritten), a line last touched capacity appends ago. Requested now, so the miss
  // overlaps whatever the caller does in between.
  if (at.full()) prefetch_for_write(&unit_record(static_cast<int64_t>(at.oldest_frame)));
}

void FrameLayout::gather(const RingPositions& at, const uint64_t* indices, int64_t count, uint8_t* obs,
                         uint8_t* next_obs, uint8_t* actions, size_t action_bytes, float* rewards, bool* terminated,
                         bool* truncated) const {
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  // Random indices miss the cache: in chunks, first request every line a chunk needs (records,
  // obs frames, and the provisional next_obs frames (index + num_envs) % F that hold next_obs
  // unless an episode ended), then copy, so the misses overlap. Only a next_obs the record
  // moved to the pool waits for its record. Each index's frames are computed once, without a
  // division.
  const TransitionRecord* records[kGatherChunk];
  const uint8_t* obs_at[kGatherChunk];
  int64_t provisional[kGatherChunk];
  const uint8_t* next_at[kGatherChunk];
  for (int64_t start = 0; start < count; start += kGatherChunk) {
    const int64_t n = std::min(count - start, kGatherChunk);
    for (int64_t i = 0; i < n; ++i) {
      const int64_t obs_frame = at.live_frame(indices[start + i]);
      records[i] = &unit_record(obs_frame);
      obs_at[i] = frame(obs_frame);
      provisional[i] = at.provisional_frame(obs_frame);
      prefetch_range(records[i], obs ? sizeof(TransitionRecord) + bytes : sizeof(TransitionRecord));
      if (next_obs) prefetch_range(frame(provisional[i]), bytes);
    }
    for (int64_t i = 0; i < n; ++i) {
      const int64_t next_frame = records[i]->next_frame;
      next_at[i] = frame(next_frame);
      if (next_obs && next_frame != provisional[i]) prefetch_range(next_at[i], bytes);
    }
    for (int64_t i = 0; i < n; ++i) {
      const size_t row = static_cast<size_t>(start + i);
      if (obs) std::memcpy(obs + row * bytes, obs_at[i], bytes);
      if (next_obs) std::memcpy(next_obs + row * bytes, next_at[i], bytes);
      copy_scalars(*records[i], row, actions, action_bytes, rewards, terminated, truncated);
    }
  }
}

void FrameLayout::prefetch_slot(const RingPositions& at, int64_t slot) const {
  const int64_t obs_frame = at.live_frame(at.index_of_slot(slot));
  prefetch(&unit_record(obs_frame));
  prefetch(frame(obs_frame));
  prefetch(frame(at.provisional_frame(obs_frame)));
}

void FrameLayout::restore_pool(std::vector<uint8_t> pool, std::vector<int64_t> free_pool_frames,
                               int64_t pooled_in_use) {
  pool_ = std::move(pool);
  free_pool_frames_ = std::move(free_pool_frames);
  pooled_in_use_ = pooled_in_use;
}

}  // namespace replaycore
