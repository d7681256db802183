#include "samplers.hpp"

#include <cmath>
#include <stdexcept>

#include "priority_index.hpp"
#include "state_priority_index.hpp"
#include "topological_index.hpp"

namespace replaycore {

namespace {

// UER's draw: uniform over live indices, weight 1. Each transition is requested as it is drawn,
// so the batch's misses are in flight together before the gather reads them.
void draw_uniform(const DrawInputs& in, int64_t count, uint64_t* indices, float* weights) {
  const uint64_t oldest = in.ring.oldest_index();
  const uint64_t live = static_cast<uint64_t>(in.ring.size());
  for (int64_t i = 0; i < count; ++i) {
    indices[i] = oldest + in.rng.below(live);
    in.ring.prefetch_slot(in.ring.live_slot(indices[i]));
    weights[i] = 1.0f;
  }
}

class UniformSampler final : public Sampler {
 public:
  void draw(const DrawInputs& in, int64_t count, uint64_t* indices, float* weights) override {
    draw_uniform(in, count, indices, weights);
  }
};

// Forwards the priority capability to a PriorityIndex (PER, TER mixed with PER).
class WithPriorities : public Sampler {
 public:
  bool has_priorities() const override { return priorities_ != nullptr; }
  void update_priorities(int64_t count, const uint64_t* indices, const double* td_errors) override {
    if (priorities_) priorities_->update(count, indices, td_errors);
  }
  double priority(int64_t slot) const override { return priorities_ ? priorities_->priority(slot) : 0.0; }
  double max_priority() const override { return priorities_ ? priorities_->max_priority() : 1.0; }
  void restore_max_priority(double value) override {
    if (priorities_) priorities_->restore_max_priority(value);
  }

 protected:
  std::unique_ptr<PriorityIndex> priorities_;
};

class PrioritizedSampler final : public WithPriorities {
 public:
  PrioritizedSampler(const ReplayConfig& config, TransitionRing& ring) {
    priorities_ = std::make_unique<PriorityIndex>(ring, config.alpha, config.eps, config.weight_normalization);
    parts_ = {priorities_.get()};
  }
  void draw(const DrawInputs& in, int64_t count, uint64_t* indices, float* weights) override {
    priorities_->draw(in.rng, in.beta, count, indices, weights);
  }
};

// USR and USAR: a uniform key of the state index, then a uniform transition of that key.
class KeySampler final : public Sampler {
 public:
  explicit KeySampler(bool state_action) : state_action_(state_action) {}
  void draw(const DrawInputs& in, int64_t count, uint64_t* indices, float* weights) override {
    const KeyIndex& keys = state_action_ ? in.states->state_actions() : in.states->states();
    slots_.resize(static_cast<size_t>(count));
    // As with PER's leaves: each drawn slot's transition is requested at once.
    keys.draw_slots(in.rng, count, slots_.data(), TransitionRing::prefetch_hook, &in.ring);
    for (int64_t i = 0; i < count; ++i) {
      indices[i] = in.ring.index_of_slot(slots_[static_cast<size_t>(i)]);
      weights[i] = 1.0f;
    }
  }

 private:
  bool state_action_;
  std::vector<int64_t> slots_;
};

// TER: round(count * mix_ratio) rows from mix_with after the searched rows (weight 1).
class TopologicalSampler final : public WithPriorities {
 public:
  TopologicalSampler(const ReplayConfig& config, TransitionRing& ring)
      : mix_ratio_(config.mix_ratio),
        topology_(std::make_unique<TopologicalIndex>(ring, config.n_initial, config.max_predecessors)) {
    if (config.mix_with == MixWith::prioritized) {
      priorities_ = std::make_unique<PriorityIndex>(ring, config.alpha, config.eps, config.weight_normalization);
      parts_.push_back(priorities_.get());
    }
    parts_.push_back(topology_.get());
  }
  void draw(const DrawInputs& in, int64_t count, uint64_t* indices, float* weights) override {
    const int64_t mixed = std::llround(static_cast<double>(count) * mix_ratio_);
    const int64_t searched = count - mixed;
    searched_.clear();
    topology_->draw(in.rng, searched, searched_);
    for (int64_t i = 0; i < searched; ++i) {
      indices[i] = searched_[static_cast<size_t>(i)];
      weights[i] = 1.0f;
    }
    if (mixed == 0) return;
    if (priorities_) {
      priorities_->draw(in.rng, in.beta, mixed, indices + searched, weights + searched);
    } else {
      draw_uniform(in, mixed, indices + searched, weights + searched);
    }
  }
  const TopologicalIndex* topology() const override { return topology_.get(); }

 private:
  double mix_ratio_;
  std::unique_ptr<TopologicalIndex> topology_;
  std::vector<uint64_t> searched_;
};

template <typename S>
std::unique_ptr<Sampler> make_with_config(const ReplayConfig& config, TransitionRing& ring) {
  return std::make_unique<S>(config, ring);
}

// The table of samplers: one row each, in SamplerKind order.
const std::vector<SamplerSpec> kSamplers = {
    {SamplerKind::uniform, "uniform", false, false, nullptr,
     [](const ReplayConfig&, TransitionRing&) -> std::unique_ptr<Sampler> {
       return std::make_unique<UniformSampler>();
     }},
    {SamplerKind::prioritized, "prioritized", false, false, nullptr, make_with_config<PrioritizedSampler>},
    {SamplerKind::topological, "topological", true, true,
     "sequences are not defined for 'topological' (TER): its backward sweep orders single transitions from "
     "terminal states, not sequence starts",
     make_with_config<TopologicalSampler>},
    {SamplerKind::uniform_state, "uniform_state", true, false, nullptr,
     [](const ReplayConfig&, TransitionRing&) -> std::unique_ptr<Sampler> {
       return std::make_unique<KeySampler>(false);
     }},
    {SamplerKind::uniform_state_action, "uniform_state_action", true, false, nullptr,
     [](const ReplayConfig&, TransitionRing&) -> std::unique_ptr<Sampler> {
       return std::make_unique<KeySampler>(true);
     }},
    {SamplerKind::prioritized_state, "prioritized_state", true, false, nullptr,
     make_with_config<PrioritizedStateSampler>},
};

}  // namespace

const std::vector<SamplerSpec>& sampler_specs() { return kSamplers; }

const SamplerSpec& sampler_spec(SamplerKind kind) {
  for (const SamplerSpec& spec : kSamplers) {
    if (spec.kind == kind) return spec;
  }
  throw std::invalid_argument("unknown sampler kind " + std::to_string(static_cast<int>(kind)));
}

const SamplerSpec* find_sampler(const std::string& name) {
  for (const SamplerSpec& spec : kSamplers) {
    if (name == spec.name) return &spec;
  }
  return nullptr;
}

}  // namespace replaycore
