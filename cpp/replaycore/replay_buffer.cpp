#include "replay_buffer.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "n_step.hpp"
#include "options.hpp"
#include "topological_index.hpp"

namespace replaycore {

namespace {
using Lock = std::lock_guard<std::mutex>;

int64_t element_count(const std::vector<int64_t>& shape) {
  int64_t n = 1;
  for (const int64_t dim : shape) n *= dim;
  return n;
}

// The ring's frame stacking: the whole observation's, or with dict observations the stacked
// column's (first in the packed frame), the other columns carried beside its frames.
FrameStack frame_stack_of(const ReplayConfig& c) {
  if (c.stack_column < 0) return FrameStack{c.frame_stack, c.frame_axis, static_cast<int64_t>(itemsize(c.dtype))};
  const ObsColumn& column = c.obs_columns[static_cast<size_t>(c.stack_column)];
  return FrameStack{c.frame_stack, c.frame_axis, static_cast<int64_t>(itemsize(column.dtype)),
                    packed_bytes(c.obs_columns) - column.bytes()};
}

}  // namespace

ReplayBuffer::ReplayBuffer(const ReplayConfig& config, std::shared_ptr<StateEncoder> encoder)
    : config_((check_config(config, encoder != nullptr), config)),
      spec_(sampler_spec(config.sampler)),
      encoder_(std::move(encoder)),
      frame_bytes_(element_count(config.obs_shape) * static_cast<int64_t>(itemsize(config.dtype))),
      ring_(config.capacity, frame_bytes_, config.num_envs, action_bytes(config), frame_stack_of(config)),
      extras_(config.capacity, packed_bytes(config.extra_columns)),
      rng_(config.seed) {
  if (encoder_ && !config.obs_columns.empty()) {
    key_input_ = std::make_unique<StateKeyInput>(config.obs_columns, config.state_columns, config.stack_column);
  }
  if (encoder_) {
    encoder_->bind_features(key_input_ ? key_input_->features() : element_count(config.obs_shape));
    states_ = std::make_unique<StateIndex>(ring_);
    parts_.push_back(states_.get());
  }
  sampler_ = spec_.make(config_, ring_);
  parts_.insert(parts_.end(), sampler_->parts().begin(), sampler_->parts().end());
}

int64_t ReplayBuffer::size() const {
  Lock lock(mutex_);
  return ring_.size();
}

void ReplayBuffer::add(int64_t count, const uint8_t* obs, const uint8_t* next_obs, const uint8_t* actions,
                       const float* rewards, const bool* terminated, const bool* truncated, const uint8_t* extra) {
  if (count <= 0) return;
  if (!extras_.empty() && extra == nullptr) {
    throw std::invalid_argument(
        "extra: expected the extra columns of each transition (this buffer has extra_spec), "
        "got none");
  }
  Lock lock(mutex_);
  const size_t n = static_cast<size_t>(count);
  key_scratch_.assign(n, 0);
  next_key_scratch_.assign(n, 0);
  if (encoder_) encode_keys(obs, count, key_scratch_.data());  // the whole batch in one call
  if (spec_.needs_next_state_keys) encode_keys(next_obs, count, next_key_scratch_.data());
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  const size_t action_bytes = static_cast<size_t>(ring_.action_bytes());
  for (size_t i = 0; i < n; ++i) {
    if (ring_.full()) {
      const int64_t oldest = ring_.oldest_slot();
      for (IndexPart* part : parts_) part->evict(oldest);
      if (episodes_) episodes_->evict(ring_);
    }
    const uint64_t index = ring_.append(obs + i * bytes, next_obs + i * bytes, actions + i * action_bytes, rewards[i],
                                        terminated[i], truncated ? truncated[i] : false);
    const int64_t slot = ring_.live_slot(index);
    ring_.reset_replays(slot);
    if (!extras_.empty()) extras_.write(slot, extra + i * static_cast<size_t>(extras_.row_bytes()));
    if (episodes_) episodes_->append(ring_, index);
    const NewTransition added{slot, key_scratch_[i], next_key_scratch_[i]};
    for (IndexPart* part : parts_) part->insert(added);
  }
}

void ReplayBuffer::encode_keys(const uint8_t* frames, int64_t count, uint64_t* keys) {
  if (!key_input_) {
    encoder_->encode(frames, config_.dtype, count, keys);
    return;
  }
  if (key_input_->is_packed_frame()) {  // every column, one dtype: the packed frames are the inputs
    encoder_->encode(frames, key_input_->dtype(), count, keys);
    return;
  }
  key_input_->gather(frames, count, frame_bytes_, key_input_scratch_);
  encoder_->encode(key_input_scratch_.data(), key_input_->dtype(), count, keys);
}

void ReplayBuffer::sample(int64_t count, const SampleOutput& out) {
  if (count <= 0) throw std::invalid_argument("batch_size: expected a positive integer, got " + std::to_string(count));
  Lock lock(mutex_);
  sample_locked(count, out);
}

void ReplayBuffer::sample_locked(int64_t count, const SampleOutput& out) {
  if (ring_.size() == 0) throw std::invalid_argument("cannot sample from an empty buffer; add transitions first");
  sampler_->draw(DrawInputs{ring_, rng_, states_.get(), config_.beta}, count, out.indices, out.weights);
  // The indices' slots, once; the replay counters live in the slot records the gather reads.
  slot_scratch_.resize(static_cast<size_t>(count));
  for (int64_t i = 0; i < count; ++i) slot_scratch_[static_cast<size_t>(i)] = ring_.live_slot(out.indices[i]);
  if (out.extra && !extras_.empty()) extras_.gather(ring_, out.indices, count, out.extra);
  if (config_.n_step == 1) {
    ring_.gather(out.indices, count, out.obs, out.next_obs, out.actions, out.rewards, out.terminated, nullptr);
    if (out.discounts) std::fill(out.discounts, out.discounts + count, static_cast<float>(config_.gamma));
  } else {
    // The windows' scalars first, then the drawn transitions' obs and the windows' last next_obs.
    last_scratch_.resize(static_cast<size_t>(count));
    n_step_returns(ring_, config_.n_step, config_.gamma, count, out.indices, out.rewards, out.terminated, out.discounts,
                   last_scratch_.data());
    ring_.gather(out.indices, count, out.obs, nullptr, out.actions, nullptr, nullptr, nullptr);
    if (out.next_obs)
      ring_.gather(last_scratch_.data(), count, nullptr, out.next_obs, nullptr, nullptr, nullptr, nullptr);
  }
  // Only the transition counters: state and state-action counts derive from them (KeyIndex).
  for (int64_t i = 0; i < count; ++i) ring_.count_replay(slot_scratch_[static_cast<size_t>(i)]);
}

const EpisodeIndex& ReplayBuffer::episode_index() {
  if (!episodes_) episodes_ = std::make_unique<EpisodeIndex>(ring_);
  return *episodes_;
}

void ReplayBuffer::sample_with_goals(int64_t count, const SampleOutput& out, GoalStrategy strategy,
                                     int64_t relabel_count, int64_t* goals, uint8_t* goal_next_obs) {
  if (count <= 0) throw std::invalid_argument("batch_size: expected a positive integer, got " + std::to_string(count));
  if (relabel_count < 0 || relabel_count > count) {
    throw std::invalid_argument("relabel_count: expected an integer in [0, " + std::to_string(count) + "], got " +
                                std::to_string(relabel_count));
  }
  if (config_.n_step != 1) {
    throw std::invalid_argument("n_step: hindsight relabeling recomputes one-step rewards; expected n_step=1, got " +
                                std::to_string(config_.n_step));
  }
  Lock lock(mutex_);
  if (ring_.size() == 0) throw std::invalid_argument("cannot sample from an empty buffer; add transitions first");
  const EpisodeIndex& episodes = episode_index();
  sample_locked(count, out);
  draw_goals(ring_, episodes, rng_, strategy, count, out.indices, relabel_count, goals, goal_rows_scratch_);
  if (goal_next_obs) {
    goal_read_scratch_.resize(static_cast<size_t>(count));
    for (int64_t i = 0; i < count; ++i) {
      goal_read_scratch_[static_cast<size_t>(i)] = goals[i] >= 0 ? static_cast<uint64_t>(goals[i]) : out.indices[i];
    }
    ring_.gather(goal_read_scratch_.data(), count, nullptr, goal_next_obs, nullptr, nullptr, nullptr, nullptr);
  }
}

namespace {
// `base` + `offset` elements, or null for a null output.
template <typename T>
T* row_at(T* base, int64_t offset) {
  return base ? base + offset : nullptr;
}
template <typename T>
void zero_rows(T* base, int64_t from, int64_t to, int64_t width) {
  if (base) std::fill(base + from * width, base + to * width, T{});
}
}  // namespace

void ReplayBuffer::draw_whole_starts(const EpisodeIndex& episodes, int64_t count, int64_t steps, uint64_t* starts,
                                     float* weights) {
  const Rng::State before = rng_.state();
  candidate_starts_.resize(static_cast<size_t>(count));
  candidate_weights_.resize(static_cast<size_t>(count));
  const int64_t bound = count * kWholeSequenceDraws;
  int64_t filled = 0;
  int64_t drawn = 0;
  while (filled < count) {
    if (drawn >= bound) {
      rng_.set_state(before);  // nothing drawn, nothing counted
      throw std::invalid_argument(
          "pad: no start fits a whole sequence of " + std::to_string(steps) +
          " steps (burn_in + length) inside its episode in " + std::to_string(drawn) + " draws (" +
          std::to_string(filled) + " of " + std::to_string(count) +
          " rows found one); sample shorter sequences, or pad=True to pad and mask at episode ends");
    }
    const int64_t wanted = count - filled;
    sampler_->draw(DrawInputs{ring_, rng_, states_.get(), config_.beta}, wanted, candidate_starts_.data(),
                   candidate_weights_.data());
    drawn += wanted;
    for (int64_t i = 0; i < wanted; ++i) {
      if (!whole_window(ring_, episodes, candidate_starts_[static_cast<size_t>(i)], steps)) continue;
      starts[filled] = candidate_starts_[static_cast<size_t>(i)];
      weights[filled] = candidate_weights_[static_cast<size_t>(i)];
      ++filled;
    }
  }
}

void ReplayBuffer::sample_sequences(int64_t count, int64_t length, int64_t burn_in, const SequenceOutput& out,
                                    bool pad) {
  if (count <= 0) throw std::invalid_argument("batch_size: expected a positive integer, got " + std::to_string(count));
  if (length < 1) throw std::invalid_argument("length: expected an integer >= 1, got " + std::to_string(length));
  if (burn_in < 0) throw std::invalid_argument("burn_in: expected an integer >= 0, got " + std::to_string(burn_in));
  if (spec_.sequences_refusal) {
    throw std::invalid_argument(std::string("sampler: ") + spec_.sequences_refusal + "; use another sampler");
  }
  if (burn_in > config_.capacity || length > config_.capacity - burn_in) {
    throw std::invalid_argument("length: expected burn_in + length <= capacity (" + std::to_string(config_.capacity) +
                                "), got burn_in=" + std::to_string(burn_in) + ", length=" + std::to_string(length));
  }
  const int64_t steps = burn_in + length;
  Lock lock(mutex_);
  if (ring_.size() == 0) throw std::invalid_argument("cannot sample from an empty buffer; add transitions first");
  const EpisodeIndex& episodes = episode_index();
  std::vector<uint64_t> own_starts;
  std::vector<float> own_weights;
  uint64_t* starts = out.starts;
  float* weights = out.weights;
  if (!starts) {
    own_starts.resize(static_cast<size_t>(count));
    starts = own_starts.data();
  }
  if (!weights) {
    own_weights.resize(static_cast<size_t>(count));
    weights = own_weights.data();
  }
  if (pad) {
    sampler_->draw(DrawInputs{ring_, rng_, states_.get(), config_.beta}, count, starts, weights);
  } else {
    draw_whole_starts(episodes, count, steps, starts, weights);
  }
  sequence_steps_.resize(static_cast<size_t>(count * steps));
  sequence_valid_.resize(static_cast<size_t>(count));
  sequence_windows(ring_, episodes, count, steps, starts, sequence_steps_.data(), out.mask, sequence_valid_.data());
  const int64_t frame = frame_bytes_;
  const int64_t action = ring_.action_bytes();
  const int64_t extra = extras_.row_bytes();
  for (int64_t row = 0; row < count; ++row) {
    const int64_t at = row * steps;
    const int64_t valid = sequence_valid_[static_cast<size_t>(row)];
    ring_.gather(sequence_steps_.data() + at, valid, row_at(out.obs, at * frame), row_at(out.next_obs, at * frame),
                 row_at(out.actions, at * action), row_at(out.rewards, at), row_at(out.terminated, at),
                 row_at(out.truncated, at));
    if (out.extra && extra > 0) extras_.gather(ring_, sequence_steps_.data() + at, valid, out.extra + at * extra);
    // The masked steps: zeros.
    zero_rows(out.obs, at + valid, at + steps, frame);
    zero_rows(out.next_obs, at + valid, at + steps, frame);
    zero_rows(out.actions, at + valid, at + steps, action);
    zero_rows(out.rewards, at + valid, at + steps, 1);
    zero_rows(out.terminated, at + valid, at + steps, 1);
    zero_rows(out.truncated, at + valid, at + steps, 1);
    zero_rows(out.extra, at + valid, at + steps, extra);
    for (int64_t k = 0; k < valid; ++k)
      ring_.count_replay(ring_.live_slot(sequence_steps_[static_cast<size_t>(at + k)]));
  }
}

void ReplayBuffer::episodes(int64_t count, const uint64_t* indices, uint64_t* first, uint64_t* last, bool* finished) {
  Lock lock(mutex_);
  check_live(count, indices);
  const EpisodeIndex& episodes = episode_index();
  for (int64_t i = 0; i < count; ++i) {
    const uint64_t end = episodes.last(ring_, indices[i]);
    if (first) first[i] = episodes.first(ring_, indices[i]);
    if (last) last[i] = end;
    if (finished) finished[i] = EpisodeIndex::finished(ring_, end);
  }
}

int64_t ReplayBuffer::truncate_episodes() {
  Lock lock(mutex_);
  const uint64_t total = ring_.total_added();
  const uint64_t envs = static_cast<uint64_t>(ring_.num_envs());
  int64_t closed = 0;
  // The newest transitions of the streams: the last num_envs indices (those that are live).
  for (uint64_t index = total >= envs ? total - envs : 0; index < total; ++index) {
    if (!ring_.is_live(index) || EpisodeIndex::finished(ring_, index)) continue;
    ring_.set_truncated(index);
    if (episodes_) episodes_->close(static_cast<int64_t>(index % envs));
    ++closed;
  }
  return closed;
}

void ReplayBuffer::read(int64_t count, const uint64_t* indices, uint8_t* obs, uint8_t* next_obs, uint8_t* actions,
                        float* rewards, bool* terminated, bool* truncated, uint8_t* extra) const {
  Lock lock(mutex_);
  check_live(count, indices);
  ring_.gather(indices, count, obs, next_obs, actions, rewards, terminated, truncated);
  if (extra && !extras_.empty()) extras_.gather(ring_, indices, count, extra);
}

void ReplayBuffer::check_live(int64_t count, const uint64_t* indices) const {
  for (int64_t i = 0; i < count; ++i) {
    if (!ring_.is_live(indices[i])) {
      throw std::invalid_argument("index " + std::to_string(indices[i]) + " (position " + std::to_string(i) +
                                  ") is not a live transition; live indices are [" +
                                  std::to_string(ring_.oldest_index()) + ", " + std::to_string(ring_.total_added()) +
                                  ")");
    }
  }
}

void ReplayBuffer::update_priorities(int64_t count, const uint64_t* indices, const double* td_errors) {
  Lock lock(mutex_);
  check_live(count, indices);
  for (int64_t i = 0; i < count; ++i) {
    if (!std::isfinite(td_errors[i])) {
      throw std::invalid_argument("td_error must be finite, got " + std::to_string(td_errors[i]) + " at position " +
                                  std::to_string(i));
    }
  }
  sampler_->update_priorities(count, indices, td_errors);
}

ReplayConfig ReplayBuffer::current_config() const {
  Lock lock(mutex_);
  return config_;
}

double ReplayBuffer::beta() const {
  Lock lock(mutex_);
  return config_.beta;
}

void ReplayBuffer::set_beta(double beta) {
  check_option(option_spec("beta"), beta, config_.capacity);  // config_.capacity never changes
  Lock lock(mutex_);
  config_.beta = beta;
}

double ReplayBuffer::max_priority() const {
  Lock lock(mutex_);
  return sampler_->max_priority();
}

void ReplayBuffer::priorities(int64_t count, const uint64_t* indices, double* out) const {
  Lock lock(mutex_);
  if (!sampler_->has_priorities()) throw std::invalid_argument("this buffer keeps no priorities");
  check_live(count, indices);
  for (int64_t i = 0; i < count; ++i) out[i] = sampler_->priority(ring_.slot_of(indices[i]));
}

void ReplayBuffer::require_encoder(const char* what) const {
  if (!encoder_) {
    throw std::invalid_argument(std::string(what) +
                                " needs state keys, but this buffer keeps none (it has no state encoder)");
  }
}

int64_t ReplayBuffer::num_states() const {
  Lock lock(mutex_);
  require_encoder("num_states");
  return states_->states().num_keys();
}

int64_t ReplayBuffer::num_state_actions() const {
  Lock lock(mutex_);
  require_encoder("num_state_actions");
  return states_->state_actions().num_keys();
}

int64_t ReplayBuffer::num_terminal_states() const {
  Lock lock(mutex_);
  const TopologicalIndex* topology = sampler_->topology();
  return topology ? topology->num_terminal_states() : 0;
}

int64_t ReplayBuffer::graph_nodes() const {
  Lock lock(mutex_);
  const TopologicalIndex* topology = sampler_->topology();
  return topology ? topology->graph_nodes() : 0;
}

int64_t ReplayBuffer::graph_edges() const {
  Lock lock(mutex_);
  const TopologicalIndex* topology = sampler_->topology();
  return topology ? topology->graph_edges() : 0;
}

uint64_t ReplayBuffer::oldest_index() const {
  Lock lock(mutex_);
  return ring_.oldest_index();
}

uint64_t ReplayBuffer::total_added() const {
  Lock lock(mutex_);
  return ring_.total_added();
}

int64_t ReplayBuffer::pooled_frames() const {
  Lock lock(mutex_);
  return ring_.pooled_frames();
}

int64_t ReplayBuffer::stored_frames() const {
  Lock lock(mutex_);
  return ring_.stored_frames();
}

int64_t ReplayBuffer::nbytes() const {
  Lock lock(mutex_);
  return ring_.nbytes() + extras_.nbytes();
}

int64_t ReplayBuffer::observation_bytes() const {
  Lock lock(mutex_);
  return ring_.observation_bytes();
}

const KeyIndex& ReplayBuffer::index_for(CountKind kind) const {
  require_encoder(kind == CountKind::state ? "state counts" : "state-action counts");
  return kind == CountKind::state ? states_->states() : states_->state_actions();
}

int64_t ReplayBuffer::count_entries(CountKind kind) const {
  Lock lock(mutex_);
  if (kind == CountKind::transition) return ring_.size();
  return index_for(kind).num_keys();
}

void ReplayBuffer::copy_replay_counts(CountKind kind, int64_t* out) const {
  Lock lock(mutex_);
  if (kind == CountKind::transition) {
    const uint64_t oldest = ring_.oldest_index();
    for (int64_t i = 0; i < ring_.size(); ++i) {
      out[i] = ring_.replays(ring_.slot_of(oldest + static_cast<uint64_t>(i)));
    }
    return;
  }
  index_for(kind).copy_replay_counts(out, [this](int64_t slot) { return ring_.replays(slot); });
}

void ReplayBuffer::copy_keys(CountKind kind, uint64_t* out) const {
  Lock lock(mutex_);
  if (kind == CountKind::transition) {
    const uint64_t oldest = ring_.oldest_index();
    for (int64_t i = 0; i < ring_.size(); ++i) out[i] = oldest + static_cast<uint64_t>(i);
    return;
  }
  index_for(kind).copy_keys(out);
}

void ReplayBuffer::state_keys(int64_t count, const uint64_t* indices, uint64_t* out) const {
  Lock lock(mutex_);
  require_encoder("state_keys");
  check_live(count, indices);
  for (int64_t i = 0; i < count; ++i) out[i] = states_->states().key_of_slot(ring_.slot_of(indices[i]));
}

Rng::State ReplayBuffer::rng_state() const {
  Lock lock(mutex_);
  return rng_.state();
}

}  // namespace replaycore
