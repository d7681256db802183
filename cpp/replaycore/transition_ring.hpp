#pragma once
// Fixed-capacity FIFO ring of transitions (obs, action, reward, next_obs, terminated,
// truncated). Appending to a full ring evicts the oldest transition. Positions (indices, slots,
// frames) are in ring_positions.hpp.
//
// Actions are opaque bytes of a fixed size: up to kRecordActionBytes in the transition's record
// (a discrete action is read with the record's line), larger ones in a side column by slot.
//
// Storage: one of three layouts behind this one interface. Stacked frames (frame_stack > 1):
//   StackedLayout (stacked_layout.hpp): each distinct frame of the stacks once, by reference.
// Otherwise one of two, chosen by the observation size:
//   InlineLayout (inline_layout.hpp), observations of at most 16 bytes: one 64-byte line per
//     transition holds its record, obs and next_obs (a sample reads one random line);
//   FrameLayout (frame_layout.hpp), larger observations: an observation is stored once when it
//     is the next_obs of its stream's previous step, next to the record of the transition
//     whose obs it is.
// Each public operation dispatches on the layout once. Checkpoints of the inline and frame
// layouts are written in the frame layout's format, so they do not depend on which of the two
// a ring has; the stacked layout writes its frames and references.
// append and gather of one transition: O(frame bytes).
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "frame_layout.hpp"
#include "hashing.hpp"
#include "inline_layout.hpp"
#include "ring_positions.hpp"
#include "serialization.hpp"
#include "stacked_layout.hpp"
#include "transition_record.hpp"

namespace replaycore {

// How observations stack frames: frames per observation (1: they do not), the axis they are
// stacked along (0 or -1) and the bytes of one element; `carried_bytes` at the end of each
// observation do not stack (dict observations' other columns, stacked_layout.hpp).
struct FrameStack {
  int64_t frames = 1;
  int64_t axis = 0;
  int64_t element_bytes = 1;
  int64_t carried_bytes = 0;
};

class TransitionRing {
 public:
  // Frame references (ring frames, then pool frames: < 2 capacity + num_envs) fit int32.
  static constexpr int64_t kMaxCapacity = int64_t{1} << 29;
  static constexpr int64_t kInlineFrameBytes = InlineLayout::kBytes;

  TransitionRing(int64_t capacity, int64_t frame_bytes, int64_t num_envs,
                 int64_t action_bytes = static_cast<int64_t>(kRecordActionBytes), FrameStack stack = FrameStack());

  int64_t capacity() const { return at_.capacity; }
  int64_t size() const { return at_.size; }
  int64_t frame_bytes() const { return frame_bytes_; }
  int64_t num_envs() const { return at_.num_envs; }
  int64_t action_bytes() const { return action_bytes_; }
  bool inline_frames() const { return inline_; }
  bool full() const { return at_.full(); }
  uint64_t total_added() const { return at_.total; }
  uint64_t oldest_index() const { return at_.oldest_index(); }
  bool is_live(uint64_t index) const { return at_.is_live(index); }
  int64_t slot_of(uint64_t index) const { return at_.slot_of(index); }
  // slot_of(index) of a live index without a division.
  int64_t live_slot(uint64_t index) const { return at_.live_slot(index); }
  int64_t oldest_slot() const { return static_cast<int64_t>(at_.oldest_slot); }
  // The live index held in `slot` (requires slot < size()).
  uint64_t index_of_slot(int64_t slot) const { return at_.index_of_slot(slot); }

  // Appends one transition (`action`: action_bytes() bytes) and returns its index.
  uint64_t append(const uint8_t* obs, const uint8_t* next_obs, const uint8_t* action, float reward, bool terminated,
                  bool truncated);

  // Copies the given live transitions into c-contiguous outputs (any pointer may be null).
  // O(count * frame bytes); the cache misses of a chunk of indices are overlapped by prefetching.
  // `actions` rows are action_bytes() apart.
  void gather(const uint64_t* indices, int64_t count, uint8_t* obs, uint8_t* next_obs, uint8_t* actions, float* rewards,
              bool* terminated, bool* truncated) const {
    uint8_t* record_actions = wide_actions() ? nullptr : actions;
    const size_t bytes = static_cast<size_t>(action_bytes_);
    if (stacked_) {
      stacked_layout_.gather(at_, indices, count, obs, next_obs, record_actions, bytes, rewards, terminated, truncated);
    } else if (inline_) {
      inline_layout_.gather(at_, indices, count, obs, next_obs, record_actions, bytes, rewards, terminated, truncated);
    } else {
      frame_layout_.gather(at_, indices, count, obs, next_obs, record_actions, bytes, rewards, terminated, truncated);
    }
    if (wide_actions() && actions) {
      for (int64_t i = 0; i < count; ++i) {
        std::memcpy(actions + static_cast<size_t>(i) * bytes, wide_action(at_.live_slot(indices[i])), bytes);
      }
    }
  }

  // Requests the first lines gather() will read for the live transition in `slot` (a draw's
  // hook calls this while the batch's other draws are still reading). A hint only.
  void prefetch_slot(int64_t slot) const {
    if (stacked_) {
      stacked_layout_.prefetch_slot(slot);
    } else if (inline_) {
      inline_layout_.prefetch_slot(slot);
    } else {
      frame_layout_.prefetch_slot(at_, slot);
    }
  }
  // prefetch_slot as a draw's hook (SumTree::LeafHook, KeyIndex::SlotHook; context: the ring).
  static void prefetch_hook(const void* ring, int64_t slot) {
    static_cast<const TransitionRing*>(ring)->prefetch_slot(slot);
  }

  // The scalars of a live index (reward, flags, action), without its observations.
  const TransitionRecord& record_of(uint64_t index) const {
    if (stacked_) return stacked_layout_.record(at_.live_slot(index));
    return inline_ ? inline_layout_.record(at_.live_slot(index)) : frame_layout_.record_of(at_, index);
  }

  // The slot's action as a 64-bit key: its bytes when they fit the record (distinct actions,
  // distinct keys), else a hash of them.
  uint64_t action_key(int64_t slot) const {
    return wide_actions() ? hash_bytes(wide_action(slot), static_cast<size_t>(action_bytes_), 0)
                          : static_cast<uint64_t>(record(slot).action);
  }
  // Sets a live index's truncated flag (ending its episode where it stands).
  void set_truncated(uint64_t index) { record(at_.live_slot(index)).truncated = 1; }
  float reward(int64_t slot) const { return record(slot).reward; }
  bool terminated(int64_t slot) const { return record(slot).terminated != 0; }
  bool truncated(int64_t slot) const { return record(slot).truncated != 0; }
  // The slot's transition replay counter (kept in its record: sampling touches one line).
  // append() does not reset it; the owner does when it indexes the new transition. It stops
  // at 2^32 - 1 replays rather than wrapping.
  int64_t replays(int64_t slot) const { return record(slot).replays; }
  void count_replay(int64_t slot) {
    uint32_t& replays = record(slot).replays;
    replays += replays != UINT32_MAX ? 1 : 0;
  }
  void reset_replays(int64_t slot) { record(slot).replays = 0; }
  // PER's raw priority of the slot, in its record (update_priorities after a sample finds the
  // line cached).
  double& priority(int64_t slot) { return record(slot).priority; }
  double priority(int64_t slot) const { return record(slot).priority; }
  // The counters (priorities) of every slot, in Writer::vector's format of a
  // std::vector<int64_t> (std::vector<double>).
  void save_replays(Writer& out) const;
  void save_priorities(Writer& out) const;
  // The counters (priorities) read from those vectors, after load(): live slots take theirs.
  void restore_replays(const std::vector<int64_t>& replays);
  void load_priorities(Reader& in);

  // Live transitions and the frames they use, in the frame layout's format; unused frames are
  // not written. O(live bytes); the inline layout also holds the frame format's next_obs
  // references and pool (save) or frames (load) temporarily.
  void save(Writer& out) const;
  void load(Reader& in);  // requires the same capacity, frame size, num_envs, actions and stacking

  // Frames in the overflow pool that live transitions use (episode ends, resets); 0 inline.
  int64_t pooled_frames() const { return inline_ || stacked_ ? 0 : frame_layout_.pooled_frames(); }
  // Distinct frames the stacked layout holds (0 for the other layouts).
  int64_t stored_frames() const { return stacked_ ? stacked_layout_.stored_frames() : 0; }
  // Every byte the ring holds: records, observations and the side column of actions.
  int64_t nbytes() const;
  // Bytes reserved for observations: the frame ring plus the pool's high-water mark, or the
  // inline lines' observation halves.
  int64_t observation_bytes() const {
    if (stacked_) return stacked_layout_.observation_bytes();
    return inline_ ? inline_layout_.observation_bytes(at_.capacity) : frame_layout_.observation_bytes(at_.num_frames);
  }

 private:
  // A live slot's record (slot < size()).
  TransitionRecord& record(int64_t slot) {
    if (stacked_) return stacked_layout_.record(slot);
    return inline_ ? inline_layout_.record(slot) : frame_layout_.record(at_, slot);
  }
  const TransitionRecord& record(int64_t slot) const {
    if (stacked_) return stacked_layout_.record(slot);
    return inline_ ? inline_layout_.record(slot) : frame_layout_.record(at_, slot);
  }
  template <typename T, typename Field>
  void write_column(Writer& out, Field field) const;
  // The scalar columns of a checkpoint (one entry per slot) and the positions it states.
  struct ScalarColumns {
    std::vector<int64_t> actions;
    std::vector<float> rewards;
    std::vector<uint8_t> terminated;
    std::vector<uint8_t> truncated;
    void copy_to(TransitionRecord& record, int64_t slot) const;
  };
  void save_scalars(Writer& out) const;
  ScalarColumns load_scalars(Reader& in) const;  // fails unless each column has capacity entries
  void restore_positions(int64_t size, uint64_t total);
  // The side column of actions larger than a record holds (live slots only), at the end of the
  // ring's section; nothing when actions fit the records.
  void save_wide_actions(Writer& out) const;
  void load_wide_actions(Reader& in);
  bool wide_actions() const { return action_bytes_ > static_cast<int64_t>(kRecordActionBytes); }
  const uint8_t* wide_action(int64_t slot) const { return wide_actions_.data() + slot * action_bytes_; }

  RingPositions at_;
  int64_t frame_bytes_;
  int64_t action_bytes_;
  std::vector<uint8_t> wide_actions_;  // capacity * action_bytes_ when wide_actions(), else empty
  bool stacked_;
  bool inline_;                   // never with stacked_
  StackedLayout stacked_layout_;  // empty unless stacked_
  InlineLayout inline_layout_;    // empty unless inline_
  FrameLayout frame_layout_;      // empty if inline_ or stacked_
};

}  // namespace replaycore
