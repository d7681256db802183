#pragma once
// A replay buffer: the transition ring plus the indices one sampling strategy needs,
// the replay counters and a seeded RNG.
//
// Samplers (thesis Definitions 4.1-4.4, sections 5.1-5.2; TER after Hong et al., 2021):
//   uniform               UER: uniform over live transitions.
//   prioritized           PER: P(i) = p_i^alpha / sum_k p_k^alpha, stratified over a sum tree.
//   topological           TER: backward sweep from terminal states, a fraction mixed from PER
//                         or uniform.
//   uniform_state         USR: uniform over live state keys, then over that key's transitions.
//   uniform_state_action  USAR: the same over (state key, action).
//
// Invariant after every call: the indices hold exactly the live transitions (eviction is
// eager): the state index's keys are the distinct state keys among live transitions, the sum
// tree's set leaves are the live slots, the graph's edges and the terminal set are those of
// the live transitions.
//
// Thread safety: every public method takes the buffer's mutex, so one thread may add while
// another samples. sample() draws and gathers under one lock, so the data it returns is
// always that of the ids it returns.
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <vector>

#include "key_index.hpp"
#include "obs_dtype.hpp"
#include "reverse_graph.hpp"
#include "rng.hpp"
#include "serialization.hpp"
#include "state_encoder.hpp"
#include "sum_tree.hpp"
#include "topological_search.hpp"
#include "transition_ring.hpp"

namespace replaycore {

enum class SamplerKind { uniform, prioritized, topological, uniform_state, uniform_state_action };
enum class MixWith { prioritized, uniform };
enum class CountKind { transition, state, state_action };

struct ReplayConfig {
  SamplerKind sampler = SamplerKind::uniform;
  int64_t capacity = 0;
  std::vector<int64_t> obs_shape;  // one observation; its product is the element count
  ObsDtype dtype = ObsDtype::uint8;
  int64_t num_envs = 1;  // interleaved streams, for observation sharing
  uint64_t seed = 0;
  // PER, and TER's mixed part when mix_with == prioritized.
  double alpha = 0.6;
  double beta = 0.4;
  double eps = 1e-6;
  // TER.
  double mix_ratio = 0.5;
  MixWith mix_with = MixWith::prioritized;
  int n_initial = 8;
  int max_predecessors = 1;
};

// Caller-owned outputs of one sample() call; each array holds `count` rows.
struct SampleOutput {
  uint64_t* ids = nullptr;
  float* weights = nullptr;
  uint8_t* obs = nullptr;
  uint8_t* next_obs = nullptr;
  int64_t* actions = nullptr;
  float* rewards = nullptr;
  bool* terminated = nullptr;
};

class ReplayBuffer {
 public:
  // `encoder` may be null only for the uniform and prioritized samplers (then no state or
  // state-action counts are kept). Throws std::invalid_argument on a bad configuration.
  ReplayBuffer(const ReplayConfig& config, std::shared_ptr<StateEncoder> encoder);

  const ReplayConfig& config() const { return config_; }
  const std::shared_ptr<StateEncoder>& encoder() const { return encoder_; }
  int64_t size() const;
  int64_t capacity() const { return config_.capacity; }
  int64_t frame_bytes() const { return frame_bytes_; }

  // Adds `count` transitions in order. Inputs are c-contiguous: obs and next_obs hold `count`
  // frames; truncated may be null (all false). O(count * (frame bytes + encoding)).
  void add(int64_t count, const uint8_t* obs, const uint8_t* next_obs, const int64_t* actions, const float* rewards,
           const bool* terminated, const bool* truncated);

  // Draws `count` >= 1 transitions, gathers them into `out` and records their replays.
  // Throws std::invalid_argument when the buffer is empty. O(count * frame bytes), plus
  // O(count log n) for the prioritized parts.
  void sample(int64_t count, const SampleOutput& out);

  // Copies live transitions by id (any output may be null); throws for an id not live.
  void read(int64_t count, const uint64_t* ids, uint8_t* obs, uint8_t* next_obs, int64_t* actions, float* rewards,
            bool* terminated, bool* truncated) const;

  // p_i = |td_i| + eps for each id. Checks every entry first (live id, finite error) and throws
  // std::invalid_argument without changing anything when one is bad. A no-op for samplers
  // without priorities. O(count log n).
  void update_priorities(int64_t count, const uint64_t* ids, const double* td_errors);

  double beta() const;
  void set_beta(double beta);
  bool has_priorities() const { return tree_ != nullptr; }
  double max_priority() const;
  // Raw priorities p_i of live ids (requires has_priorities()).
  void priorities(int64_t count, const uint64_t* ids, double* out) const;

  int64_t num_states() const;
  int64_t num_state_actions() const;
  int64_t num_terminal_states() const;
  int64_t graph_nodes() const;
  int64_t graph_edges() const;
  uint64_t oldest_id() const;
  uint64_t total_added() const;
  int64_t pooled_frames() const;
  int64_t observation_bytes() const;

  // Replay counters: one per live transition (oldest first), live state key or live
  // (state, action) key (in the index's internal order, aligned with keys()).
  int64_t count_entries(CountKind kind) const;
  void copy_replay_counts(CountKind kind, int64_t* out) const;
  void copy_keys(CountKind kind, uint64_t* out) const;
  // State keys of live ids (requires an encoder).
  void state_keys(int64_t count, const uint64_t* ids, uint64_t* out) const;
  // Throws std::invalid_argument naming the first id that is not live.
  void check_live(int64_t count, const uint64_t* ids) const;

  Rng::State rng_state() const;

  // Checkpoints (format in serialization.hpp): the configuration, the encoder's settings,
  // the live transitions, every index, the search state, the counters and the RNG, so the
  // samples after a load equal those without the save. Streaming: O(checkpoint bytes) time,
  // O(1) extra memory for a file sink. load throws std::invalid_argument on any bad input.
  // `open_sink(total_bytes)` is called under the same lock as the write, once the size is
  // known, so a sink can be allocated to fit exactly and no add can change the size between.
  void save(const std::function<Sink&(uint64_t total_bytes)>& open_sink) const;
  static std::unique_ptr<ReplayBuffer> load(Source& source);

 private:
  void save_payload(Writer& out) const;
  void load_state(Reader& in);
  void evict_oldest();
  void index_new(uint64_t id, uint64_t state_key, uint64_t next_key);
  void draw_prioritized(int64_t count, uint64_t* ids, float* weights);
  void draw_uniform(int64_t count, uint64_t* ids, float* weights);
  void draw(int64_t count, uint64_t* ids, float* weights);
  void record_replays(int64_t count, const int64_t* slots);
  void require_encoder(const char* what) const;
  // PER's raw priority of a TD error, p = |td_error| + eps.
  double priority_of(double td_error) const { return std::fabs(td_error) + config_.eps; }
  // PER's sum-tree leaf for a raw priority p: p^alpha (callers check it against kMaxLeaf).
  double priority_leaf(double priority) const { return std::pow(priority, config_.alpha); }
  const KeyIndex& index_for(CountKind kind) const;

  ReplayConfig config_;
  std::shared_ptr<StateEncoder> encoder_;
  int64_t frame_bytes_;
  TransitionRing ring_;
  Rng rng_;

  std::unique_ptr<KeyIndex> states_;         // slot -> state key
  std::unique_ptr<KeyIndex> state_actions_;  // slot -> hash(state key, action)
  std::unique_ptr<SumTree> tree_;            // p^alpha per slot
  double max_priority_ = 1.0;
  double pow_base_ = -1.0;  // cache: pow_value_ == pow(pow_base_, alpha); -1 never matches
  double pow_value_ = 0.0;
  std::unique_ptr<ReverseGraph> graph_;
  std::unique_ptr<KeyIndex> terminals_;      // terminated slots -> next-state key
  std::unique_ptr<TopologicalSearch> search_;

  std::vector<uint64_t> key_scratch_;
  std::vector<uint64_t> next_key_scratch_;
  std::vector<uint64_t> id_scratch_;
  std::vector<double> mass_scratch_;
  std::vector<double> leaf_scratch_;  // update_priorities: p^alpha per updated slot
  std::vector<int64_t> slot_scratch_;
  mutable std::mutex mutex_;
};

}  // namespace replaycore
