#include "replay_buffer.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "exact_hash.hpp"
#include "hashing.hpp"
#include "prefetch.hpp"
#include "huge_pages.hpp"
#include "random_projection.hpp"

namespace replaycore {

namespace {
using Lock = std::lock_guard<std::mutex>;

int64_t element_count(const std::vector<int64_t>& shape) {
  int64_t n = 1;
  for (const int64_t dim : shape) n *= dim;
  return n;
}

// A draw's hook (SumTree::LeafHook, KeyIndex::SlotHook): requests the lines the gather will
// read for `slot`, so they arrive while the other draws of the batch finish.
void prefetch_transition(const void* ring, int64_t slot) {
  static_cast<const TransitionRing*>(ring)->prefetch_slot(slot);
}

uint64_t state_action_key(uint64_t state_key, int64_t action) {
  return hash_combine(state_key, static_cast<uint64_t>(action));
}

void check_config(const ReplayConfig& c, bool has_encoder) {
  auto fail = [](const std::string& message) { throw std::invalid_argument(message); };
  if (c.capacity <= 0 || c.capacity > TransitionRing::kMaxCapacity) {
    fail("capacity: expected an integer in [1, " + std::to_string(TransitionRing::kMaxCapacity) +
         "] (frame references are 32-bit), got " + std::to_string(c.capacity));
  }
  if (c.obs_shape.empty()) fail("obs_shape must have at least one dimension");
  for (const int64_t dim : c.obs_shape) {
    if (dim <= 0) fail("obs_shape must have positive dimensions");
  }
  if (c.num_envs <= 0 || c.num_envs > c.capacity) {
    fail("num_envs must be in [1, capacity], got " + std::to_string(c.num_envs));
  }
  if (!(c.alpha >= 0.0) || !std::isfinite(c.alpha)) fail("alpha must be a finite number >= 0");
  if (!(c.beta >= 0.0) || !std::isfinite(c.beta)) fail("beta must be a finite number >= 0");
  if (!(c.eps > 0.0) || !std::isfinite(c.eps)) fail("eps must be a finite number > 0");
  if (!(c.mix_ratio >= 0.0 && c.mix_ratio <= 1.0)) fail("mix_ratio must be in [0, 1]");
  if (c.n_initial < 1) fail("n_initial must be >= 1, got " + std::to_string(c.n_initial));
  if (c.max_predecessors < 1) fail("max_predecessors must be >= 1, got " + std::to_string(c.max_predecessors));
  const bool needs_encoder = c.sampler == SamplerKind::topological || c.sampler == SamplerKind::uniform_state ||
                             c.sampler == SamplerKind::uniform_state_action;
  if (needs_encoder && !has_encoder) fail("this sampler groups transitions by state and needs an encoder");
}
}  // namespace

ReplayBuffer::ReplayBuffer(const ReplayConfig& config, std::shared_ptr<StateEncoder> encoder)
    : config_((check_config(config, encoder != nullptr), config)),
      encoder_(std::move(encoder)),
      frame_bytes_(element_count(config.obs_shape) * static_cast<int64_t>(itemsize(config.dtype))),
      ring_(config.capacity, frame_bytes_, config.num_envs),
      rng_(config.seed) {
  const int64_t n = config.capacity;
  if (encoder_) {
    encoder_->bind_features(element_count(config.obs_shape));
    // Eviction is FIFO, so slots leave every state (state-action) bucket oldest first.
    states_ = std::make_unique<KeyIndex>(n, KeyIndex::Removal::oldest_first);
    state_actions_ = std::make_unique<KeyIndex>(n, KeyIndex::Removal::oldest_first);
  }
  const bool topological = config.sampler == SamplerKind::topological;
  if (config.sampler == SamplerKind::prioritized || (topological && config.mix_with == MixWith::prioritized)) {
    tree_ = std::make_unique<SumTree>(n);
  }
  if (topological) {
    graph_ = std::make_unique<ReverseGraph>(n);
    terminals_ = std::make_unique<KeyIndex>(n, KeyIndex::Removal::oldest_first);
    search_ = std::make_unique<TopologicalSearch>(config.n_initial, config.max_predecessors);
  }
}

int64_t ReplayBuffer::size() const {
  Lock lock(mutex_);
  return ring_.size();
}

void ReplayBuffer::evict_oldest() {
  const int64_t slot = ring_.oldest_slot();
  if (states_) {
    const int64_t replays = ring_.replays(slot);  // the state counters keep what it was replayed
    states_->credit_replays(slot, replays);
    state_actions_->credit_replays(slot, replays);
    states_->erase(slot);
    state_actions_->erase(slot);
  }
  // The sum tree keeps the evicted leaf: add() gives the same slot to the new transition and
  // sets its leaf before anything reads the tree again (one leaf-to-root pass, not two).
  if (graph_) {
    graph_->erase(slot);
    if (terminals_->contains(slot)) terminals_->erase(slot);
  }
}

void ReplayBuffer::index_new(uint64_t id, uint64_t state_key, uint64_t next_key) {
  const int64_t slot = ring_.live_slot(id);
  ring_.reset_replays(slot);
  if (states_) {
    states_->insert(slot, state_key);
    state_actions_->insert(slot, state_action_key(state_key, ring_.action(slot)));
  }
  if (tree_) {  // new transitions get the largest priority seen so far
    ring_.priority(slot) = max_priority_;
    if (max_priority_ != pow_base_) {  // max_priority_^alpha, recomputed only when it changes
      pow_base_ = max_priority_;
      pow_value_ = priority_leaf(max_priority_);
    }
    tree_->set(slot, pow_value_);
  }
  if (graph_) {
    graph_->insert(slot, state_key, next_key);
    if (ring_.terminated(slot)) terminals_->insert(slot, next_key);  // truncation is not terminal
  }
}

void ReplayBuffer::add(int64_t count, const uint8_t* obs, const uint8_t* next_obs, const int64_t* actions,
                       const float* rewards, const bool* terminated, const bool* truncated) {
  if (count <= 0) return;
  Lock lock(mutex_);
  const size_t n = static_cast<size_t>(count);
  key_scratch_.assign(n, 0);
  next_key_scratch_.assign(n, 0);
  if (encoder_) encoder_->encode(obs, config_.dtype, count, key_scratch_.data());  // the whole batch in one call
  if (graph_) encoder_->encode(next_obs, config_.dtype, count, next_key_scratch_.data());
  const size_t bytes = static_cast<size_t>(frame_bytes_);
  for (size_t i = 0; i < n; ++i) {
    if (ring_.full()) evict_oldest();
    const uint64_t id = ring_.append(obs + i * bytes, next_obs + i * bytes, actions[i], rewards[i], terminated[i],
                                     truncated ? truncated[i] : false);
    index_new(id, key_scratch_[i], next_key_scratch_[i]);
  }
}

void ReplayBuffer::draw_uniform(int64_t count, uint64_t* ids, float* weights) {
  const uint64_t oldest = ring_.oldest_id();
  const uint64_t live = static_cast<uint64_t>(ring_.size());
  // Each transition is requested as it is drawn, so all the batch's misses are in flight
  // together (the gather, chunked by 16, would otherwise wait for them in two rounds).
  for (int64_t i = 0; i < count; ++i) {
    ids[i] = oldest + rng_.below(live);
    ring_.prefetch_slot(ring_.live_slot(ids[i]));
    weights[i] = 1.0f;
  }
}

void ReplayBuffer::draw_prioritized(int64_t count, uint64_t* ids, float* weights) {
  // Stratified: one draw in each of `count` equal slices of the total mass.
  const double total = tree_->total();
  const double slice = total / static_cast<double>(count);
  mass_scratch_.resize(static_cast<size_t>(count));
  slot_scratch_.resize(static_cast<size_t>(count));
  for (int64_t i = 0; i < count; ++i) {
    double mass = (static_cast<double>(i) + rng_.uniform()) * slice;
    if (mass >= total) mass = std::nextafter(total, 0.0);
    mass_scratch_[static_cast<size_t>(i)] = mass;
  }
  // Each found leaf's transition is requested at once, so the gather's misses overlap the
  // rest of the descents.
  tree_->find_prefix_batch(mass_scratch_.data(), count, slot_scratch_.data(), prefetch_transition, &ring_);
  // w_i = (N P(i))^-beta / max_j (N P(j))^-beta = (p_i^alpha / min_j p_j^alpha)^-beta.
  // The weights are float32, so they are computed in float (powf, within an ulp or two of
  // the double formula rounded to float, and about twice as fast).
  const double min_leaf = tree_->min();
  const float exponent = static_cast<float>(-config_.beta);
  for (int64_t i = 0; i < count; ++i) {
    const int64_t slot = slot_scratch_[static_cast<size_t>(i)];
    ids[i] = ring_.id_of_slot(slot);
    weights[i] = std::pow(static_cast<float>(tree_->get(slot) / min_leaf), exponent);
  }
}

void ReplayBuffer::draw(int64_t count, uint64_t* ids, float* weights) {
  switch (config_.sampler) {
    case SamplerKind::uniform: draw_uniform(count, ids, weights); return;
    case SamplerKind::prioritized: draw_prioritized(count, ids, weights); return;
    case SamplerKind::uniform_state:
    case SamplerKind::uniform_state_action: {
      const KeyIndex& index = config_.sampler == SamplerKind::uniform_state ? *states_ : *state_actions_;
      slot_scratch_.resize(static_cast<size_t>(count));
      // As with PER's leaves: each drawn slot's transition is requested at once.
      index.draw_slots(rng_, count, slot_scratch_.data(), prefetch_transition, &ring_);
      for (int64_t i = 0; i < count; ++i) {
        ids[i] = ring_.id_of_slot(slot_scratch_[static_cast<size_t>(i)]);
        weights[i] = 1.0f;
      }
      return;
    }
    case SamplerKind::topological: {
      const int64_t mixed = std::llround(static_cast<double>(count) * config_.mix_ratio);
      const int64_t searched = count - mixed;
      id_scratch_.clear();
      search_->draw(searched, *graph_, *terminals_, ring_, rng_, id_scratch_);
      for (int64_t i = 0; i < searched; ++i) {
        ids[i] = id_scratch_[static_cast<size_t>(i)];
        weights[i] = 1.0f;
      }
      if (mixed > 0) {
        if (tree_) {
          draw_prioritized(mixed, ids + searched, weights + searched);
        } else {
          draw_uniform(mixed, ids + searched, weights + searched);
        }
      }
      return;
    }
  }
}

void ReplayBuffer::record_replays(int64_t count, const int64_t* slots) {
  // Only the transition counters: state and state-action counts derive from them (KeyIndex).
  for (int64_t i = 0; i < count; ++i) ring_.count_replay(slots[i]);
}

void ReplayBuffer::sample(int64_t count, const SampleOutput& out) {
  if (count <= 0) throw std::invalid_argument("batch_size must be a positive integer, got " + std::to_string(count));
  Lock lock(mutex_);
  if (ring_.size() == 0) throw std::invalid_argument("cannot sample from an empty buffer; add transitions first");
  draw(count, out.ids, out.weights);
  // The ids' slots, once; the replay counters live in the slot records the gather reads.
  slot_scratch_.resize(static_cast<size_t>(count));
  for (int64_t i = 0; i < count; ++i) slot_scratch_[static_cast<size_t>(i)] = ring_.live_slot(out.ids[i]);
  ring_.gather(out.ids, count, out.obs, out.next_obs, out.actions, out.rewards, out.terminated, nullptr);
  record_replays(count, slot_scratch_.data());
}

void ReplayBuffer::read(int64_t count, const uint64_t* ids, uint8_t* obs, uint8_t* next_obs, int64_t* actions,
                        float* rewards, bool* terminated, bool* truncated) const {
  Lock lock(mutex_);
  check_live(count, ids);
  ring_.gather(ids, count, obs, next_obs, actions, rewards, terminated, truncated);
}

void ReplayBuffer::check_live(int64_t count, const uint64_t* ids) const {
  for (int64_t i = 0; i < count; ++i) {
    if (!ring_.is_live(ids[i])) {
      throw std::invalid_argument("index " + std::to_string(ids[i]) + " (position " + std::to_string(i) +
                                  ") is not a live transition; live indices are [" +
                                  std::to_string(ring_.oldest_id()) + ", " + std::to_string(ring_.total_added()) +
                                  ")");
    }
  }
}

void ReplayBuffer::update_priorities(int64_t count, const uint64_t* ids, const double* td_errors) {
  Lock lock(mutex_);
  check_live(count, ids);
  for (int64_t i = 0; i < count; ++i) {
    if (!std::isfinite(td_errors[i])) {
      throw std::invalid_argument("td_error must be finite, got " + std::to_string(td_errors[i]) + " at position " +
                                  std::to_string(i));
    }
  }
  if (!tree_) return;
  const size_t n = static_cast<size_t>(count);
  slot_scratch_.resize(n);
  leaf_scratch_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    slot_scratch_[i] = ring_.live_slot(ids[i]);
    tree_->prefetch_path(slot_scratch_[i]);
  }
  // Every leaf is checked before anything changes, so a refused update changes nothing.
  for (size_t i = 0; i < n; ++i) {
    leaf_scratch_[i] = priority_leaf(priority_of(td_errors[i]));
    if (!(leaf_scratch_[i] <= SumTree::kMaxLeaf)) {
      char got[32];
      std::snprintf(got, sizeof got, "%.6g", td_errors[i]);
      throw std::invalid_argument("(|td_error| + eps) ** alpha must be at most 3.4e38 (float32's largest), got td_error " +
                                  std::string(got) + " at position " + std::to_string(i));
    }
  }
  for (size_t i = 0; i < n; ++i) {
    const double priority = priority_of(td_errors[i]);
    ring_.priority(slot_scratch_[i]) = priority;
    if (priority > max_priority_) max_priority_ = priority;
  }
  tree_->set_batch(slot_scratch_.data(), leaf_scratch_.data(), count);
}

double ReplayBuffer::beta() const {
  Lock lock(mutex_);
  return config_.beta;
}

void ReplayBuffer::set_beta(double beta) {
  if (!(beta >= 0.0) || !std::isfinite(beta)) throw std::invalid_argument("beta must be a finite number >= 0");
  Lock lock(mutex_);
  config_.beta = beta;
}

double ReplayBuffer::max_priority() const {
  Lock lock(mutex_);
  return max_priority_;
}

void ReplayBuffer::priorities(int64_t count, const uint64_t* ids, double* out) const {
  Lock lock(mutex_);
  if (!tree_) throw std::invalid_argument("this buffer keeps no priorities");
  check_live(count, ids);
  for (int64_t i = 0; i < count; ++i) out[i] = ring_.priority(ring_.slot_of(ids[i]));
}

void ReplayBuffer::require_encoder(const char* what) const {
  if (!encoder_) {
    throw std::invalid_argument(std::string(what) + " needs state keys, but this buffer was built with encoder=None");
  }
}

int64_t ReplayBuffer::num_states() const {
  Lock lock(mutex_);
  require_encoder("num_states");
  return states_->num_keys();
}

int64_t ReplayBuffer::num_state_actions() const {
  Lock lock(mutex_);
  require_encoder("num_state_actions");
  return state_actions_->num_keys();
}

int64_t ReplayBuffer::num_terminal_states() const {
  Lock lock(mutex_);
  return terminals_ ? terminals_->num_keys() : 0;
}

int64_t ReplayBuffer::graph_nodes() const {
  Lock lock(mutex_);
  return graph_ ? graph_->num_nodes() : 0;
}

int64_t ReplayBuffer::graph_edges() const {
  Lock lock(mutex_);
  return graph_ ? graph_->num_edges() : 0;
}

uint64_t ReplayBuffer::oldest_id() const {
  Lock lock(mutex_);
  return ring_.oldest_id();
}

uint64_t ReplayBuffer::total_added() const {
  Lock lock(mutex_);
  return ring_.total_added();
}

int64_t ReplayBuffer::pooled_frames() const {
  Lock lock(mutex_);
  return ring_.pooled_frames();
}

int64_t ReplayBuffer::observation_bytes() const {
  Lock lock(mutex_);
  return ring_.observation_bytes();
}

const KeyIndex& ReplayBuffer::index_for(CountKind kind) const {
  require_encoder(kind == CountKind::state ? "state counts" : "state-action counts");
  return kind == CountKind::state ? *states_ : *state_actions_;
}

int64_t ReplayBuffer::count_entries(CountKind kind) const {
  Lock lock(mutex_);
  if (kind == CountKind::transition) return ring_.size();
  return index_for(kind).num_keys();
}

void ReplayBuffer::copy_replay_counts(CountKind kind, int64_t* out) const {
  Lock lock(mutex_);
  if (kind == CountKind::transition) {
    const uint64_t oldest = ring_.oldest_id();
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
    const uint64_t oldest = ring_.oldest_id();
    for (int64_t i = 0; i < ring_.size(); ++i) out[i] = oldest + static_cast<uint64_t>(i);
    return;
  }
  index_for(kind).copy_keys(out);
}

void ReplayBuffer::state_keys(int64_t count, const uint64_t* ids, uint64_t* out) const {
  Lock lock(mutex_);
  require_encoder("state_keys");
  check_live(count, ids);
  for (int64_t i = 0; i < count; ++i) out[i] = states_->key_of_slot(ring_.slot_of(ids[i]));
}

Rng::State ReplayBuffer::rng_state() const {
  Lock lock(mutex_);
  return rng_.state();
}

}  // namespace replaycore

namespace replaycore {

namespace {
enum class EncoderTag : uint8_t { none = 0, random_projection = 1, exact_hash = 2 };

void save_config(Writer& out, const ReplayConfig& c) {
  out.value(static_cast<uint8_t>(c.sampler));
  out.value(c.capacity);
  out.vector(c.obs_shape);
  out.value(static_cast<uint8_t>(c.dtype));
  out.value(c.num_envs);
  out.value(c.seed);
  out.value(c.alpha);
  out.value(c.beta);
  out.value(c.eps);
  out.value(c.mix_ratio);
  out.value(static_cast<uint8_t>(c.mix_with));
  out.value(c.n_initial);
  out.value(c.max_predecessors);
}

ReplayConfig load_config(Reader& in) {
  ReplayConfig c;
  const uint8_t sampler = in.value<uint8_t>();
  if (sampler > static_cast<uint8_t>(SamplerKind::uniform_state_action)) Reader::fail("unknown sampler");
  c.sampler = static_cast<SamplerKind>(sampler);
  c.capacity = in.value<int64_t>();
  c.obs_shape = in.vector<int64_t>();
  const uint8_t dtype = in.value<uint8_t>();
  if (dtype > static_cast<uint8_t>(ObsDtype::float32)) Reader::fail("unknown observation dtype");
  c.dtype = static_cast<ObsDtype>(dtype);
  c.num_envs = in.value<int64_t>();
  c.seed = in.value<uint64_t>();
  c.alpha = in.value<double>();
  c.beta = in.value<double>();
  c.eps = in.value<double>();
  c.mix_ratio = in.value<double>();
  const uint8_t mix_with = in.value<uint8_t>();
  if (mix_with > static_cast<uint8_t>(MixWith::uniform)) Reader::fail("unknown mixing sampler");
  c.mix_with = static_cast<MixWith>(mix_with);
  c.n_initial = in.value<int>();
  c.max_predecessors = in.value<int>();
  return c;
}

void save_encoder(Writer& out, const StateEncoder* encoder) {
  if (const auto* projection = dynamic_cast<const RandomProjection*>(encoder)) {
    out.value(static_cast<uint8_t>(EncoderTag::random_projection));
    out.value(projection->dim());
    out.value(projection->decimals());
    out.value(projection->seed());
  } else if (dynamic_cast<const ExactHash*>(encoder)) {
    out.value(static_cast<uint8_t>(EncoderTag::exact_hash));
  } else if (encoder == nullptr) {
    out.value(static_cast<uint8_t>(EncoderTag::none));
  } else {
    throw std::invalid_argument("cannot checkpoint a buffer with a custom encoder type");
  }
}

std::shared_ptr<StateEncoder> load_encoder(Reader& in) {
  switch (static_cast<EncoderTag>(in.value<uint8_t>())) {
    case EncoderTag::none: return nullptr;
    case EncoderTag::random_projection: {
      const int dim = in.value<int>();
      const int decimals = in.value<int>();
      const uint64_t seed = in.value<uint64_t>();
      return std::make_shared<RandomProjection>(dim, decimals, seed);
    }
    case EncoderTag::exact_hash: return std::make_shared<ExactHash>();
  }
  Reader::fail("unknown encoder");
}
}  // namespace

void ReplayBuffer::save_payload(Writer& out) const {
  save_config(out, config_);
  save_encoder(out, encoder_.get());
  const Rng::State& rng = rng_.state();
  out.value(rng);
  out.value(max_priority_);
  ring_.save_replays(out);  // the per-slot counters, as a vector<int64_t> (format unchanged)
  ring_.save(out);
  if (states_) {
    states_->save(out);
    state_actions_->save(out);
  }
  if (tree_) ring_.save_priorities(out);  // as a vector<double> (format unchanged)
  if (graph_) {
    graph_->save(out);
    terminals_->save(out);
    search_->save(out);
  }
}

void ReplayBuffer::load_state(Reader& in) {
  rng_.set_state(in.value<Rng::State>());
  max_priority_ = in.value<double>();
  const auto replays = in.vector<int64_t>();  // saved before the ring, restored once it is loaded
  ring_.load(in);
  ring_.restore_replays(replays);
  if (states_) {
    states_->load(in);
    state_actions_->load(in);
  }
  if (tree_) {
    ring_.load_priorities(in);
    if (!(max_priority_ > 0.0) || !(priority_leaf(max_priority_) <= SumTree::kMaxLeaf)) {
      Reader::fail("the largest priority is out of range");
    }
    // The tree is a function of its leaves, so rebuilding it gives the saved tree exactly.
    for (uint64_t id = ring_.oldest_id(); id < ring_.total_added(); ++id) {
      const int64_t slot = ring_.slot_of(id);
      const double priority = ring_.priority(slot);
      const double leaf = priority_leaf(priority);
      if (!(priority > 0.0) || !(leaf <= SumTree::kMaxLeaf)) Reader::fail("a priority is out of range");
      tree_->set(slot, leaf);
    }
  }
  if (graph_) {
    graph_->load(in);
    terminals_->load(in);
    search_->load(in);
  }
  in.expect_end();
}

void ReplayBuffer::save(const std::function<Sink&(uint64_t total_bytes)>& open_sink) const {
  Lock lock(mutex_);
  CountingSink counter;
  Writer measure(counter);
  save_payload(measure);
  Writer out(open_sink(kCheckpointHeaderBytes + counter.count() + kCheckpointTrailerBytes));
  out.begin(counter.count());
  save_payload(out);
  out.finish();
}

std::unique_ptr<ReplayBuffer> ReplayBuffer::load(Source& source) {
  Reader in(source);
  const ReplayConfig config = load_config(in);
  std::shared_ptr<StateEncoder> encoder = load_encoder(in);
  auto buffer = std::make_unique<ReplayBuffer>(config, std::move(encoder));
  buffer->load_state(in);
  return buffer;
}

}  // namespace replaycore
