#include "transition_ring.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include "prefetch.hpp"
#include "huge_pages.hpp"

namespace replaycore {

namespace {
// Writes field(r) of every record in Writer::vector's format (length, then the values),
// through a fixed buffer: O(1) extra memory. The checkpoint hash is chunking-independent.
template <typename T, typename Record, typename Field>
void write_column(Writer& out, const std::vector<Record>& records, Field field) {
  constexpr size_t kChunk = 4096;
  T chunk[kChunk];
  out.value<uint64_t>(records.size());
  size_t used = 0;
  for (const Record& record : records) {
    chunk[used++] = field(record);
    if (used == kChunk) {
      out.bytes(chunk, sizeof chunk);
      used = 0;
    }
  }
  if (used > 0) out.bytes(chunk, used * sizeof(T));
}
}  // namespace

TransitionRing::TransitionRing(int64_t capacity, int64_t frame_bytes, int64_t num_envs)
    : capacity_(capacity), frame_bytes_(frame_bytes), num_envs_(num_envs), num_frames_(capacity + num_envs) {
  if (capacity <= 0) throw std::invalid_argument("capacity must be positive");
  if (frame_bytes <= 0) throw std::invalid_argument("observations must have at least one byte");
  if (num_envs <= 0 || num_envs > capacity) throw std::invalid_argument("num_envs must be in [1, capacity]");
  if (capacity > kMaxCapacity) throw std::invalid_argument("capacity must be at most 2^29");
  frames_.reset(new uint8_t[static_cast<size_t>(num_frames_ * frame_bytes_)]);
  advise_huge_pages(frames_.get(), static_cast<size_t>(num_frames_ * frame_bytes_));
  assign_huge(slots_, static_cast<size_t>(capacity), Slot{});
}

uint64_t TransitionRing::id_of_slot(int64_t slot) const {
  const uint64_t cap = static_cast<uint64_t>(capacity_);
  const uint64_t s = static_cast<uint64_t>(slot);
  return oldest_id() + (s >= oldest_slot_ ? s - oldest_slot_ : s + cap - oldest_slot_);
}

int64_t TransitionRing::take_pool_frame() {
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

const uint8_t* TransitionRing::frame_ptr(int64_t frame_ref) const {
  if (frame_ref < num_frames_) return frames_.get() + frame_ref * frame_bytes_;
  return pool_.data() + (frame_ref - num_frames_) * frame_bytes_;
}

const uint8_t* TransitionRing::obs_frame(uint64_t id) const {
  return frame_ptr(static_cast<int64_t>(id % static_cast<uint64_t>(num_frames_)));
}

const uint8_t* TransitionRing::next_obs_frame(uint64_t id) const {
  return frame_ptr(slots_[static_cast<size_t>(slot_of(id))].next_frame);
}

uint64_t TransitionRing::append(const uint8_t* obs, const uint8_t* next_obs, int64_t action, float reward,
                                bool terminated, bool truncated, bool* obs_shared) {
  const uint64_t id = total_;
  const bool evicts = full();
  // The new id's slot and frame follow the oldest's (no divisions): when full it takes the
  // evicted oldest slot; otherwise oldest_id() is 0 and the slot is id itself.
  const int64_t slot = evicts ? static_cast<int64_t>(oldest_slot_) : static_cast<int64_t>(id);
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  const uint64_t envs = static_cast<uint64_t>(num_envs_);

  if (evicts) {  // evict the oldest transition, which lives in this slot
    const int64_t old_next = slots_[static_cast<size_t>(slot)].next_frame;
    if (old_next >= num_frames_) {
      free_pool_frames_.push_back(old_next - num_frames_);
      --pooled_in_use_;
    }
  }
  const int64_t size_after = evicts ? size_ : size_ + 1;

  // Frame of this obs: holds the provisional next_obs of transition id - num_envs, which
  // stays live after this append iff size_after > num_envs.
  const int64_t obs_frame = wrap(oldest_frame_ + static_cast<uint64_t>(size_), num_frames_);
  bool shared = false;
  if (id >= envs && size_after > num_envs_) {
    const int64_t previous_slot = wrap(static_cast<uint64_t>(slot + capacity_) - envs, capacity_);
    if (std::memcmp(ring_frame(obs_frame), obs, bytes) == 0) {
      shared = true;
    } else {
      const int64_t pool_frame = take_pool_frame();
      std::memcpy(pool_.data() + pool_frame * frame_bytes_, ring_frame(obs_frame), bytes);
      slots_[static_cast<size_t>(previous_slot)].next_frame = static_cast<int32_t>(num_frames_ + pool_frame);
    }
  }
  if (!shared) std::memcpy(ring_frame(obs_frame), obs, bytes);

  // Frame for next_obs: it held the obs of the transition just evicted (or nothing yet).
  const int64_t next_frame = provisional_frame(obs_frame);
  std::memcpy(ring_frame(next_frame), next_obs, bytes);
  Slot& record = slots_[static_cast<size_t>(slot)];
  record.next_frame = static_cast<int32_t>(next_frame);
  record.action = action;
  record.reward = reward;
  record.terminated = terminated ? 1 : 0;
  record.truncated = truncated ? 1 : 0;
  ++total_;
  size_ = size_after;
  if (evicts) {
    oldest_slot_ = static_cast<uint64_t>(wrap(oldest_slot_ + 1, capacity_));
    oldest_frame_ = static_cast<uint64_t>(wrap(oldest_frame_ + 1, num_frames_));
  }
  if (obs_shared) *obs_shared = shared;
  return id;
}

void TransitionRing::gather(const uint64_t* ids, int64_t count, uint8_t* obs, uint8_t* next_obs, int64_t* actions,
                            float* rewards, bool* terminated, bool* truncated) const {
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  // Random ids miss the cache: in chunks, first request every line a chunk needs (slot
  // records, obs frames, and the provisional next_obs frames (id + num_envs) % F that hold
  // next_obs unless an episode ended), then copy, so the misses overlap. Only a next_obs the
  // record moved to the pool waits for its record. The chunk's lines (16 x 2 frames) stay
  // within L1/L2. Each id's slot and frames are computed once, without a division.
  constexpr int64_t kChunk = 16;
  const Slot* record[kChunk];
  const uint8_t* obs_at[kChunk];
  int64_t provisional[kChunk];
  const uint8_t* next_at[kChunk];
  for (int64_t start = 0; start < count; start += kChunk) {
    const int64_t n = std::min(count - start, kChunk);
    for (int64_t i = 0; i < n; ++i) {
      const uint64_t id = ids[start + i];
      const int64_t frame = live_frame(id);
      record[i] = &slots_[static_cast<size_t>(live_slot(id))];
      obs_at[i] = frame_ptr(frame);
      provisional[i] = provisional_frame(frame);
      prefetch(record[i]);
      if (obs) prefetch_range(obs_at[i], bytes);
      if (next_obs) prefetch_range(frame_ptr(provisional[i]), bytes);
    }
    for (int64_t i = 0; i < n; ++i) {
      const int64_t next_frame = record[i]->next_frame;
      next_at[i] = frame_ptr(next_frame);
      if (next_obs && next_frame != provisional[i]) prefetch_range(next_at[i], bytes);
    }
    for (int64_t i = 0; i < n; ++i) {
      const size_t row = static_cast<size_t>(start + i);
      if (obs) std::memcpy(obs + row * bytes, obs_at[i], bytes);
      if (next_obs) std::memcpy(next_obs + row * bytes, next_at[i], bytes);
      if (actions) actions[row] = record[i]->action;
      if (rewards) rewards[row] = record[i]->reward;
      if (terminated) terminated[row] = record[i]->terminated != 0;
      if (truncated) truncated[row] = record[i]->truncated != 0;
    }
  }
}

void TransitionRing::prefetch_slot(int64_t slot) const {
  const int64_t frame = live_frame(id_of_slot(slot));
  prefetch(&slots_[static_cast<size_t>(slot)]);
  prefetch(frame_ptr(frame));
  prefetch(frame_ptr(provisional_frame(frame)));
}

void TransitionRing::save_replays(Writer& out) const {
  write_column<int64_t>(out, slots_, [](const Slot& r) { return r.replays; });
}

void TransitionRing::load_replays(Reader& in) {
  const auto replays = in.vector<int64_t>();
  if (replays.size() != slots_.size()) Reader::fail("replay counters do not match the capacity");
  for (size_t i = 0; i < slots_.size(); ++i) {
    if (replays[i] < 0 || replays[i] > int64_t{UINT32_MAX}) Reader::fail("a replay counter is out of range");
    slots_[i].replays = static_cast<uint32_t>(replays[i]);
  }
}

void TransitionRing::save_priorities(Writer& out) const {
  write_column<double>(out, slots_, [](const Slot& r) { return r.priority; });
}

void TransitionRing::load_priorities(Reader& in) {
  const auto priorities = in.vector<double>();
  if (priorities.size() != slots_.size()) Reader::fail("priorities do not match the capacity");
  for (size_t i = 0; i < slots_.size(); ++i) slots_[i].priority = priorities[i];
}

void TransitionRing::save(Writer& out) const {
  out.value(size_);
  out.value(total_);
  // The columns in the format of Writer::vector, through a bounded buffer.
  write_column<int64_t>(out, slots_, [](const Slot& r) { return r.next_frame; });
  write_column<int64_t>(out, slots_, [](const Slot& r) { return r.action; });
  write_column<float>(out, slots_, [](const Slot& r) { return r.reward; });
  write_column<uint8_t>(out, slots_, [](const Slot& r) { return r.terminated; });
  write_column<uint8_t>(out, slots_, [](const Slot& r) { return r.truncated; });
  out.vector(pool_);
  out.vector(free_pool_frames_);
  out.value(pooled_in_use_);
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  const uint64_t envs = static_cast<uint64_t>(num_envs_);
  for (uint64_t id = oldest_id(); id < total_; ++id) out.bytes(obs_frame(id), bytes);
  // Provisional next_obs frames of the newest transitions (no later obs shares them yet).
  for (uint64_t id = std::max(oldest_id(), total_ >= envs ? total_ - envs : 0); id < total_; ++id) {
    const int64_t frame = slots_[static_cast<size_t>(slot_of(id))].next_frame;
    if (frame < num_frames_) out.bytes(frame_ptr(frame), bytes);
  }
}

void TransitionRing::load(Reader& in) {
  const int64_t size = in.value<int64_t>();
  const uint64_t total = in.value<uint64_t>();
  auto next_frame = in.vector<int64_t>();
  auto actions = in.vector<int64_t>();
  auto rewards = in.vector<float>();
  auto terminated = in.vector<uint8_t>();
  auto truncated = in.vector<uint8_t>();
  auto pool = in.vector<uint8_t>();
  auto free_pool_frames = in.vector<int64_t>();
  const int64_t pooled_in_use = in.value<int64_t>();
  const size_t cap = static_cast<size_t>(capacity_);
  if (size < 0 || size > capacity_ || total < static_cast<uint64_t>(size) || next_frame.size() != cap ||
      actions.size() != cap || rewards.size() != cap || terminated.size() != cap || truncated.size() != cap ||
      pool.size() % static_cast<size_t>(frame_bytes_) != 0) {
    Reader::fail("the transition ring does not match the buffer's capacity or observation size");
  }
  const int64_t pool_frames = static_cast<int64_t>(pool.size()) / frame_bytes_;
  for (const int64_t frame : next_frame) {
    if (frame < 0 || frame >= num_frames_ + pool_frames || frame > std::numeric_limits<int32_t>::max()) {
      Reader::fail("a next_obs refers to a missing frame");
    }
  }
  size_ = size;
  total_ = total;
  oldest_slot_ = oldest_id() % static_cast<uint64_t>(capacity_);
  oldest_frame_ = oldest_id() % static_cast<uint64_t>(num_frames_);
  for (size_t i = 0; i < cap; ++i) {
    Slot& record = slots_[i];
    record.next_frame = static_cast<int32_t>(next_frame[i]);
    record.action = actions[i];
    record.reward = rewards[i];
    record.terminated = terminated[i];
    record.truncated = truncated[i];
  }
  pool_ = std::move(pool);
  free_pool_frames_ = std::move(free_pool_frames);
  pooled_in_use_ = pooled_in_use;
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  const uint64_t frames = static_cast<uint64_t>(num_frames_);
  const uint64_t envs = static_cast<uint64_t>(num_envs_);
  for (uint64_t id = oldest_id(); id < total_; ++id) in.bytes(ring_frame(static_cast<int64_t>(id % frames)), bytes);
  for (uint64_t id = std::max(oldest_id(), total_ >= envs ? total_ - envs : 0); id < total_; ++id) {
    const int64_t frame = slots_[static_cast<size_t>(slot_of(id))].next_frame;
    if (frame < num_frames_) in.bytes(ring_frame(frame), bytes);
  }
}

int64_t TransitionRing::observation_bytes() const {
  return num_frames_ * frame_bytes_ + static_cast<int64_t>(pool_.capacity());
}

}  // namespace replaycore
