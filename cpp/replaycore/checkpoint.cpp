// ReplayBuffer's checkpoints: the payload inside serialization.hpp's framing (magic, version,
// length, checksum). Payload, in order:
//   config | options block (version 3 only) | encoder (EncoderTag, then its settings) | RNG
//   state | largest priority (1 without priorities) | per-slot replay counters | ring (with the
//   side column of wide actions) | each index part's state, in parts_ order (state index; then
//   the sampler's parts: PER's priorities, TER's graph, terminal set and sweep)
// The options block holds what version 2 cannot state: the action spec, the frame stacking,
// the n-step options and (version 4) the weight normalisation. A buffer whose options are all
// default writes version 2, byte for byte as before the block existed; any other writes
// version 4. Version 3 files (the block without the weight normalisation, which is then
// "memory") and version 2 files written with n-step options, which carry them after the
// index parts (how version 2 added them), still load.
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

bool has_default_options(const ReplayConfig& c) {
  const ReplayConfig defaults;
  return default_actions(c) && c.frame_stack == defaults.frame_stack && c.frame_axis == defaults.frame_axis &&
         c.n_step == defaults.n_step && c.gamma == defaults.gamma &&
         c.weight_normalization == defaults.weight_normalization;
}

void save_options(Writer& out, const ReplayConfig& c) {
  out.vector(c.action_shape);
  out.value(static_cast<uint8_t>(c.action_dtype));
  out.value(c.frame_stack);
  out.value(c.frame_axis);
  out.value(c.n_step);
  out.value(c.gamma);
  out.value(static_cast<uint8_t>(c.weight_normalization));
}

void load_options(Reader& in, ReplayConfig& c) {  // version 3 or later
  c.action_shape = in.vector<int64_t>();
  const uint8_t dtype = in.value<uint8_t>();
  if (dtype > static_cast<uint8_t>(ActionDtype::float64)) Reader::fail("unknown action dtype");
  c.action_dtype = static_cast<ActionDtype>(dtype);
  c.frame_stack = in.value<int64_t>();
  c.frame_axis = in.value<int64_t>();
  c.n_step = in.value<int64_t>();
  c.gamma = in.value<double>();
  if (in.version() >= 4) {
    const uint8_t normalization = in.value<uint8_t>();
    if (normalization > static_cast<uint8_t>(WeightNormalization::batch)) Reader::fail("unknown weight normalization");
    c.weight_normalization = static_cast<WeightNormalization>(normalization);
  }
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
  if (!has_default_options(config_)) save_options(out, config_);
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
}

void ReplayBuffer::load_state(Reader& in) {
  rng_.set_state(in.value<Rng::State>());
  sampler_->restore_max_priority(in.value<double>());  // checked by the priority part's load
  const auto replays = in.vector<int64_t>();           // saved before the ring, restored once it is loaded
  ring_.load(in);
  ring_.restore_replays(replays);
  for (IndexPart* part : parts_) part->load(in);
  if (in.version() == 2 && !in.at_end()) {  // version 2's n-step options
    config_.n_step = in.value<int64_t>();
    config_.gamma = in.value<double>();
    check_n_step(config_.n_step, config_.gamma, config_.capacity);
  }
  in.expect_end();
}

void ReplayBuffer::save(const std::function<Sink&(uint64_t total_bytes)>& open_sink) const {
  std::lock_guard<std::mutex> lock(mutex_);
  CountingSink counter;
  Writer measure(counter);
  save_payload(measure);
  Writer out(open_sink(kCheckpointHeaderBytes + counter.count() + kCheckpointTrailerBytes));
  out.begin(counter.count(), has_default_options(config_) ? 2 : kCheckpointVersion);
  save_payload(out);
  out.finish();
}

std::unique_ptr<ReplayBuffer> ReplayBuffer::load(Source& source) {
  Reader in(source);
  ReplayConfig config = load_config(in);
  if (in.version() >= 3) {
    load_options(in, config);
    if (has_default_options(config)) Reader::fail("a version 3 or 4 checkpoint with the default options");
  }
  std::shared_ptr<StateEncoder> encoder = load_encoder(in);
  auto buffer = std::make_unique<ReplayBuffer>(config, std::move(encoder));
  buffer->load_state(in);
  return buffer;
}

}  // namespace replaycore
