#pragma once
// The scalars of one stored transition, in one 32-byte record, so that gathering a random
// transition reads them with its observation instead of one line per column. Both storage
// layouts (inline_layout.hpp, frame_layout.hpp) keep one record per live transition.
#include <cstdint>
#include <cstring>
#include <memory>
#include <new>

namespace replaycore {

struct TransitionRecord {
  // The action's bytes, zero-padded, when it has at most kRecordActionBytes (a discrete action,
  // a small vector); larger actions live in the ring's side column and this stays 0.
  int64_t action = 0;
  double priority = 0.0;   // PER's raw p, kept here by the priority part (unused by other samplers)
  int32_t next_frame = 0;  // frame layout: where next_obs lives (< F: ring frame; >= F: F + pool frame)
  uint32_t replays = 0;    // times sampled (the buffer's transition replay count), saturating
  float reward = 0.0f;
  uint8_t terminated = 0;
  uint8_t truncated = 0;
};
static_assert(sizeof(TransitionRecord) == 32, "one record is 32 bytes");

constexpr size_t kRecordActionBytes = sizeof(TransitionRecord::action);

// A gathered row's scalar fields (any output may be null). `actions` rows are `action_bytes`
// (at most kRecordActionBytes) apart.
inline void copy_scalars(const TransitionRecord& record, size_t row, uint8_t* actions, size_t action_bytes,
                         float* rewards, bool* terminated, bool* truncated) {
  if (actions) {
    if (action_bytes == kRecordActionBytes) {  // the common case, as one 8-byte store
      std::memcpy(actions + row * kRecordActionBytes, &record.action, kRecordActionBytes);
    } else {
      std::memcpy(actions + row * action_bytes, &record.action, action_bytes);
    }
  }
  if (rewards) rewards[row] = record.reward;
  if (terminated) terminated[row] = record.terminated != 0;
  if (truncated) truncated[row] = record.truncated != 0;
}

// 64-byte aligned storage of a layout's units.
struct AlignedDelete {
  void operator()(uint8_t* p) const { ::operator delete(p, std::align_val_t{64}); }
};
using AlignedBytes = std::unique_ptr<uint8_t[], AlignedDelete>;
inline AlignedBytes allocate_aligned(size_t bytes) {
  return AlignedBytes(static_cast<uint8_t*>(::operator new(bytes, std::align_val_t{64})));
}

}  // namespace replaycore
