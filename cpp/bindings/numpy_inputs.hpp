#pragma once
// Conversion of Python inputs to the c-contiguous numpy arrays the core reads.
// Every check raises TypeError (wrong kind of value) or ValueError (wrong shape or value)
// with a message naming the argument, what was expected and what was given.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>
#include <vector>

#include "replaycore/obs_dtype.hpp"

namespace replaycore::bindings {

namespace py = pybind11;
using Shape = std::vector<py::ssize_t>;

std::string shape_str(const Shape& shape);

// A new, uninitialised c-contiguous array of numpy type number `type_num`, made directly
// through numpy's C API. O(1) besides the allocation.
py::array empty_array(int type_num, int nd, const py::ssize_t* dims);
int numpy_type_num(ObsDtype dtype);
py::dtype numpy_dtype(ObsDtype dtype);
ObsDtype obs_dtype_from(const py::dtype& dtype);  // TypeError unless uint8, bool or float32

// Observations of exactly `dtype`: an ndarray of another dtype is a TypeError (no silent
// casts); a non-contiguous ndarray or a non-array value (list, tensor) is copied.
// `rows` < 0: a single observation of `shape`; rows == kAnyRows: a batch with any leading
// length; otherwise a batch of exactly `rows`.
constexpr py::ssize_t kSingle = -1;
constexpr py::ssize_t kAnyRows = -2;
py::array observations(py::handle value, ObsDtype dtype, const Shape& shape, py::ssize_t rows, const char* name);

// 1-D columns of `rows` entries. Integers (any integer dtype) for int64; integers or floats for
// the floating columns; bools or integers for bool.
py::array_t<int64_t> int64_column(py::handle value, py::ssize_t rows, const char* name);
py::array_t<float> float32_column(py::handle value, py::ssize_t rows, const char* name);
py::array_t<double> float64_column(py::handle value, py::ssize_t rows, const char* name);
py::array_t<bool> bool_column(py::handle value, py::ssize_t rows, const char* name);

}  // namespace replaycore::bindings
