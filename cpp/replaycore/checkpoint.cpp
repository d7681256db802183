// ReplayBuffer's checkpoints: the payload inside serialization.hpp's framing (magic, version,
// length, checksum). Payload, in order:
//   config | encoder (EncoderTag, then its settings) | RNG state | largest priority (1 without
//   priorities) | per-slot replay counters | ring | each index part's state, in parts_ order
//   (state index; then the sampler's parts: PER's priorities, TER's graph, terminal set and sweep)
//   | n-step options (n_step, gamma), when they or the actions differ from the defaults
//   | action spec (shape, dtype) and the ring's side column of wide actions, when the actions
//     differ from the default (a scalar int64)
// The largest priority sits before the ring because format version 2 put it there. The
// optional sections come last, after what format version 2 holds, in that order, and a file
// that ends before one means its defaults (n_step 1, gamma 0.99; scalar int64 actions): so the
// version stays 2, files written before the options existed load unchanged, and a buffer with
// the default options writes the same bytes as then. The ring is built with the default action
// size and learns the real one from the last section (its records hold the small actions
// already; the side column, the wide ones).
#include <memory>

#include "exact_hash.hpp"
#include "random_projection.hpp"
#include "replay_buffer.hpp"

namespace replaycore {

namespace {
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
  if (sampler >= sampler_specs().size()) Reader::fail("unknown sampler");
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

std::shared_ptr<StateEncoder> load_encoder(Reader& in) {
  switch (static_cast<EncoderTag>(in.value<uint8_t>())) {
    case EncoderTag::none:
      return nullptr;
    case EncoderTag::random_projection: {
      const int dim = in.value<int>();
      const int decimals = in.value<int>();
      const uint64_t seed = in.value<uint64_t>();
      return std::make_shared<RandomProjection>(dim, decimals, seed);
    }
    case EncoderTag::exact_hash:
      return std::make_shared<ExactHash>();
  }
  Reader::fail("unknown encoder");
}
}  // namespace

void ReplayBuffer::save_payload(Writer& out) const {
  save_config(out, config_);
  if (encoder_) {
    encoder_->save(out);
  } else {
    out.value(static_cast<uint8_t>(EncoderTag::none));
  }
  const Rng::State& rng = rng_.state();
  out.value(rng);
  out.value(sampler_->max_priority());
  ring_.save_replays(out);  // the per-slot counters, as a vector<int64_t>
  ring_.save(out);
  for (const IndexPart* part : parts_) part->save(out);
  const ReplayConfig defaults;
  const bool actions = !default_actions(config_);
  if (actions || config_.n_step != defaults.n_step || config_.gamma != defaults.gamma) {
    out.value(config_.n_step);
    out.value(config_.gamma);
  }
  if (actions) {
    out.vector(config_.action_shape);
    out.value(static_cast<uint8_t>(config_.action_dtype));
    ring_.save_wide_actions(out);
  }
}

void ReplayBuffer::load_state(Reader& in) {
  rng_.set_state(in.value<Rng::State>());
  sampler_->restore_max_priority(in.value<double>());  // checked by the priority part's load
  const auto replays = in.vector<int64_t>();           // saved before the ring, restored once it is loaded
  ring_.load(in);
  ring_.restore_replays(replays);
  for (IndexPart* part : parts_) part->load(in);
  if (!in.at_end()) {
    config_.n_step = in.value<int64_t>();
    config_.gamma = in.value<double>();
    check_n_step(config_.n_step, config_.gamma, config_.capacity);
  }
  if (!in.at_end()) {
    config_.action_shape = in.vector<int64_t>();
    const uint8_t dtype = in.value<uint8_t>();
    if (dtype > static_cast<uint8_t>(ActionDtype::float64)) Reader::fail("unknown action dtype");
    config_.action_dtype = static_cast<ActionDtype>(dtype);
    if (default_actions(config_)) Reader::fail("the action section holds the default actions");
    try {
      check_actions(config_);
    } catch (const std::invalid_argument& error) {
      Reader::fail(error.what());
    }
    ring_.set_action_bytes(action_bytes(config_));
    ring_.load_wide_actions(in);
  }
  in.expect_end();
}

void ReplayBuffer::save(const std::function<Sink&(uint64_t total_bytes)>& open_sink) const {
  std::lock_guard<std::mutex> lock(mutex_);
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
