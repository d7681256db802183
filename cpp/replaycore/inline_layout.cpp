#include "inline_layout.hpp"

#include <algorithm>
#include <cstring>

#include "huge_pages.hpp"
#include "prefetch.hpp"

namespace replaycore {

namespace {
constexpr int64_t kGatherChunk = 16;  // lines requested before a chunk is copied
}  // namespace

InlineLayout::InlineLayout(int64_t capacity, int64_t frame_bytes) : frame_bytes_(frame_bytes) {
  const size_t bytes = static_cast<size_t>(capacity) * sizeof(Line);
  lines_ = allocate_aligned(bytes);
  advise_huge_pages(lines_.get(), bytes);  // before the lines are first written
  for (int64_t slot = 0; slot < capacity; ++slot) new (&line(slot)) Line{};
}

TransitionRecord& InlineLayout::append(int64_t slot, const uint8_t* obs, const uint8_t* next_obs) {
  Line& written = line(slot);
  std::memcpy(written.obs, obs, static_cast<size_t>(frame_bytes_));
  std::memcpy(written.next_obs, next_obs, static_cast<size_t>(frame_bytes_));
  return written.record;
}

void InlineLayout::gather(const RingPositions& at, const uint64_t* indices, int64_t count, uint8_t* obs,
                          uint8_t* next_obs, uint8_t* actions, size_t action_bytes, float* rewards, bool* terminated,
                          bool* truncated) const {
  // One line per transition: request a chunk's lines, then copy.
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  const Line* lines[kGatherChunk];
  for (int64_t start = 0; start < count; start += kGatherChunk) {
    const int64_t n = std::min(count - start, kGatherChunk);
    for (int64_t i = 0; i < n; ++i) {
      lines[i] = &line(at.live_slot(indices[start + i]));
      prefetch(lines[i]);
    }
    for (int64_t i = 0; i < n; ++i) {
      const size_t row = static_cast<size_t>(start + i);
      if (obs) std::memcpy(obs + row * bytes, lines[i]->obs, bytes);
      if (next_obs) std::memcpy(next_obs + row * bytes, lines[i]->next_obs, bytes);
      copy_scalars(lines[i]->record, row, actions, action_bytes, rewards, terminated, truncated);
    }
  }
}

void InlineLayout::prefetch_slot(int64_t slot) const { prefetch_once(&line(slot)); }

InlineLayout::FrameImage InlineLayout::frame_image(const RingPositions& at) const {
  // A frame ring shares the provisional frame of a live transition's next_obs with its
  // stream's successor (index + num_envs) when the successor's obs equals it, and otherwise has
  // moved that next_obs to the pool; a transition whose successor is not added yet keeps the
  // provisional frame.
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  const uint64_t envs = static_cast<uint64_t>(at.num_envs);
  FrameImage image;
  image.next_frame.assign(static_cast<size_t>(at.capacity), 0);
  for (uint64_t index = at.oldest_index(); index < at.total; ++index) {
    const int64_t slot = at.slot_of(index);
    const uint64_t successor = index + envs;
    if (successor < at.total && std::memcmp(obs(at.slot_of(successor)), next_obs(slot), bytes) != 0) {
      image.next_frame[static_cast<size_t>(slot)] = at.num_frames + static_cast<int64_t>(image.pool.size() / bytes);
      image.pool.insert(image.pool.end(), next_obs(slot), next_obs(slot) + bytes);
    } else {
      image.next_frame[static_cast<size_t>(slot)] = at.provisional_frame(static_cast<int64_t>(index % at.num_frames));
    }
  }
  return image;
}

void InlineLayout::load_observations(const RingPositions& at, const std::vector<int64_t>& next_frame,
                                     const std::vector<uint8_t>& ring_frames, const std::vector<uint8_t>& pool) {
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  auto frame_at = [&](int64_t frame) -> const uint8_t* {
    return frame < at.num_frames ? ring_frames.data() + static_cast<size_t>(frame) * bytes
                                 : pool.data() + static_cast<size_t>(frame - at.num_frames) * bytes;
  };
  for (uint64_t index = at.oldest_index(); index < at.total; ++index) {
    const int64_t slot = at.slot_of(index);
    std::memcpy(line(slot).obs, frame_at(static_cast<int64_t>(index % static_cast<uint64_t>(at.num_frames))), bytes);
    std::memcpy(line(slot).next_obs, frame_at(next_frame[static_cast<size_t>(slot)]), bytes);
  }
}

}  // namespace replaycore
