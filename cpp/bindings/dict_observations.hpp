#pragma once
// Dict observations at the Python boundary: a dict of one array per column (obs_columns.hpp)
// is checked column by column and packed into the frames the core stores; packed frames read
// back are split into a dict of fresh arrays. Every message names the argument and the key:
// "obs['desired_goal']: expected shape (3,), got (2,)".
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>
#include <utility>
#include <vector>

#include "numpy_inputs.hpp"
#include "replaycore/obs_columns.hpp"

namespace replaycore::bindings {

class DictObservations {
 public:
  // `stack_column` as in column_offsets (obs_columns.hpp).
  explicit DictObservations(const std::vector<ObsColumn>& columns, int64_t stack_column = -1);

  bool empty() const { return columns_.empty(); }
  size_t packed_bytes() const { return packed_bytes_; }

  // `value`'s packed frames, after checking it: a mapping with exactly the columns' keys (a
  // missing or extra key is a ValueError naming it), each value as observations() requires
  // for its column's shape and dtype (named "<name>['<key>']"). `rows` is kSingle (one
  // observation), kAnyRows (a batch whose length the first column sets: written back) or the
  // exact number of rows. O(rows * packed bytes).
  std::vector<uint8_t> pack(py::handle value, py::ssize_t& rows, const char* name) const;

  // A dict of one new array per column, (rows, *shape) in its dtype, from `rows` packed frames.
  py::dict split(const uint8_t* frames, py::ssize_t rows) const;

  // Where column `key` lies in a packed frame: (offset, bytes); a ValueError naming `name` and
  // the columns when there is no such column.
  std::pair<size_t, size_t> column_range(const std::string& key, const char* name) const;

  // [(name, shape, dtype)] in column order, as obs_spec was given.
  py::list spec() const;
  // The names of `column_numbers` (every column when empty).
  py::list names(const std::vector<int64_t>& column_numbers) const;

 private:
  struct Column {
    py::str key;
    std::string name;
    Shape shape;
    ObsDtype dtype;
    size_t offset;
    size_t bytes;
  };
  [[noreturn]] void refuse_key(const std::string& what, py::handle key, const char* name) const;
  std::string expected_keys() const;

  std::vector<Column> columns_;
  size_t packed_bytes_ = 0;
};

}  // namespace replaycore::bindings
