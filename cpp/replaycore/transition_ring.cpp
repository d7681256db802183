#include "transition_ring.hpp"

#include <algorithm>
#include <cstring>
#include <new>
#include <stdexcept>

#include "prefetch.hpp"
#include "huge_pages.hpp"

namespace replaycore {

namespace {
// Chunks of this many ids: the gather requests a chunk's lines, then copies them (the lines of
// 16 reference transitions, 16 x 2 frames, stay within L1/L2).
constexpr int64_t kGatherChunk = 16;
}  // namespace

void TransitionRing::copy_scalars(const Slot& record, size_t row, int64_t* actions, float* rewards, bool* terminated,
                                  bool* truncated) {
  if (actions) actions[row] = record.action;
  if (rewards) rewards[row] = record.reward;
  if (terminated) terminated[row] = record.terminated != 0;
  if (truncated) truncated[row] = record.truncated != 0;
}

uint64_t TransitionRing::first_unshared_id() const {
  const uint64_t envs = static_cast<uint64_t>(num_envs_);
  return std::max(oldest_id(), total_ >= envs ? total_ - envs : 0);
}

void TransitionRing::AlignedDelete::operator()(uint8_t* p) const { ::operator delete(p, std::align_val_t{64}); }

TransitionRing::TransitionRing(int64_t capacity, int64_t frame_bytes, int64_t num_envs)
    : capacity_(capacity),
      frame_bytes_(frame_bytes),
      num_envs_(num_envs),
      num_frames_(capacity + num_envs),
      unit_bytes_(frame_bytes <= kInlineFrameBytes ? int64_t{sizeof(InlineRecord)}
                                                   : (int64_t{sizeof(Slot)} + frame_bytes + 15) / 16 * 16) {
  if (capacity <= 0) throw std::invalid_argument("capacity must be positive");
  if (frame_bytes <= 0) throw std::invalid_argument("observations must have at least one byte");
  if (num_envs <= 0 || num_envs > capacity) throw std::invalid_argument("num_envs must be in [1, capacity]");
  if (capacity > kMaxCapacity) throw std::invalid_argument("capacity must be at most 2^29");
  const int64_t units = inline_frames() ? capacity : num_frames_;
  const size_t bytes = static_cast<size_t>(units * unit_bytes_);
  units_.reset(static_cast<uint8_t*>(::operator new(bytes, std::align_val_t{64})));
  advise_huge_pages(units_.get(), bytes);  // before the units are first written
  // The frame layout's units stay unwritten, so pages a buffer never fills cost no resident
  // memory; a unit's record is created when a transition's obs takes its frame.
  if (inline_frames()) {
    for (int64_t slot = 0; slot < capacity; ++slot) new (units_.get() + slot * unit_bytes_) InlineRecord{};
  }
}

// Writes field(record) of every slot in Writer::vector's format (length, then the values;
// a slot never filled has a default record), through a fixed buffer: O(1) extra memory. The
// checkpoint hash is chunking-independent.
template <typename T, typename Field>
void TransitionRing::write_column(Writer& out, Field field) const {
  constexpr size_t kChunk = 4096;
  T chunk[kChunk];
  out.value<uint64_t>(static_cast<uint64_t>(capacity_));
  size_t used = 0;
  const Slot unfilled{};
  for (int64_t slot = 0; slot < capacity_; ++slot) {
    chunk[used++] = field(slot < size_ ? record(slot) : unfilled);
    if (used == kChunk) {
      out.bytes(chunk, sizeof chunk);
      used = 0;
    }
  }
  if (used > 0) out.bytes(chunk, used * sizeof(T));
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
  if (frame_ref < num_frames_) return ring_frame(frame_ref);
  return pool_.data() + (frame_ref - num_frames_) * frame_bytes_;
}

uint64_t TransitionRing::append(const uint8_t* obs, const uint8_t* next_obs, int64_t action, float reward,
                                bool terminated, bool truncated) {
  const uint64_t id = total_;
  const bool evicts = full();
  // The new id's slot and frame follow the oldest's (no divisions): when full it takes the
  // evicted oldest slot; otherwise oldest_id() is 0 and the slot is id itself.
  const int64_t slot = evicts ? static_cast<int64_t>(oldest_slot_) : static_cast<int64_t>(id);
  const int64_t size_after = evicts ? size_ : size_ + 1;
  // Frame (and, in the frame layout, unit) of this obs.
  const int64_t obs_frame = wrap(oldest_frame_ + static_cast<uint64_t>(size_), num_frames_);
  int64_t next_frame = 0;  // unused inline
  if (inline_frames()) {
    std::memcpy(inline_obs(slot), obs, static_cast<size_t>(frame_bytes_));
    std::memcpy(inline_next_obs(slot), next_obs, static_cast<size_t>(frame_bytes_));
  } else {
    next_frame = append_frames(slot, obs_frame, obs, next_obs, size_after);
  }
  // Inline, the slot's record; otherwise a new record in the obs frame's unit (the one there
  // belonged to transition id - F, long evicted). The owner sets the counter and priority.
  Slot& written = inline_frames() ? record(slot) : *new (&frame_record(obs_frame)) Slot{};
  written.next_frame = static_cast<int32_t>(next_frame);
  written.action = action;
  written.reward = reward;
  written.terminated = terminated ? 1 : 0;
  written.truncated = truncated ? 1 : 0;
  ++total_;
  size_ = size_after;
  if (evicts) {
    oldest_slot_ = static_cast<uint64_t>(wrap(oldest_slot_ + 1, capacity_));
    oldest_frame_ = static_cast<uint64_t>(wrap(oldest_frame_ + 1, num_frames_));
  }
  // The next append evicts the transition now oldest: its record is read then (and its unit's
  // frame overwritten), a line last touched capacity appends ago. Requested now, so the miss
  // overlaps whatever the caller does in between.
  if (!inline_frames() && full()) prefetch_for_write(&frame_record(static_cast<int64_t>(oldest_frame_)));
  return id;
}

int64_t TransitionRing::append_frames(int64_t slot, int64_t obs_frame, const uint8_t* obs, const uint8_t* next_obs,
                                      int64_t size_after) {
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  const uint64_t envs = static_cast<uint64_t>(num_envs_);
  if (full()) {  // evict the oldest transition, which lives in this slot
    const int64_t old_next = record(slot).next_frame;
    if (old_next >= num_frames_) {
      free_pool_frames_.push_back(old_next - num_frames_);
      --pooled_in_use_;
    }
  }
  // obs_frame holds the provisional next_obs of transition total_ - num_envs, which stays
  // live after this append iff size_after > num_envs. Its unit's record is free: it belonged
  // to transition total_ - F, evicted before.
  bool shared = false;
  if (total_ >= envs && size_after > num_envs_) {
    const int64_t previous_slot = wrap(static_cast<uint64_t>(slot + capacity_) - envs, capacity_);
    if (std::memcmp(ring_frame(obs_frame), obs, bytes) == 0) {
      shared = true;
    } else {
      const int64_t pool_frame = take_pool_frame();
      std::memcpy(pool_.data() + pool_frame * frame_bytes_, ring_frame(obs_frame), bytes);
      record(previous_slot).next_frame = static_cast<int32_t>(num_frames_ + pool_frame);
    }
  }
  if (!shared) std::memcpy(ring_frame(obs_frame), obs, bytes);
  // Frame for next_obs: it held the obs of the transition just evicted (or nothing yet); that
  // transition's record, in the same unit, is dead.
  const int64_t next_frame = provisional_frame(obs_frame);
  std::memcpy(ring_frame(next_frame), next_obs, bytes);
  return next_frame;
}

void TransitionRing::gather(const uint64_t* ids, int64_t count, uint8_t* obs, uint8_t* next_obs, int64_t* actions,
                            float* rewards, bool* terminated, bool* truncated) const {
  if (inline_frames()) {
    gather_inline(ids, count, obs, next_obs, actions, rewards, terminated, truncated);
    return;
  }
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  // Random ids miss the cache: in chunks, first request every line a chunk needs (slot
  // records, obs frames, and the provisional next_obs frames (id + num_envs) % F that hold
  // next_obs unless an episode ended), then copy, so the misses overlap. Only a next_obs the
  // record moved to the pool waits for its record. Each id's slot and frames are computed
  // once, without a division.
  const Slot* at[kGatherChunk];
  const uint8_t* obs_at[kGatherChunk];
  int64_t provisional[kGatherChunk];
  const uint8_t* next_at[kGatherChunk];
  for (int64_t start = 0; start < count; start += kGatherChunk) {
    const int64_t n = std::min(count - start, kGatherChunk);
    for (int64_t i = 0; i < n; ++i) {
      const uint64_t id = ids[start + i];
      const int64_t frame = live_frame(id);
      at[i] = &frame_record(frame);
      obs_at[i] = frame_ptr(frame);
      provisional[i] = provisional_frame(frame);
      prefetch_range(at[i], obs ? sizeof(Slot) + bytes : sizeof(Slot));  // the record and its obs frame
      if (next_obs) prefetch_range(frame_ptr(provisional[i]), bytes);
    }
    for (int64_t i = 0; i < n; ++i) {
      const int64_t next_frame = at[i]->next_frame;
      next_at[i] = frame_ptr(next_frame);
      if (next_obs && next_frame != provisional[i]) prefetch_range(next_at[i], bytes);
    }
    for (int64_t i = 0; i < n; ++i) {
      const size_t row = static_cast<size_t>(start + i);
      if (obs) std::memcpy(obs + row * bytes, obs_at[i], bytes);
      if (next_obs) std::memcpy(next_obs + row * bytes, next_at[i], bytes);
      copy_scalars(*at[i], row, actions, rewards, terminated, truncated);
    }
  }
}

void TransitionRing::gather_inline(const uint64_t* ids, int64_t count, uint8_t* obs, uint8_t* next_obs,
                                   int64_t* actions, float* rewards, bool* terminated, bool* truncated) const {
  // One line per transition: request a chunk's lines, then copy.
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  const InlineRecord* at[kGatherChunk];
  for (int64_t start = 0; start < count; start += kGatherChunk) {
    const int64_t n = std::min(count - start, kGatherChunk);
    for (int64_t i = 0; i < n; ++i) {
      at[i] = &inline_record(live_slot(ids[start + i]));
      prefetch(at[i]);
    }
    for (int64_t i = 0; i < n; ++i) {
      const size_t row = static_cast<size_t>(start + i);
      if (obs) std::memcpy(obs + row * bytes, at[i]->obs, bytes);
      if (next_obs) std::memcpy(next_obs + row * bytes, at[i]->next_obs, bytes);
      copy_scalars(at[i]->record, row, actions, rewards, terminated, truncated);
    }
  }
}

void TransitionRing::prefetch_slot(int64_t slot) const {
  if (inline_frames()) {
    // A record drawn at random from a large ring is read once by this sample: requested
    // without keeping it in L2 (in steady state at 10^7, UER 1.03 -> 0.95 us, USR 1.60 -> 1.54,
    // PER 2.87 -> 2.80; unchanged at 10^5). The same hint on frames or bucket members made
    // the reference sample and USR at 10^5 far slower.
    prefetch_once(&inline_record(slot));
    return;
  }
  const int64_t frame = live_frame(id_of_slot(slot));
  prefetch(&frame_record(frame));
  prefetch(frame_ptr(frame));
  prefetch(frame_ptr(provisional_frame(frame)));
}

void TransitionRing::save_replays(Writer& out) const {
  write_column<int64_t>(out, [](const Slot& r) { return r.replays; });
}

void TransitionRing::restore_replays(const std::vector<int64_t>& replays) {
  if (replays.size() != static_cast<size_t>(capacity_)) Reader::fail("replay counters do not match the capacity");
  for (int64_t slot = 0; slot < capacity_; ++slot) {
    const int64_t value = replays[static_cast<size_t>(slot)];
    if (value < 0 || value > int64_t{UINT32_MAX}) Reader::fail("a replay counter is out of range");
    if (slot < size_) record(slot).replays = static_cast<uint32_t>(value);
  }
}

void TransitionRing::save_priorities(Writer& out) const {
  write_column<double>(out, [](const Slot& r) { return r.priority; });
}

void TransitionRing::load_priorities(Reader& in) {
  const auto priorities = in.vector<double>();
  if (priorities.size() != static_cast<size_t>(capacity_)) Reader::fail("priorities do not match the capacity");
  for (int64_t slot = 0; slot < size_; ++slot) record(slot).priority = priorities[static_cast<size_t>(slot)];
}

void TransitionRing::frames_of_inline(std::vector<int64_t>& next_frame, std::vector<uint8_t>& pool) const {
  // A frame ring shares the provisional frame of a live transition's next_obs with its
  // stream's successor (id + num_envs) when the successor's obs equals it, and otherwise has
  // moved that next_obs to the pool; a transition whose successor is not added yet keeps the
  // provisional frame.
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  const uint64_t envs = static_cast<uint64_t>(num_envs_);
  next_frame.assign(static_cast<size_t>(capacity_), 0);
  pool.clear();
  for (uint64_t id = oldest_id(); id < total_; ++id) {
    const int64_t slot = slot_of(id);
    const uint64_t successor = id + envs;
    if (successor < total_ && std::memcmp(inline_obs(slot_of(successor)), inline_next_obs(slot), bytes) != 0) {
      next_frame[static_cast<size_t>(slot)] = num_frames_ + static_cast<int64_t>(pool.size() / bytes);
      pool.insert(pool.end(), inline_next_obs(slot), inline_next_obs(slot) + bytes);
    } else {
      next_frame[static_cast<size_t>(slot)] = provisional_frame(static_cast<int64_t>(id % num_frames_));
    }
  }
}

void TransitionRing::save(Writer& out) const {
  out.value(size_);
  out.value(total_);
  // The columns in the format of Writer::vector (the frame layout's through a bounded buffer).
  std::vector<int64_t> inline_next_frame;
  std::vector<uint8_t> inline_pool;
  if (inline_frames()) {
    frames_of_inline(inline_next_frame, inline_pool);
    out.vector(inline_next_frame);
  } else {
    write_column<int64_t>(out, [](const Slot& r) { return r.next_frame; });
  }
  write_column<int64_t>(out, [](const Slot& r) { return r.action; });
  write_column<float>(out, [](const Slot& r) { return r.reward; });
  write_column<uint8_t>(out, [](const Slot& r) { return r.terminated; });
  write_column<uint8_t>(out, [](const Slot& r) { return r.truncated; });
  if (inline_frames()) {
    out.vector(inline_pool);
    out.vector(std::vector<int64_t>{});  // no free pool frames
    out.value(static_cast<int64_t>(inline_pool.size()) / frame_bytes_);
  } else {
    out.vector(pool_);
    out.vector(free_pool_frames_);
    out.value(pooled_in_use_);
  }
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  for (uint64_t id = oldest_id(); id < total_; ++id) {
    out.bytes(inline_frames() ? inline_obs(slot_of(id)) : frame_ptr(static_cast<int64_t>(id % num_frames_)), bytes);
  }
  // Provisional next_obs frames of the newest transitions (no later obs shares them yet).
  for (uint64_t id = first_unshared_id(); id < total_; ++id) {
    const int64_t slot = slot_of(id);
    if (inline_frames()) {
      out.bytes(inline_next_obs(slot), bytes);
    } else if (record(slot).next_frame < num_frames_) {
      out.bytes(frame_ptr(record(slot).next_frame), bytes);
    }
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
  for (int64_t slot = 0; slot < size_; ++slot) {  // a slot never filled has no record
    const size_t i = static_cast<size_t>(slot);
    Slot& loaded = inline_frames() ? record(slot) : *new (&record(slot)) Slot{};
    loaded.next_frame = static_cast<int32_t>(next_frame[i]);
    loaded.action = actions[i];
    loaded.reward = rewards[i];
    loaded.terminated = terminated[i];
    loaded.truncated = truncated[i];
  }
  // The ring frames the checkpoint holds: into the frame ring, or, with inline frames, into a
  // temporary one that the records then copy their obs and next_obs from.
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  std::vector<uint8_t> staged(inline_frames() ? static_cast<size_t>(num_frames_) * bytes : 0);
  auto frame_at = [&](int64_t frame) {
    return inline_frames() ? staged.data() + static_cast<size_t>(frame) * bytes : ring_frame(frame);
  };
  const uint64_t frames = static_cast<uint64_t>(num_frames_);
  for (uint64_t id = oldest_id(); id < total_; ++id) in.bytes(frame_at(static_cast<int64_t>(id % frames)), bytes);
  for (uint64_t id = first_unshared_id(); id < total_; ++id) {
    const int64_t frame = next_frame[static_cast<size_t>(slot_of(id))];
    if (frame < num_frames_) in.bytes(frame_at(frame), bytes);
  }
  if (!inline_frames()) {
    pool_ = std::move(pool);
    free_pool_frames_ = std::move(free_pool_frames);
    pooled_in_use_ = pooled_in_use;
    return;
  }
  for (uint64_t id = oldest_id(); id < total_; ++id) {
    const int64_t slot = slot_of(id);
    const int64_t next = next_frame[static_cast<size_t>(slot)];
    std::memcpy(inline_obs(slot), frame_at(static_cast<int64_t>(id % frames)), bytes);
    std::memcpy(inline_next_obs(slot), next < num_frames_ ? frame_at(next) : pool.data() + (next - num_frames_) * frame_bytes_,
                bytes);
  }
}

int64_t TransitionRing::observation_bytes() const {
  if (inline_frames()) return capacity_ * 2 * kInlineFrameBytes;
  return num_frames_ * frame_bytes_ + static_cast<int64_t>(pool_.capacity());
}

}  // namespace replaycore
