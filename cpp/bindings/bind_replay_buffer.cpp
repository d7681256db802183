// Python binding of the replay buffer core (replaycore._core.ReplayCore). Converts and checks
// numpy inputs, allocates numpy outputs, and releases the GIL around batch work.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstring>
#include <limits>
#include <memory>
#include <string>

#include "dict_observations.hpp"
#include "numpy_inputs.hpp"
#include "replaycore/options.hpp"
#include "replaycore/replay_buffer.hpp"
#include "replaycore/serialization.hpp"
#include "sample_batches.hpp"

namespace replaycore::bindings {

namespace {

// A batch size from Python, 1 to 2^24: the upper bound keeps a typo from allocating (and then
// writing) terabytes.
int64_t batch_size_scalar(py::handle value) {
  constexpr int64_t kMaxBatch = int64_t{1} << 24;
  return integer_scalar(value, "batch_size", 1, kMaxBatch);
}

SamplerKind parse_sampler(const std::string& name) {
  if (const SamplerSpec* spec = find_sampler(name)) return spec->kind;
  std::string expected;
  for (const SamplerSpec& spec : sampler_specs())
    expected += std::string(expected.empty() ? "'" : ", '") + spec.name + "'";
  throw py::value_error("sampler: expected one of " + expected + ", got '" + name + "'");
}

GoalStrategy parse_goal_strategy(const std::string& name) {
  if (name == "future") return GoalStrategy::future;
  if (name == "final") return GoalStrategy::final;
  if (name == "episode") return GoalStrategy::episode;
  throw py::value_error("goal_selection_strategy: expected 'future', 'final' or 'episode', got '" + name + "'");
}

CountKind parse_count_kind(const std::string& name) {
  if (name == "transition") return CountKind::transition;
  if (name == "state") return CountKind::state;
  if (name == "state_action") return CountKind::state_action;
  throw py::value_error("kind: expected 'transition', 'state' or 'state_action', got '" + name + "'");
}

// Global indices come and go as int64 numpy arrays (indices stay far below 2^63).
py::array_t<int64_t> index_column(py::handle value, const char* name) {
  py::array array = py::isinstance<py::array>(value)
                        ? py::reinterpret_borrow<py::array>(value)
                        : py::array(py::module_::import("numpy").attr("asarray")(host_value(value)));
  if (array.ndim() == 0) array = array.attr("reshape")(1);
  auto indices = int64_column(array, array.ndim() == 1 ? array.shape(0) : -1, name);
  const int64_t* data = indices.data();
  for (py::ssize_t i = 0; i < indices.shape(0); ++i) {
    if (data[i] < 0) {
      throw py::value_error(std::string(name) + ": indices must be >= 0, got " + std::to_string(data[i]) +
                            " at position " + std::to_string(i));
    }
  }
  return indices;
}

const uint64_t* as_indices(const py::array_t<int64_t>& indices) {
  return reinterpret_cast<const uint64_t*>(indices.data());
}

// The row named `name`, if `sampler` reads it; TypeError otherwise (as for an unexpected keyword),
// naming the samplers that read it.
const OptionSpec& option_for(SamplerKind sampler, const std::string& name) {
  const OptionSpec* option = find_option(name);
  if (option == nullptr) {
    std::string expected;
    for (const OptionSpec& o : option_specs()) expected += std::string(expected.empty() ? "" : ", ") + o.name;
    throw py::type_error(name + ": no such option; expected some of " + expected);
  }
  if (!reads(*option, sampler)) {
    std::string readers;
    for (const SamplerSpec& spec : sampler_specs()) {
      if (reads(*option, spec.kind)) readers += std::string(readers.empty() ? "'" : ", '") + spec.name + "'";
    }
    throw py::type_error(name + ": sampler '" + sampler_spec(sampler).name + "' does not read it; it is an option of " +
                         readers);
  }
  return *option;
}

// A Python value as the row's type: a real number (not a bool or a string), an integer, or one
// of the choices' names. TypeError for another kind of value; the range is check_option's.
OptionValue option_value(const OptionSpec& option, py::handle value) {
  switch (option.type) {
    case OptionType::real: {
      const bool real = !PyBool_Check(value.ptr()) && !PyUnicode_Check(value.ptr()) &&
                        (PyFloat_Check(value.ptr()) || PyLong_Check(value.ptr()) || py::hasattr(value, "__float__"));
      if (!real) {
        throw py::type_error(std::string(option.name) + ": expected a real number, got " +
                             py::str(py::type::of(value).attr("__name__")).cast<std::string>());
      }
      const double x = PyFloat_AsDouble(value.ptr());
      if (x == -1.0 && PyErr_Occurred()) throw py::error_already_set();
      return x;
    }
    case OptionType::integer:
      return integer_scalar(value, option.name, std::numeric_limits<int64_t>::min(),
                            std::numeric_limits<int64_t>::max());
    case OptionType::choice:
      if (!PyUnicode_Check(value.ptr())) {
        throw py::type_error(std::string(option.name) + ": expected a string, got " +
                             py::str(py::type::of(value).attr("__name__")).cast<std::string>());
      }
      return parse_choice(option, value.cast<std::string>());
  }
  throw std::logic_error("unknown option type");
}

py::object option_object(const OptionSpec& option, OptionValue value) {
  switch (option.type) {
    case OptionType::real:
      return py::float_(std::get<double>(value));
    case OptionType::integer:
      return py::int_(std::get<int64_t>(value));
    case OptionType::choice:
      break;
  }
  return py::str(option.choices[static_cast<size_t>(std::get<int64_t>(value))]);
}

// Every option's value in `config`, by name, in table order.
py::dict option_dict(const ReplayConfig& config) {
  py::dict out;
  for (const OptionSpec& option : option_specs()) out[option.name] = option_object(option, option.get(config));
  return out;
}

// The option table for Python: name -> {type, default, choices, samplers (core names), bits}.
py::dict option_table() {
  const ReplayConfig defaults;
  static const char* const kTypes[] = {"real", "integer", "choice"};
  py::dict out;
  for (const OptionSpec& option : option_specs()) {
    py::dict row;
    row["type"] = kTypes[static_cast<int>(option.type)];
    row["default"] = option_object(option, option.get(defaults));
    py::list choices;
    for (const char* choice : option.choices) choices.append(choice);
    row["choices"] = py::tuple(choices);
    py::list samplers;
    for (const SamplerSpec& spec : sampler_specs()) {
      if (reads(option, spec.kind)) samplers.append(spec.name);
    }
    row["samplers"] = py::tuple(samplers);
    row["bits"] = option.bits;
    out[option.name] = row;
  }
  return out;
}

class PyReplay {
 public:
  // The storage settings as arguments, the sampler options (the option table's rows) as keywords.
  PyReplay(const std::string& sampler, int64_t capacity, const Shape& obs_shape, const py::object& obs_dtype,
           int64_t num_envs, uint64_t seed, std::shared_ptr<StateEncoder> encoder, const Shape& action_shape,
           const py::object& action_dtype, int64_t frame_stack, int64_t frame_axis, const py::object& obs_spec,
           const py::object& state_keys, const py::object& frame_key, const py::object& extra_spec,
           const py::kwargs& options)
      : PyReplay(std::make_unique<ReplayBuffer>(
            make_config(sampler, capacity, obs_shape, obs_dtype_from(py::dtype::from_args(obs_dtype)), num_envs, seed,
                        action_shape, action_dtype_from(py::dtype::from_args(action_dtype)), frame_stack, frame_axis,
                        obs_spec, state_keys, frame_key, extra_spec, options),
            std::move(encoder))) {}

  explicit PyReplay(std::unique_ptr<ReplayBuffer> core)
      : obs_shape_(core->config().obs_shape.begin(), core->config().obs_shape.end()),
        dtype_(core->config().dtype),
        action_shape_(core->config().action_shape.begin(), core->config().action_shape.end()),
        action_dtype_(core->config().action_dtype),
        scalar_actions_(default_actions(core->config())),
        batches_(dtype_, obs_shape_, action_dtype_, action_shape_),
        columns_(core->config().obs_columns, core->config().stack_column),
        extras_(core->config().extra_columns),
        core_(std::move(core)) {}

  // Every argument is checked before anything is added, so a refused add changes nothing.
  void add(py::handle obs, py::handle action, py::handle reward, py::handle next_obs, py::handle terminated,
           py::handle truncated, py::handle extra) {
    if (!columns_.empty()) return add_columns(obs, action, reward, next_obs, terminated, truncated, extra);
    const py::array o = observations(obs, dtype_, obs_shape_, kSingle, "obs");
    const py::array n = observations(next_obs, dtype_, obs_shape_, kSingle, "next_obs");
    add_one(static_cast<const uint8_t*>(o.data()), static_cast<const uint8_t*>(n.data()), action, reward, terminated,
            truncated, extra);
  }

  // add() of dict observations: each column checked, then packed into the frames the core stores.
  void add_columns(py::handle obs, py::handle action, py::handle reward, py::handle next_obs, py::handle terminated,
                   py::handle truncated, py::handle extra) {
    py::ssize_t single = kSingle;
    const std::vector<uint8_t> o = columns_.pack(obs, single, "obs");
    const std::vector<uint8_t> n = columns_.pack(next_obs, single, "next_obs");
    add_one(o.data(), n.data(), action, reward, terminated, truncated, extra);
  }

  // The extra columns of `rows` transitions (kSingle: one) packed into rows, after checking
  // `extra` as DictObservations::pack does ("extra['h']: ..."); empty for a buffer without extra
  // columns, which refuses anything but None.
  std::vector<uint8_t> extra_rows(py::handle extra, py::ssize_t rows) const {
    if (extras_.empty()) {
      if (extra.is_none()) return {};
      throw py::type_error("extra: this buffer has no extra columns (extra_spec=None), got " +
                           std::string(py::str(py::type::handle_of(extra).attr("__name__"))) +
                           "; declare them with extra_spec to store them");
    }
    return extras_.pack(extra, rows, "extra");
  }

  // The rest of add(), after the observations: the action, the scalars and the extra columns,
  // checked, then the add.
  void add_one(const uint8_t* o, const uint8_t* n, py::handle action, py::handle reward, py::handle terminated,
               py::handle truncated, py::handle extra) {
    // A discrete action (the common case) without a numpy conversion (nor an empty py::array,
    // whose default constructor makes a numpy array).
    int64_t discrete = 0;
    const uint8_t* action_bytes = reinterpret_cast<const uint8_t*>(&discrete);
    py::object converted;  // keeps a converted action alive until the add
    if (scalar_actions_) {
      discrete = integer_scalar(action, "action", 0, std::numeric_limits<int64_t>::max());
    } else {
      const py::array a = actions(action, action_dtype_, action_shape_, kSingle, "action");
      action_bytes = static_cast<const uint8_t*>(a.data());
      converted = a;
    }
    const float r = finite_float32_scalar(reward, "reward");
    const bool d = bool_scalar(terminated, "terminated");
    const bool t = bool_scalar(truncated, "truncated");
    const std::vector<uint8_t> e = extra_rows(extra, kSingle);
    core_->add(1, o, n, action_bytes, &r, &d, &t, e.empty() ? nullptr : e.data());
  }

  void add_batch(py::handle obs, py::handle action, py::handle reward, py::handle next_obs, py::handle terminated,
                 py::handle truncated, py::handle extra) {
    if (!columns_.empty()) return add_batch_columns(obs, action, reward, next_obs, terminated, truncated, extra);
    const py::array o = observations(obs, dtype_, obs_shape_, kAnyRows, "obs");
    const py::ssize_t rows = o.shape(0);
    const py::array n = observations(next_obs, dtype_, obs_shape_, rows, "next_obs");
    add_rows(rows, static_cast<const uint8_t*>(o.data()), static_cast<const uint8_t*>(n.data()), action, reward,
             terminated, truncated, extra);
  }

  void add_batch_columns(py::handle obs, py::handle action, py::handle reward, py::handle next_obs,
                         py::handle terminated, py::handle truncated, py::handle extra) {
    py::ssize_t rows = kAnyRows;
    const std::vector<uint8_t> o = columns_.pack(obs, rows, "obs");
    const std::vector<uint8_t> n = columns_.pack(next_obs, rows, "next_obs");
    add_rows(rows, o.data(), n.data(), action, reward, terminated, truncated, extra);
  }

  // The rest of add_batch(), after the `rows` observations: the actions, rewards, flags and
  // extra columns, checked against `rows`, then the add.
  void add_rows(py::ssize_t rows, const uint8_t* o, const uint8_t* n, py::handle action, py::handle reward,
                py::handle terminated, py::handle truncated, py::handle extra) {
    const py::array a = actions(action, action_dtype_, action_shape_, rows, "action");
    const auto r = finite_float32_column(reward, rows, "reward");
    const auto d = bool_column(terminated, rows, "terminated");
    py::array_t<bool> t;
    if (!truncated.is_none()) t = bool_column(truncated, rows, "truncated");
    const std::vector<uint8_t> e = extra_rows(extra, rows);
    py::gil_scoped_release release;
    core_->add(rows, o, n, static_cast<const uint8_t*>(a.data()), r.data(), d.data(),
               truncated.is_none() ? nullptr : t.data(), e.empty() ? nullptr : e.data());
  }

  py::object sample(py::handle batch_size_value) {
    const int64_t batch_size = batch_size_scalar(batch_size_value);
    SampleOutput out;
    py::object batch = batches_.take(static_cast<py::ssize_t>(batch_size), out);
    std::vector<uint8_t> extra(static_cast<size_t>(batch_size * core_->extra_row_bytes()));
    out.extra = extra.empty() ? nullptr : extra.data();
    {
      py::gil_scoped_release release;
      core_->sample(batch_size, out);
    }
    if (columns_.empty() && extras_.empty()) return batch;
    // The packed frames (rows) the core gathered, split into one array per column.
    const py::ssize_t rows = static_cast<py::ssize_t>(batch_size);
    return with_fields(batch, columns_.empty() ? py::object() : columns_.split(out.obs, rows),
                       columns_.empty() ? py::object() : columns_.split(out.next_obs, rows), extra_dict(extra, rows));
  }

  // The extra columns of `rows` gathered rows as a dict of arrays (rows, *shape); None without.
  py::object extra_dict(const std::vector<uint8_t>& rows_bytes, py::ssize_t rows) const {
    if (extras_.empty()) return py::none();
    return extras_.split(rows_bytes.data(), rows);
  }

  // sample() plus hindsight goals (ReplayBuffer::sample_with_goals): (batch, goal index per row
  // (-1: not relabeled), next_obs of each row's goal index (a dict for dict observations)).
  // With dict observations and `achieved_key`/`desired_key` (two columns of one size), the
  // relabeling is done here instead: each relabeled row's obs and next_obs `desired_key` become
  // its goal's next_obs `achieved_key`, and the third item is None.
  py::tuple sample_with_goals(py::handle batch_size_value, const std::string& strategy_name,
                              py::handle relabel_count_value, const py::object& achieved_key,
                              const py::object& desired_key) {
    const int64_t batch_size = batch_size_scalar(batch_size_value);
    const GoalStrategy strategy = parse_goal_strategy(strategy_name);
    const int64_t relabel_count = integer_scalar(relabel_count_value, "relabel_count", 0, batch_size);
    const bool relabel_here = !achieved_key.is_none() || !desired_key.is_none();
    std::pair<size_t, size_t> achieved{0, 0};
    std::pair<size_t, size_t> desired{0, 0};
    if (relabel_here) {
      if (columns_.empty())
        throw py::value_error("achieved_key: names a column of dict observations; this buffer has arrays");
      achieved = columns_.column_range(py::cast<std::string>(achieved_key), "achieved_key");
      desired = columns_.column_range(py::cast<std::string>(desired_key), "desired_key");
      if (achieved.second != desired.second) {
        throw py::value_error("desired_key: expected a column of the achieved goal's size (" +
                              std::to_string(achieved.second) + " bytes), got " + std::to_string(desired.second));
      }
    }
    SampleOutput out;
    py::object batch = batches_.take(static_cast<py::ssize_t>(batch_size), out);
    const py::ssize_t rows = static_cast<py::ssize_t>(batch_size);
    std::vector<uint8_t> extra(static_cast<size_t>(batch_size * core_->extra_row_bytes()));
    out.extra = extra.empty() ? nullptr : extra.data();
    py::array_t<int64_t> goals(rows);
    const size_t frame_bytes = static_cast<size_t>(core_->frame_bytes());
    std::vector<uint8_t> goal_frames(static_cast<size_t>(batch_size) * frame_bytes);
    {
      py::gil_scoped_release release;
      core_->sample_with_goals(batch_size, out, strategy, relabel_count, goals.mutable_data(), goal_frames.data());
      if (relabel_here) {
        const int64_t* goal = goals.data();
        for (int64_t row = 0; row < batch_size; ++row) {
          if (goal[row] < 0) continue;
          const size_t at = static_cast<size_t>(row) * frame_bytes;
          std::memcpy(out.obs + at + desired.first, goal_frames.data() + at + achieved.first, achieved.second);
          std::memcpy(out.next_obs + at + desired.first, goal_frames.data() + at + achieved.first, achieved.second);
        }
      }
    }
    if (!extras_.empty()) batch = with_fields(batch, py::object(), py::object(), extra_dict(extra, rows));
    if (columns_.empty()) {
      Shape frame_shape{rows};
      frame_shape.insert(frame_shape.end(), obs_shape_.begin(), obs_shape_.end());
      py::array goal_next_obs(numpy_dtype(dtype_), frame_shape);
      std::memcpy(goal_next_obs.mutable_data(), goal_frames.data(), goal_frames.size());
      return py::make_tuple(batch, goals, goal_next_obs);
    }
    batch = with_fields(batch, columns_.split(out.obs, rows), columns_.split(out.next_obs, rows));
    if (relabel_here) return py::make_tuple(batch, goals, py::none());
    return py::make_tuple(batch, goals, columns_.split(goal_frames.data(), rows));
  }

  // Sequences (ReplayBuffer::sample_sequences): (obs, action, reward, next_obs, terminated,
  // truncated, mask, weight, start, extra), each per-step field (batch_size, burn_in + length,
  // ...), weight and start (batch_size,); dict observations and the extra columns come back as
  // dicts of such arrays (extra None without extra columns).
  py::tuple sample_sequences(py::handle batch_size_value, py::handle length_value, py::handle burn_in_value,
                             py::handle pad_value) {
    constexpr int64_t kMaxSteps = int64_t{1} << 26;  // batch_size * (burn_in + length): a typo allocates nothing
    const int64_t batch_size = batch_size_scalar(batch_size_value);
    constexpr int64_t kAny = std::numeric_limits<int64_t>::max();
    const int64_t length = integer_scalar(length_value, "length", 1, kAny);
    const int64_t burn_in = integer_scalar(burn_in_value, "burn_in", 0, kAny);
    const bool pad = bool_scalar(pad_value, "pad");
    const int64_t capacity = core_->capacity();
    if (burn_in > capacity || length > capacity - burn_in) {  // the core's check, before the allocation
      throw py::value_error("length: expected burn_in + length <= capacity (" + std::to_string(capacity) +
                            "), got burn_in=" + std::to_string(burn_in) + ", length=" + std::to_string(length));
    }
    const int64_t steps = burn_in + length;
    if (steps > kMaxSteps / batch_size) {
      throw py::value_error("length: expected batch_size * (burn_in + length) <= " + std::to_string(kMaxSteps) +
                            ", got " + std::to_string(batch_size) + " * " + std::to_string(steps));
    }
    const py::ssize_t rows = static_cast<py::ssize_t>(batch_size);
    const py::ssize_t width = static_cast<py::ssize_t>(steps);
    const py::ssize_t cells = rows * width;
    // Array observations are gathered straight into their arrays; dict observations' packed
    // frames into scratch, then split into columns.
    const size_t frame_bytes = static_cast<size_t>(core_->frame_bytes());
    Shape frame_shape{rows, width};
    frame_shape.insert(frame_shape.end(), obs_shape_.begin(), obs_shape_.end());
    const Shape array_shape = columns_.empty() ? frame_shape : Shape{0};
    py::array obs_array(numpy_dtype(dtype_), array_shape);
    py::array next_array(numpy_dtype(dtype_), array_shape);
    std::vector<uint8_t> packed_obs(columns_.empty() ? 0 : static_cast<size_t>(cells) * frame_bytes);
    std::vector<uint8_t> packed_next(packed_obs.size());
    Shape action_dims{rows, width};
    action_dims.insert(action_dims.end(), action_shape_.begin(), action_shape_.end());
    py::array actions(numpy_dtype(action_dtype_), action_dims);
    py::array_t<float> rewards({rows, width});
    py::array_t<bool> terminated({rows, width});
    py::array_t<bool> truncated({rows, width});
    py::array_t<bool> mask({rows, width});
    py::array_t<float> weights(rows);
    py::array_t<int64_t> starts(rows);
    SequenceOutput out;
    out.starts = reinterpret_cast<uint64_t*>(starts.mutable_data());
    out.weights = weights.mutable_data();
    out.mask = mask.mutable_data();
    out.obs = columns_.empty() ? static_cast<uint8_t*>(obs_array.mutable_data()) : packed_obs.data();
    out.next_obs = columns_.empty() ? static_cast<uint8_t*>(next_array.mutable_data()) : packed_next.data();
    out.actions = static_cast<uint8_t*>(actions.mutable_data());
    out.rewards = rewards.mutable_data();
    out.terminated = terminated.mutable_data();
    out.truncated = truncated.mutable_data();
    std::vector<uint8_t> extra(static_cast<size_t>(cells * core_->extra_row_bytes()));
    out.extra = extra.empty() ? nullptr : extra.data();
    {
      py::gil_scoped_release release;
      core_->sample_sequences(batch_size, length, burn_in, out, pad);
    }
    const py::object extra_columns =
        extras_.empty() ? py::object(py::none())
                        : py::object(sequence_columns(extras_.split(extra.data(), cells), rows, width));
    if (columns_.empty()) {
      return py::make_tuple(obs_array, actions, rewards, next_array, terminated, truncated, mask, weights, starts,
                            extra_columns);
    }
    return py::make_tuple(sequence_columns(columns_.split(packed_obs.data(), cells), rows, width), actions, rewards,
                          sequence_columns(columns_.split(packed_next.data(), cells), rows, width), terminated,
                          truncated, mask, weights, starts, extra_columns);
  }

  // Each column of `flat` ((rows * width, ...) arrays) as (rows, width, ...).
  static py::dict sequence_columns(const py::dict& flat, py::ssize_t rows, py::ssize_t width) {
    py::dict out;
    for (const auto& [name, value] : flat) {
      const auto column = py::reinterpret_borrow<py::array>(value);
      Shape shape{rows, width};
      for (py::ssize_t axis = 1; axis < column.ndim(); ++axis) shape.push_back(column.shape(axis));
      out[name] = column.attr("reshape")(py::tuple(py::cast(shape)));
    }
    return out;
  }

  // The episodes of live indices: (first live index, last index so far, finished).
  py::tuple episodes(py::handle index) {
    const auto indices = index_column(index, "index");
    const py::ssize_t rows = indices.shape(0);
    py::array_t<int64_t> first(rows);
    py::array_t<int64_t> last(rows);
    py::array_t<bool> finished(rows);
    core_->episodes(rows, as_indices(indices), reinterpret_cast<uint64_t*>(first.mutable_data()),
                    reinterpret_cast<uint64_t*>(last.mutable_data()), finished.mutable_data());
    return py::make_tuple(first, last, finished);
  }

  void update_priorities(py::handle index, py::handle td_error) {
    const auto indices = index_column(index, "index");
    const auto errors = float64_column(td_error, indices.shape(0), "td_error");
    py::gil_scoped_release release;
    core_->update_priorities(indices.shape(0), as_indices(indices), errors.data());
  }

  py::array_t<double> priorities(py::handle index) const {
    const auto indices = index_column(index, "index");
    py::array_t<double> out(indices.shape(0));
    core_->priorities(indices.shape(0), as_indices(indices), out.mutable_data());
    return out;
  }

  py::array_t<int64_t> replay_counts(const std::string& kind) const {
    const CountKind k = parse_count_kind(kind);
    py::array_t<int64_t> out(core_->count_entries(k));
    core_->copy_replay_counts(k, out.mutable_data());
    return out;
  }

  py::array_t<uint64_t> keys(const std::string& kind) const {
    const CountKind k = parse_count_kind(kind);
    py::array_t<uint64_t> out(core_->count_entries(k));
    core_->copy_keys(k, out.mutable_data());
    return out;
  }

  py::array_t<uint64_t> state_keys(py::handle index) const {
    const auto indices = index_column(index, "index");
    py::array_t<uint64_t> out(indices.shape(0));
    core_->state_keys(indices.shape(0), as_indices(indices), out.mutable_data());
    return out;
  }

  // The stored transitions with the given live indices, as (obs, action, reward, next_obs,
  // terminated, truncated, extra), extra None without extra columns.
  py::tuple get(py::handle index) const {
    const auto indices = index_column(index, "index");
    const py::ssize_t rows = indices.shape(0);
    if (!columns_.empty()) return get_columns(indices);
    Shape frame_shape{rows};
    frame_shape.insert(frame_shape.end(), obs_shape_.begin(), obs_shape_.end());
    py::array obs(numpy_dtype(dtype_), frame_shape);
    py::array next_obs(numpy_dtype(dtype_), frame_shape);
    Shape action_dims{rows};
    action_dims.insert(action_dims.end(), action_shape_.begin(), action_shape_.end());
    py::array actions(numpy_dtype(action_dtype_), action_dims);
    py::array_t<float> rewards(rows);
    py::array_t<bool> terminated(rows);
    py::array_t<bool> truncated(rows);
    std::vector<uint8_t> extra(static_cast<size_t>(rows * core_->extra_row_bytes()));
    core_->read(rows, as_indices(indices), static_cast<uint8_t*>(obs.mutable_data()),
                static_cast<uint8_t*>(next_obs.mutable_data()), static_cast<uint8_t*>(actions.mutable_data()),
                rewards.mutable_data(), terminated.mutable_data(), truncated.mutable_data(),
                extra.empty() ? nullptr : extra.data());
    return py::make_tuple(obs, actions, rewards, next_obs, terminated, truncated, extra_dict(extra, rows));
  }

  py::tuple get_columns(const py::array_t<int64_t>& indices) const {
    const py::ssize_t rows = indices.shape(0);
    std::vector<uint8_t> obs(static_cast<size_t>(rows) * columns_.packed_bytes());
    std::vector<uint8_t> next_obs(obs.size());
    Shape action_dims{rows};
    action_dims.insert(action_dims.end(), action_shape_.begin(), action_shape_.end());
    py::array actions(numpy_dtype(action_dtype_), action_dims);
    py::array_t<float> rewards(rows);
    py::array_t<bool> terminated(rows);
    py::array_t<bool> truncated(rows);
    std::vector<uint8_t> extra(static_cast<size_t>(rows * core_->extra_row_bytes()));
    core_->read(rows, as_indices(indices), obs.data(), next_obs.data(), static_cast<uint8_t*>(actions.mutable_data()),
                rewards.mutable_data(), terminated.mutable_data(), truncated.mutable_data(),
                extra.empty() ? nullptr : extra.data());
    return py::make_tuple(columns_.split(obs.data(), rows), actions, rewards, columns_.split(next_obs.data(), rows),
                          terminated, truncated, extra_dict(extra, rows));
  }

  // Checkpoints: streamed to a file (the caller renames it into place), or to bytes (pickle).
  void save(const std::string& path) const {
    py::gil_scoped_release release;
    FileSink sink(path);
    core_->save([&](uint64_t) -> Sink& { return sink; });
    sink.close();
  }

  // The core is read with the GIL released; the wrapper (whose SampleBatches calls numpy) is
  // built once it is held again.
  static PyReplay load(const std::string& path) {
    std::unique_ptr<ReplayBuffer> core;
    {
      py::gil_scoped_release release;
      FileSource source(path);
      core = ReplayBuffer::load(source);
    }
    return PyReplay(std::move(core));
  }

  py::bytes to_bytes() const {
    // Sized and written under one lock, straight into the bytes object: one copy in memory,
    // and no add can slip in between. The GIL stays held: the bytes are allocated inside the
    // lock, and taking the GIL there could deadlock against a thread that holds the GIL while
    // it waits for the lock.
    py::bytes out;
    std::unique_ptr<MemorySink> sink;
    core_->save([&](uint64_t total_bytes) -> Sink& {
      out = py::bytes(nullptr, static_cast<size_t>(total_bytes));
      sink = std::make_unique<MemorySink>(reinterpret_cast<uint8_t*>(PyBytes_AsString(out.ptr())),
                                          static_cast<size_t>(total_bytes));
      return *sink;
    });
    return out;
  }

  static PyReplay from_bytes(const py::bytes& data) {
    char* pointer = nullptr;
    Py_ssize_t size = 0;
    if (PyBytes_AsStringAndSize(data.ptr(), &pointer, &size) != 0) throw py::error_already_set();
    std::unique_ptr<ReplayBuffer> core;
    {
      py::gil_scoped_release release;
      MemorySource source(reinterpret_cast<const uint8_t*>(pointer), static_cast<size_t>(size));
      core = ReplayBuffer::load(source);
    }
    return PyReplay(std::move(core));
  }

  py::dict options() const { return option_dict(core_->current_config()); }

  std::string sampler() const { return sampler_spec(core_->config().sampler).name; }

  // Dict observations' columns as [(name, shape, dtype)], and the names state keys read; None for arrays.
  py::object obs_spec() const { return columns_.empty() ? py::object(py::none()) : py::object(columns_.spec()); }
  // The extra columns as [(name, shape, dtype)], as extra_spec was given; None without.
  py::object extra_spec() const { return extras_.empty() ? py::object(py::none()) : py::object(extras_.spec()); }
  py::object state_columns() const {
    return columns_.empty() ? py::object(py::none()) : py::object(columns_.names(core_->config().state_columns));
  }

  const ReplayBuffer& core() const { return *core_; }
  ReplayBuffer& core() { return *core_; }
  const Shape& obs_shape() const { return obs_shape_; }
  py::dtype obs_dtype() const { return numpy_dtype(dtype_); }
  const Shape& action_shape() const { return action_shape_; }
  py::dtype action_dtype() const { return numpy_dtype(action_dtype_); }

 private:
  static ReplayConfig make_config(const std::string& sampler, int64_t capacity, const Shape& obs_shape, ObsDtype dtype,
                                  int64_t num_envs, uint64_t seed, const Shape& action_shape, ActionDtype action_dtype,
                                  int64_t frame_stack, int64_t frame_axis, const py::object& obs_spec,
                                  const py::object& state_keys, const py::object& frame_key,
                                  const py::object& extra_spec, const py::kwargs& options) {
    ReplayConfig c;
    c.sampler = parse_sampler(sampler);
    c.capacity = capacity;
    c.obs_shape.assign(obs_shape.begin(), obs_shape.end());
    c.dtype = dtype;
    c.num_envs = num_envs;
    c.seed = seed;
    c.action_shape.assign(action_shape.begin(), action_shape.end());
    c.action_dtype = action_dtype;
    c.frame_stack = frame_stack;
    c.frame_axis = frame_axis;
    if (!obs_spec.is_none()) set_columns(c, obs_spec, state_keys, frame_key);
    if (!extra_spec.is_none()) {
      c.extra_columns = column_list(extra_spec, "extra_spec");
      check_columns(c.extra_columns, {}, "extra_spec");  // given, so at least one column; the rest in check_config
    }
    if (obs_spec.is_none() && !state_keys.is_none()) {
      throw py::type_error("state_keys: names columns of dict observations; give obs_spec too");
    }
    if (obs_spec.is_none() && !frame_key.is_none()) {
      throw py::type_error("frame_key: names a column of dict observations; give obs_spec too");
    }
    for (const auto& [key, value] : options) {
      const OptionSpec& option = option_for(c.sampler, py::cast<std::string>(key));
      const OptionValue v = option_value(option, value);
      check_option(option, v, capacity);  // before the set: a value must fit its field
      option.set(c, v);
    }
    return c;
  }

  // The (name, shape, dtype) columns of `spec` (obs_spec, extra_spec), unchecked.
  static std::vector<ObsColumn> column_list(const py::object& spec, const char* argument) {
    std::vector<ObsColumn> columns;
    for (const py::handle item : spec) {
      const auto column = item.cast<py::tuple>();
      if (column.size() != 3) throw py::type_error(std::string(argument) + ": expected (name, shape, dtype) columns");
      const auto shape = column[1].cast<Shape>();
      columns.push_back(ObsColumn{column[0].cast<std::string>(), std::vector<int64_t>(shape.begin(), shape.end()),
                                  obs_dtype_from(py::dtype::from_args(column[2]))});
    }
    return columns;
  }

  // Dict observations: `obs_spec`'s (name, shape, dtype) columns, whose packed frame becomes the
  // stored observation ((packed bytes,) of uint8), and the columns `state_keys` names.
  static void set_columns(ReplayConfig& c, const py::object& obs_spec, const py::object& state_keys,
                          const py::object& frame_key) {
    if (!c.obs_shape.empty()) {
      throw py::type_error("obs_shape: give obs_shape (array observations) or obs_spec (dict observations), not both");
    }
    c.obs_columns = column_list(obs_spec, "obs_spec");
    check_columns(c.obs_columns, {});
    c.obs_shape = {packed_bytes(c.obs_columns)};
    c.dtype = ObsDtype::uint8;
    std::string names;
    for (const ObsColumn& column : c.obs_columns) names += std::string(names.empty() ? "'" : ", '") + column.name + "'";
    if (!frame_key.is_none()) {
      const std::string name = frame_key.cast<std::string>();
      for (size_t i = 0; i < c.obs_columns.size(); ++i) {
        if (c.obs_columns[i].name == name) c.stack_column = static_cast<int64_t>(i);
      }
      if (c.stack_column < 0) {
        throw py::value_error("frame_key: expected the name of one of obs_spec's columns (" + names + "), got '" +
                              name + "'");
      }
    }
    if (state_keys.is_none()) return;
    for (const py::handle key : state_keys) {
      const std::string name = key.cast<std::string>();
      int64_t number = -1;
      for (size_t i = 0; i < c.obs_columns.size(); ++i) {
        if (c.obs_columns[i].name == name) number = static_cast<int64_t>(i);
      }
      if (number < 0) {
        throw py::value_error("state_keys: expected names of obs_spec's columns (" + names + "), got '" + name + "'");
      }
      c.state_columns.push_back(number);
    }
    if (c.state_columns.empty()) throw py::value_error("state_keys: expected at least one column name, got none");
  }

  Shape obs_shape_;
  ObsDtype dtype_;
  Shape action_shape_;
  ActionDtype action_dtype_;
  bool scalar_actions_;       // the default actions: one int64 (add's fast path)
  SampleBatches batches_;     // what sample() returns (touched only with the GIL held)
  DictObservations columns_;  // empty for array observations
  DictObservations extras_;   // the extra columns (the same checks and splits); empty without
  std::unique_ptr<ReplayBuffer> core_;
};

}  // namespace

void bind_replay_buffer(py::module_& m) {
  m.def("_register_batch_type", &register_batch_type, py::arg("batch_type"),
        "Makes ReplayCore.sample return this 9-field named tuple type (replaycore.batch.Batch).");
  m.def(
      "flags",
      [](py::handle value, py::ssize_t rows, const std::string& name) {
        return bool_column(value, rows, name.c_str());
      },
      py::arg("value"), py::arg("rows"), py::arg("name"),
      "add_batch's check of terminated and truncated, for callers that combine flags first (the SB3 buffers): "
      "`rows` bools, or integers or reals that are all 0 or 1, as a bool array.");
  const ReplayConfig defaults;  // the defaults live in one place: ReplayConfig's initialisers
  m.attr("OPTIONS") = option_table();
  m.attr("DEFAULTS") = option_dict(defaults);
  py::dict default_storage;  // the storage options' defaults: one discrete action, no frame stacking
  const py::tuple default_action_shape =
      py::tuple(py::cast(Shape(defaults.action_shape.begin(), defaults.action_shape.end())));
  const std::string default_action_dtype = dtype_name(defaults.action_dtype);
  default_storage["action_shape"] = default_action_shape;
  default_storage["action_dtype"] = default_action_dtype;
  default_storage["frame_stack"] = defaults.frame_stack;
  default_storage["frame_axis"] = defaults.frame_axis;
  // Dict observations: none by default (obs_shape and obs_dtype describe one array).
  default_storage["obs_spec"] = py::none();
  default_storage["state_keys"] = py::none();
  default_storage["frame_key"] = py::none();
  default_storage["extra_spec"] = py::none();  // no extra per-step columns
  m.attr("STORAGE_DEFAULTS") = default_storage;
  py::dict samplers;  // name -> whether it draws by state key (and so needs an encoder)
  for (const SamplerSpec& spec : sampler_specs()) samplers[spec.name] = spec.needs_state_keys;
  m.attr("SAMPLERS") = samplers;
  py::dict sequences_refused;  // name -> why it draws no sequences, for the samplers that draw none
  for (const SamplerSpec& spec : sampler_specs()) {
    if (spec.sequences_refusal) sequences_refused[spec.name] = spec.sequences_refusal;
  }
  m.attr("SEQUENCES_REFUSED") = sequences_refused;
  py::class_<PyReplay>(m, "ReplayCore", "The C++ replay buffer behind replaycore's buffer classes.")
      .def(
          py::init([](const std::string& sampler, int64_t capacity, const Shape& obs_shape, const py::object& obs_dtype,
                      int64_t num_envs, uint64_t seed, std::shared_ptr<StateEncoder> encoder, const Shape& action_shape,
                      const py::object& action_dtype, int64_t frame_stack, int64_t frame_axis,
                      const py::object& obs_spec, const py::object& state_keys, const py::object& frame_key,
                      const py::object& extra_spec, const py::kwargs& options) {
            return std::make_unique<PyReplay>(sampler, capacity, obs_shape, obs_dtype, num_envs, seed,
                                              std::move(encoder), action_shape, action_dtype, frame_stack, frame_axis,
                                              obs_spec, state_keys, frame_key, extra_spec, options);
          }),
          py::arg("sampler"), py::arg("capacity"), py::arg("obs_shape"), py::arg("obs_dtype"), py::arg("num_envs"),
          py::arg("seed"), py::arg("encoder").none(true), py::arg("action_shape") = default_action_shape,
          py::arg("action_dtype") = default_action_dtype, py::arg("frame_stack") = defaults.frame_stack,
          py::arg("frame_axis") = defaults.frame_axis, py::arg("obs_spec") = py::none(),
          py::arg("state_keys") = py::none(), py::arg("frame_key") = py::none(), py::arg("extra_spec") = py::none())
      .def("add", &PyReplay::add, py::arg("obs"), py::arg("action"), py::arg("reward"), py::arg("next_obs"),
           py::arg("terminated"), py::arg("truncated") = py::bool_(false), py::arg("extra") = py::none())
      .def("add_batch", &PyReplay::add_batch, py::arg("obs"), py::arg("action"), py::arg("reward"), py::arg("next_obs"),
           py::arg("terminated"), py::arg("truncated") = py::none(), py::arg("extra") = py::none())
      .def("sample", &PyReplay::sample, py::arg("batch_size"))
      .def("sample_with_goals", &PyReplay::sample_with_goals, py::arg("batch_size"), py::arg("strategy"),
           py::arg("relabel_count"), py::arg("achieved_key") = py::none(), py::arg("desired_key") = py::none())
      .def("sample_sequences", &PyReplay::sample_sequences, py::arg("batch_size"), py::arg("length"),
           py::arg("burn_in") = 0, py::arg("pad") = true)
      .def("episodes", &PyReplay::episodes, py::arg("index"))
      .def("truncate_episodes", [](PyReplay& self) { return self.core().truncate_episodes(); })
      .def("update_priorities", &PyReplay::update_priorities, py::arg("index"), py::arg("td_error"))
      .def("priorities", &PyReplay::priorities, py::arg("index"))
      .def("replay_counts", &PyReplay::replay_counts, py::arg("kind"))
      .def("keys", &PyReplay::keys, py::arg("kind"))
      .def("state_keys", &PyReplay::state_keys, py::arg("index"))
      .def("get", &PyReplay::get, py::arg("index"))
      .def("save", &PyReplay::save, py::arg("path"), "Writes a checkpoint to path (not atomically).")
      .def_static("load", &PyReplay::load, py::arg("path"))
      .def("to_bytes", &PyReplay::to_bytes)
      .def_static("from_bytes", &PyReplay::from_bytes, py::arg("data"))
      .def_property_readonly("options", &PyReplay::options)
      .def_property_readonly("sampler", &PyReplay::sampler)
      .def_property_readonly("obs_spec", &PyReplay::obs_spec)
      .def_property_readonly("state_columns", &PyReplay::state_columns)
      .def_property_readonly("extra_spec", &PyReplay::extra_spec)
      .def_property_readonly("seed", [](const PyReplay& self) { return self.core().config().seed; })
      .def_property_readonly("num_envs", [](const PyReplay& self) { return self.core().config().num_envs; })
      .def("__len__", [](const PyReplay& self) { return self.core().size(); })
      .def_property_readonly("capacity", [](const PyReplay& self) { return self.core().capacity(); })
      .def_property_readonly("obs_shape", [](const PyReplay& self) { return py::tuple(py::cast(self.obs_shape())); })
      .def_property_readonly("obs_dtype", &PyReplay::obs_dtype)
      .def_property_readonly("action_shape",
                             [](const PyReplay& self) { return py::tuple(py::cast(self.action_shape())); })
      .def_property_readonly("action_dtype", &PyReplay::action_dtype)
      .def_property(
          "beta", [](const PyReplay& self) { return self.core().beta(); },
          [](PyReplay& self, double beta) { self.core().set_beta(beta); })
      .def_property_readonly("has_priorities", [](const PyReplay& self) { return self.core().has_priorities(); })
      .def_property_readonly("max_priority", [](const PyReplay& self) { return self.core().max_priority(); })
      .def_property_readonly("num_states", [](const PyReplay& self) { return self.core().num_states(); })
      .def_property_readonly("num_state_actions", [](const PyReplay& self) { return self.core().num_state_actions(); })
      .def_property_readonly("num_terminal_states",
                             [](const PyReplay& self) { return self.core().num_terminal_states(); })
      .def_property_readonly("graph_nodes", [](const PyReplay& self) { return self.core().graph_nodes(); })
      .def_property_readonly("graph_edges", [](const PyReplay& self) { return self.core().graph_edges(); })
      .def_property_readonly("oldest_index", [](const PyReplay& self) { return self.core().oldest_index(); })
      .def_property_readonly("total_added", [](const PyReplay& self) { return self.core().total_added(); })
      .def_property_readonly("pooled_frames", [](const PyReplay& self) { return self.core().pooled_frames(); })
      .def_property_readonly("observation_bytes", [](const PyReplay& self) { return self.core().observation_bytes(); })
      .def_property_readonly("stored_frames", [](const PyReplay& self) { return self.core().stored_frames(); })
      .def_property_readonly("nbytes", [](const PyReplay& self) { return self.core().nbytes(); })
      .def_property_readonly("frame_stack", [](const PyReplay& self) { return self.core().config().frame_stack; })
      .def_property_readonly("frame_axis", [](const PyReplay& self) { return self.core().config().frame_axis; })
      .def_property_readonly("frame_key",
                             [](const PyReplay& self) -> py::object {
                               const ReplayConfig& c = self.core().config();
                               if (c.stack_column < 0) return py::none();
                               return py::str(c.obs_columns[static_cast<size_t>(c.stack_column)].name);
                             })
      .def_property_readonly("encoder", [](const PyReplay& self) { return self.core().encoder(); });
}

}  // namespace replaycore::bindings
