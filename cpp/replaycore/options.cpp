#include "options.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <type_traits>

namespace replaycore {

namespace {

template <typename T>
struct FieldOf;
template <typename T>
struct FieldOf<T ReplayConfig::*> {
  using type = T;
};

// get / set / save / load of one ReplayConfig field, and the option type its C++ type implies:
// floating point: real; enum: choice (stored as its uint8 value); other integers: integer.
template <auto Field>
struct Access {
  using T = typename FieldOf<decltype(Field)>::type;
  static constexpr OptionType type = std::is_floating_point_v<T> ? OptionType::real
                                     : std::is_enum_v<T>         ? OptionType::choice
                                                                 : OptionType::integer;

  static OptionValue get(const ReplayConfig& c) {
    if constexpr (std::is_floating_point_v<T>) {
      return static_cast<double>(c.*Field);
    } else {
      return static_cast<int64_t>(c.*Field);
    }
  }
  static void set(ReplayConfig& c, OptionValue value) {
    if constexpr (std::is_floating_point_v<T>) {
      c.*Field = static_cast<T>(std::get<double>(value));
    } else {
      c.*Field = static_cast<T>(std::get<int64_t>(value));
    }
  }
  static void save(Writer& out, const ReplayConfig& c) {
    if constexpr (std::is_enum_v<T>) {
      out.value(static_cast<uint8_t>(c.*Field));
    } else {
      out.value(c.*Field);
    }
  }
  static void load(Reader& in, ReplayConfig& c) {
    if constexpr (std::is_enum_v<T>) {
      c.*Field = static_cast<T>(in.value<uint8_t>());  // range-checked by the caller against the choices
    } else {
      c.*Field = in.value<T>();
    }
  }
};

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr OptionRange kNoRange{0.0, false, kInf, false};
constexpr OptionRange kUnit{0.0, false, 1.0, false};  // [0, 1]
constexpr OptionRange kAtLeastOne{1.0, false, kInf, false};

template <auto Field>
OptionSpec row(const char* name, SamplerSet samplers, OptionRange range, uint32_t version,
               std::vector<const char*> choices = {}) {
  using A = Access<Field>;
  const int bits = static_cast<int>(8 * sizeof(typename A::T));
  return {name, A::type, bits, std::move(choices), range, samplers, version, A::get, A::set, A::save, A::load};
}

// PER's options: PER, PSR and TER's part mixed with PER (Schaul et al., 2016).
constexpr SamplerSet kPriorities = sampler_bit(SamplerKind::prioritized) | sampler_bit(SamplerKind::topological) |
                                   sampler_bit(SamplerKind::prioritized_state);
constexpr SamplerSet kTopological = sampler_bit(SamplerKind::topological);

// The table, in checkpoint order: the config block's rows, then the options block's by version.
const std::vector<OptionSpec> kOptions = {
    row<&ReplayConfig::alpha>("alpha", kPriorities, {0.0, false, kInf, false}, 2),
    row<&ReplayConfig::beta>("beta", kPriorities, kUnit, 2),
    row<&ReplayConfig::eps>("eps", kPriorities, {0.0, true, kInf, false}, 2),
    row<&ReplayConfig::mix_ratio>("mix_ratio", kTopological, kUnit, 2),
    row<&ReplayConfig::mix_with>("mix_with", kTopological, kNoRange, 2, {"prioritized", "uniform"}),
    row<&ReplayConfig::n_initial>("n_initial", kTopological, kAtLeastOne, 2),
    row<&ReplayConfig::max_predecessors>("max_predecessors", kTopological, kAtLeastOne, 2),
    row<&ReplayConfig::n_step>("n_step", kEverySampler, {1.0, false, 0.0, true}, 3),
    row<&ReplayConfig::gamma>("gamma", kEverySampler, kUnit, 3),
    row<&ReplayConfig::weight_normalization>("weight_normalization", kPriorities, kNoRange, 4, {"memory", "batch"}),
};

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", value);
  return text;
}

std::string quoted_choices(const OptionSpec& o) {
  std::string out;
  for (size_t i = 0; i < o.choices.size(); ++i) {
    out += (i == 0 ? "'" : i + 1 == o.choices.size() ? " or '" : ", '") + std::string(o.choices[i]) + "'";
  }
  return out;
}

}  // namespace

const std::vector<OptionSpec>& option_specs() { return kOptions; }

const OptionSpec* find_option(const std::string& name) {
  for (const OptionSpec& option : kOptions) {
    if (name == option.name) return &option;
  }
  return nullptr;
}

const OptionSpec& option_spec(const std::string& name) {
  if (const OptionSpec* option = find_option(name)) return *option;
  throw std::invalid_argument("unknown option '" + name + "'");
}

bool reads(const OptionSpec& option, SamplerKind sampler) { return (option.samplers & sampler_bit(sampler)) != 0; }

std::string option_text(const OptionSpec& option, OptionValue value) {
  switch (option.type) {
    case OptionType::real:
      return number(std::get<double>(value));
    case OptionType::integer:
      return std::to_string(std::get<int64_t>(value));
    case OptionType::choice:
      break;
  }
  const int64_t position = std::get<int64_t>(value);
  return position >= 0 && position < static_cast<int64_t>(option.choices.size())
             ? "'" + std::string(option.choices[static_cast<size_t>(position)]) + "'"
             : std::to_string(position);
}

int64_t parse_choice(const OptionSpec& option, const std::string& name) {
  for (size_t i = 0; i < option.choices.size(); ++i) {
    if (name == option.choices[i]) return static_cast<int64_t>(i);
  }
  throw std::invalid_argument(std::string(option.name) + ": expected " + quoted_choices(option) + ", got '" + name +
                              "'");
}

void check_option(const OptionSpec& o, OptionValue value, int64_t capacity) {
  const auto fail = [&](const std::string& expected) {
    throw std::invalid_argument(std::string(o.name) + ": expected " + expected + ", got " + option_text(o, value));
  };
  if (o.type == OptionType::choice) {
    const int64_t position = std::get<int64_t>(value);
    if (position < 0 || position >= static_cast<int64_t>(o.choices.size())) fail(quoted_choices(o));
    return;
  }
  const OptionRange& r = o.range;
  const bool integer = o.type == OptionType::integer;
  const double x = integer ? static_cast<double>(std::get<int64_t>(value)) : std::get<double>(value);
  const double upper = r.upper_is_capacity ? static_cast<double>(capacity) : r.upper;
  const bool inside = (r.lower_open ? x > r.lower : x >= r.lower) && x <= upper && !std::isnan(x);
  const int64_t half = o.bits == 64 ? 0 : int64_t{1} << (o.bits - 1);  // a narrower field's bound
  const bool fits = !integer || o.bits == 64 || (std::get<int64_t>(value) >= -half && std::get<int64_t>(value) < half);
  if (inside && fits && (std::isfinite(x) || integer)) return;
  const std::string kind = integer ? "an integer" : "a number";
  if (r.upper_is_capacity)
    fail(kind + " in [" + number(r.lower) + ", capacity] = [" + number(r.lower) + ", " + std::to_string(capacity) +
         "]");
  if (std::isfinite(r.upper)) fail(kind + " in [" + number(r.lower) + ", " + number(r.upper) + "]");
  if (!fits) fail(kind + " below 2**" + std::to_string(o.bits - 1));
  fail((integer ? kind : "a finite number") + (r.lower_open ? " > " : " >= ") + number(r.lower));
}

}  // namespace replaycore
