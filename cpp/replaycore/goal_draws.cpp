#include "goal_draws.hpp"

#include <algorithm>
#include <numeric>
#include <utility>

namespace replaycore {

void draw_goals(const TransitionRing& ring, const EpisodeIndex& episodes, Rng& rng, GoalStrategy strategy,
                int64_t count, const uint64_t* indices, int64_t relabel_count, int64_t* goals,
                std::vector<int64_t>& rows) {
  for (int64_t i = 0; i < count; ++i) goals[i] = -1;
  // The relabeled rows: the first relabel_count of a partial shuffle of 0..count-1.
  rows.resize(static_cast<size_t>(count));
  std::iota(rows.begin(), rows.end(), int64_t{0});
  const uint64_t stride = static_cast<uint64_t>(ring.num_envs());
  for (int64_t k = 0; k < relabel_count; ++k) {
    const int64_t pick = k + static_cast<int64_t>(rng.below(static_cast<uint64_t>(count - k)));
    std::swap(rows[static_cast<size_t>(k)], rows[static_cast<size_t>(pick)]);
  }
  // The episode lookups of a chunk of rows are requested before any is read: each is two
  // dependent misses (the row's start, then its head's last), overlapped across the chunk.
  constexpr int64_t kChunk = 32;
  for (int64_t begin = 0; begin < relabel_count; begin += kChunk) {
    const int64_t end = std::min(relabel_count, begin + kChunk);
    for (int64_t k = begin; k < end; ++k) episodes.prefetch_start(ring, indices[rows[static_cast<size_t>(k)]]);
    for (int64_t k = begin; k < end; ++k) episodes.prefetch_last(ring, indices[rows[static_cast<size_t>(k)]]);
    for (int64_t k = begin; k < end; ++k) {
      const int64_t row = rows[static_cast<size_t>(k)];
      const uint64_t t = indices[row];
      const uint64_t last = episodes.last(ring, t);
      uint64_t goal = last;
      if (strategy == GoalStrategy::future) {
        goal = t + rng.below((last - t) / stride + 1) * stride;
      } else if (strategy == GoalStrategy::episode) {
        const uint64_t first = episodes.first(ring, t);
        goal = first + rng.below((last - first) / stride + 1) * stride;
      }
      goals[row] = static_cast<int64_t>(goal);
    }
  }
}

}  // namespace replaycore
