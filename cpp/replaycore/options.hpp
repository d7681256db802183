#pragma once
// The sampler options: one row per option, the library's one table of them. A row names the
// option and its ReplayConfig field (whose initialiser is its default), gives its range, the
// samplers that read it and the checkpoint version that first stores it. Everything else reads
// the rows in one loop: check_config checks each range; the checkpoint writes and reads each
// field in table order; the bindings fill a ReplayConfig from keyword arguments, refuse an
// option the sampler does not read, and export the table (replaycore._core.OPTIONS, DEFAULTS).
//
// Adding an option: a ReplayConfig field with its default and one row in kOptions
// (options.cpp); a row stored in checkpoints from a new version also raises kCheckpointVersion.
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "replay_config.hpp"
#include "serialization.hpp"

namespace replaycore {

// How an option's value is given: a real number, an integer, or one of `choices` (an enum field,
// whose value is the choice's position).
enum class OptionType : uint8_t { real, integer, choice };

// Reals as double; integers and choices (their position) as int64.
using OptionValue = std::variant<int64_t, double>;

// The accepted values of a real or integer option: lower <= value (lower < value when
// lower_open) and value <= upper, where upper is the capacity when upper_is_capacity. Reals
// must be finite unless the range is bounded on both sides (where NaN fails the bounds).
struct OptionRange {
  double lower;
  bool lower_open;
  double upper;
  bool upper_is_capacity;
};

// A set of samplers, one bit per SamplerKind.
using SamplerSet = uint32_t;
constexpr SamplerSet sampler_bit(SamplerKind kind) { return SamplerSet{1} << static_cast<unsigned>(kind); }
constexpr SamplerSet kEverySampler = ~SamplerSet{0};

// Checkpoints store rows of version 2 in the config block every version has, and rows of a
// later version in the options block, which a file of that version or later holds.
constexpr uint32_t kConfigBlockVersion = 2;
// The oldest version a buffer with an options block writes: its block holds every row of
// version 4 or earlier.
constexpr uint32_t kOptionsBlockVersion = 4;

struct OptionSpec {
  const char* name;
  OptionType type;
  int bits;                          // integers: the field's width (32 or 64)
  std::vector<const char*> choices;  // choices: the names, in the enum's order
  OptionRange range;                 // reals and integers
  SamplerSet samplers;               // the samplers that read it
  uint32_t checkpoint_version;       // the first checkpoint version that stores it
  OptionValue (*get)(const ReplayConfig& config);
  void (*set)(ReplayConfig& config, OptionValue value);  // the value must fit the field (bits, choices)
  void (*save)(Writer& out, const ReplayConfig& config);
  void (*load)(Reader& in, ReplayConfig& config);  // fails on a choice beyond the table's
};

// The rows, in checkpoint order.
const std::vector<OptionSpec>& option_specs();
// The row named `name`, or null.
const OptionSpec* find_option(const std::string& name);
const OptionSpec& option_spec(const std::string& name);  // throws std::invalid_argument when absent
bool reads(const OptionSpec& option, SamplerKind sampler);

// Throws std::invalid_argument "name: expected ..., got ..." when `value` is out of the row's
// range (or not one of its choices); `capacity` bounds ranges that end at the capacity.
void check_option(const OptionSpec& option, OptionValue value, int64_t capacity);
// A choice's position in the row's choices; std::invalid_argument naming the option otherwise.
int64_t parse_choice(const OptionSpec& option, const std::string& name);
// The value as text, for messages ("0.6", "3", "'memory'").
std::string option_text(const OptionSpec& option, OptionValue value);

}  // namespace replaycore
