#pragma once
// Hindsight goals (HER, Andrychowicz et al., 2017): for sampled live transitions, the index of
// a transition of the same episode whose achieved goal (read from its next_obs) becomes the
// new desired goal, drawn with the buffer's RNG by one of SB3's strategies:
//   future   uniform over t, t + K, ..., last(t): the transition itself up to its episode's
//            last index so far (inclusive of t, as SB3's);
//   final    last(t);
//   episode  uniform over first(t), ..., last(t): the whole live episode.
// first/last are the episode index's (episode_index.hpp): an episode partly evicted starts at
// its oldest live transition, and an episode in progress ends at its stream's newest
// transition, so no goal lies beyond what has been added.
//
// Which rows are relabeled: exactly `relabel_count` of the `count` rows, a uniformly random
// subset (partial Fisher-Yates over the rows), so a sampler whose rows come in an order
// (PER's stratified segments) relabels none of them preferentially. The others keep their
// stored goal (goal index -1). The rows are picked first, then their goals drawn in row-pick
// order. O(count) RNG calls and O(1) index queries a row.
#include <cstdint>
#include <vector>

#include "episode_index.hpp"
#include "rng.hpp"
#include "transition_ring.hpp"

namespace replaycore {

enum class GoalStrategy { future = 0, final = 1, episode = 2 };

// Writes goals[i]: the goal index of row i, or -1 for a row not relabeled. Requires live
// indices and 0 <= relabel_count <= count; `rows` is scratch.
void draw_goals(const TransitionRing& ring, const EpisodeIndex& episodes, Rng& rng, GoalStrategy strategy,
                int64_t count, const uint64_t* indices, int64_t relabel_count, int64_t* goals,
                std::vector<int64_t>& rows);

}  // namespace replaycore
