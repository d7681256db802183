#pragma once
// CPython fast-call functions bound to one C++ object, for the calls a training loop makes on
// every step (add and sample). pybind11's dispatcher (its overload walk, argument loaders and a
// type-registry lookup for `self`) costs about 0.1 us a call when its code and data are cached,
// and several microseconds right after a training step has evicted them. A METH_FASTCALL
// function whose self is a capsule holding the object's address skips all of that
// (docs/performance.md, *Cold calls*).
//
// Lifetime: the capsule holds a strong reference to the Python object that owns the target, so
// the function keeps the target alive. Like every CPython call, it runs with the GIL held.
#include <pybind11/pybind11.h>

#include <cstdint>

namespace replaycore::bindings {

namespace py = pybind11;

// Inside a catch block: sets the Python error for the exception being handled, mapped as
// pybind11 maps them (its own exception types as they say; std::invalid_argument, length_error,
// domain_error and range_error -> ValueError; out_of_range -> IndexError; overflow_error ->
// OverflowError; bad_alloc -> MemoryError; anything else -> RuntimeError).
void set_error_from_current_exception();

// Matches a fast call's arguments to the parameters `names` (by position, then by keyword):
// out[i] is the argument for names[i], or null where an optional one was not given. Throws
// py::type_error naming the problem for too many, unknown, repeated or missing (one of the
// first `required`) arguments.
void match_arguments(const char* function, const char* const* names, int count, int required, PyObject* const* args,
                     Py_ssize_t nargs, PyObject* kwnames, PyObject** out);

// Python scalars as pybind11's casters take them, with errors that name the parameter:
// an integer is an int or anything with __index__ (a numpy integer), not a float;
// a number is anything with __float__ or __index__;
// a flag is True/False, None (false), or anything with __bool__ as a number (a numpy bool).
int64_t integer_argument(PyObject* value, const char* name);
double number_argument(PyObject* value, const char* name);
bool flag_argument(PyObject* value, const char* name);

namespace detail {
template <class Target, PyObject* (Target::*Method)(PyObject* const*, Py_ssize_t, PyObject*)>
PyObject* fast_call_entry(PyObject* capsule, PyObject* const* args, Py_ssize_t nargs, PyObject* kwnames) {
  auto* target = static_cast<Target*>(PyCapsule_GetPointer(capsule, nullptr));
  try {
    return (target->*Method)(args, nargs, kwnames);
  } catch (...) {
    set_error_from_current_exception();
    return nullptr;
  }
}

// The capsule (target's address; context: a strong reference to owner) and the function.
py::object make_bound_function(PyMethodDef* def, py::handle owner, void* target);
}  // namespace detail

// A Python function `name` that calls (target.*Method)(args, nargs, kwnames); `owner` is the
// Python object that owns `target`. Each (Target, Method) pair keeps one name and docstring.
template <class Target, PyObject* (Target::*Method)(PyObject* const*, Py_ssize_t, PyObject*)>
py::object bound_fast_call(py::handle owner, Target& target, const char* name, const char* doc) {
  static PyMethodDef def = {name, reinterpret_cast<PyCFunction>(
                                      reinterpret_cast<void (*)()>(&detail::fast_call_entry<Target, Method>)),
                            METH_FASTCALL | METH_KEYWORDS, doc};
  return detail::make_bound_function(&def, owner, &target);
}

}  // namespace replaycore::bindings
