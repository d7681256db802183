#include "dict_observations.hpp"

#include <cstring>

namespace replaycore::bindings {

DictObservations::DictObservations(const std::vector<ObsColumn>& columns, int64_t stack_column) {
  const std::vector<int64_t> offsets = column_offsets(columns, stack_column);
  for (size_t i = 0; i < columns.size(); ++i) {
    const ObsColumn& column = columns[i];
    columns_.push_back(Column{py::str(column.name), column.name, Shape(column.shape.begin(), column.shape.end()),
                              column.dtype, static_cast<size_t>(offsets[i]), static_cast<size_t>(column.bytes())});
  }
  packed_bytes_ = static_cast<size_t>(replaycore::packed_bytes(columns));
}

std::string DictObservations::expected_keys() const {
  std::string keys;
  for (const Column& column : columns_) keys += std::string(keys.empty() ? "'" : ", '") + column.name + "'";
  return keys;
}

void DictObservations::refuse_key(const std::string& what, py::handle key, const char* name) const {
  throw py::value_error(std::string(name) + ": " + what + " " + std::string(py::repr(key)) + "; expected the keys " +
                        expected_keys());
}

std::vector<uint8_t> DictObservations::pack(py::handle value, py::ssize_t& rows, const char* name) const {
  static const py::object mapping_type = py::module_::import("collections.abc").attr("Mapping");
  if (!PyDict_Check(value.ptr()) && !py::isinstance(value, mapping_type)) {
    throw py::type_error(std::string(name) + ": expected a dict with the keys " + expected_keys() + ", got " +
                         std::string(py::str(py::type::handle_of(value).attr("__name__"))));
  }
  const py::object mapping = py::reinterpret_borrow<py::object>(value);
  // A dict with as many keys as there are columns, each found, has no other key: the common
  // case skips the scan for unexpected keys.
  const bool dict = PyDict_Check(value.ptr());
  bool scan = !dict || PyDict_GET_SIZE(value.ptr()) != static_cast<py::ssize_t>(columns_.size());
  std::vector<py::object> values;
  values.reserve(columns_.size());
  for (const Column& column : columns_) {
    PyObject* item = dict ? PyDict_GetItemWithError(value.ptr(), column.key.ptr()) : nullptr;
    if (item == nullptr && PyErr_Occurred()) throw py::error_already_set();
    if (item == nullptr) {
      scan = true;
      break;
    }
    values.push_back(py::reinterpret_borrow<py::object>(item));
  }
  if (scan) {
    for (const py::handle key : mapping.attr("keys")()) {
      bool known = false;
      for (const Column& column : columns_) known = known || column.key.equal(key);
      if (!known) refuse_key("unexpected key", key, name);
    }
    values.clear();
    for (const Column& column : columns_) {
      if (!PyMapping_HasKey(mapping.ptr(), column.key.ptr())) refuse_key("missing key", column.key, name);
      values.push_back(mapping[column.key]);
    }
  }
  std::vector<py::array> arrays;
  arrays.reserve(columns_.size());
  for (size_t c = 0; c < columns_.size(); ++c) {
    const Column& column = columns_[c];
    const std::string label = std::string(name) + "['" + column.name + "']";
    arrays.push_back(observations(values[c], column.dtype, column.shape, rows, label.c_str()));
    if (rows == kAnyRows) rows = arrays.back().shape(0);  // the first column sets the batch's length
  }
  const size_t count = rows == kSingle ? 1 : static_cast<size_t>(rows);
  std::vector<uint8_t> frames(count * packed_bytes_);
  for (size_t c = 0; c < columns_.size(); ++c) {
    const Column& column = columns_[c];
    const auto* from = static_cast<const uint8_t*>(arrays[c].data());
    for (size_t row = 0; row < count; ++row) {
      std::memcpy(frames.data() + row * packed_bytes_ + column.offset, from + row * column.bytes, column.bytes);
    }
  }
  return frames;
}

std::pair<size_t, size_t> DictObservations::column_range(const std::string& key, const char* name) const {
  for (const Column& column : columns_) {
    if (column.name == key) return {column.offset, column.bytes};
  }
  throw py::value_error(std::string(name) + ": expected one of the columns " + expected_keys() + ", got '" + key + "'");
}

py::dict DictObservations::split(const uint8_t* frames, py::ssize_t rows) const {
  py::dict out;
  for (const Column& column : columns_) {
    Shape dims{rows};
    dims.insert(dims.end(), column.shape.begin(), column.shape.end());
    py::array array = empty_array(numpy_type_num(column.dtype), static_cast<int>(dims.size()), dims.data());
    auto* to = static_cast<uint8_t*>(array.mutable_data());
    for (py::ssize_t row = 0; row < rows; ++row) {
      std::memcpy(to + static_cast<size_t>(row) * column.bytes,
                  frames + static_cast<size_t>(row) * packed_bytes_ + column.offset, column.bytes);
    }
    out[column.key] = array;
  }
  return out;
}

py::list DictObservations::spec() const {
  py::list out;
  for (const Column& column : columns_) {
    py::tuple shape(column.shape.size());
    for (size_t i = 0; i < column.shape.size(); ++i) shape[i] = py::int_(column.shape[i]);
    out.append(py::make_tuple(column.key, shape, numpy_dtype(column.dtype)));
  }
  return out;
}

py::list DictObservations::names(const std::vector<int64_t>& column_numbers) const {
  py::list out;
  if (column_numbers.empty()) {
    for (const Column& column : columns_) out.append(column.key);
  }
  for (const int64_t c : column_numbers) out.append(columns_[static_cast<size_t>(c)].key);
  return out;
}

}  // namespace replaycore::bindings
