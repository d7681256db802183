#pragma once
// The samplers, and the table that names them (kSamplers in samplers.cpp).
//
// Samplers (thesis Definitions 4.1-4.4, sections 5.1-5.2; TER after Hong et al., 2021):
//   uniform               UER: uniform over live transitions.
//   prioritized           PER: P(i) = p_i^alpha / sum_k p_k^alpha, stratified over a sum tree.
//   topological           TER: backward sweep from terminal states, a fraction mixed from PER
//                         or uniform.
//   uniform_state         USR: uniform over live state keys, then over that key's transitions.
//   uniform_state_action  USAR: the same over (state key, action).
//   prioritized_state     PSR: a state key with P(s) = q_s^alpha / sum_u q_u^alpha (q_s: the mean
//                         priority of its transitions), then one of its transitions uniformly
//                         (state_priority_index.hpp).
//
// A Sampler draws a batch of live indices and owns the index parts its draws need (index_part.hpp);
// the buffer tells those parts of every transition that enters or leaves. The state index is
// not a sampler's part: every buffer with an encoder keeps it (for the replay counts), and the
// state samplers read it through DrawInputs.
//
// Adding a sampler: write its part(s) and its Sampler subclass, and add one SamplerSpec row
// (docs/architecture.md walks through it).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "index_part.hpp"
#include "replay_config.hpp"
#include "rng.hpp"
#include "state_index.hpp"
#include "transition_ring.hpp"

namespace replaycore {

class TopologicalIndex;

// What a draw reads besides the sampler's own parts.
struct DrawInputs {
  const TransitionRing& ring;
  Rng& rng;
  const StateIndex* states;  // null when the buffer has no encoder
  double beta;               // the importance-weight exponent, which set_beta changes
};

class Sampler {
 public:
  virtual ~Sampler() = default;

  // Writes `count` >= 1 live indices and their importance weights; requires a non-empty ring.
  virtual void draw(const DrawInputs& in, int64_t count, uint64_t* indices, float* weights) = 0;

  // The parts this sampler keeps, in checkpoint order.
  const std::vector<IndexPart*>& parts() const { return parts_; }

  // Priorities: samplers whose draws follow TD errors say so and take update_priorities;
  // the others keep none (the buffer then checks an update's input and changes nothing).
  virtual bool has_priorities() const { return false; }
  // p_i = |td_i| + eps for live indices with finite errors; checks everything before changing anything.
  virtual void update_priorities(int64_t /*count*/, const uint64_t* /*indices*/, const double* /*td_errors*/) {}
  virtual double priority(int64_t /*slot*/) const { return 0.0; }
  virtual double max_priority() const { return 1.0; }
  virtual void restore_max_priority(double /*value*/) {}

  // TER's graph and terminal set, for their sizes; null for the other samplers.
  virtual const TopologicalIndex* topology() const { return nullptr; }

 protected:
  std::vector<IndexPart*> parts_;
};

// One row per sampler: its kind, its name and what it needs.
struct SamplerSpec {
  SamplerKind kind;
  const char* name;               // the name the bindings and checkpoints' readers use
  bool needs_state_keys;          // draws by state key: a buffer without an encoder is refused
  bool needs_next_state_keys;     // its parts key next_obs as well (TER's reverse graph)
  const char* sequences_refusal;  // why it draws no sequences, or null where it draws them
  std::unique_ptr<Sampler> (*make)(const ReplayConfig& config, TransitionRing& ring);
};

const std::vector<SamplerSpec>& sampler_specs();
const SamplerSpec& sampler_spec(SamplerKind kind);
// The row named `name`, or null.
const SamplerSpec* find_sampler(const std::string& name);

}  // namespace replaycore
