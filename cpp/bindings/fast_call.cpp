#include "fast_call.hpp"

#include <new>
#include <stdexcept>
#include <string>

namespace replaycore::bindings {

void set_error_from_current_exception() {
  try {
    throw;
  } catch (py::error_already_set& error) {
    error.restore();
  } catch (const py::builtin_exception& error) {
    error.set_error();
  } catch (const std::bad_alloc&) {
    PyErr_NoMemory();
  } catch (const std::out_of_range& error) {
    PyErr_SetString(PyExc_IndexError, error.what());
  } catch (const std::overflow_error& error) {
    PyErr_SetString(PyExc_OverflowError, error.what());
  } catch (const std::invalid_argument& error) {
    PyErr_SetString(PyExc_ValueError, error.what());
  } catch (const std::length_error& error) {
    PyErr_SetString(PyExc_ValueError, error.what());
  } catch (const std::domain_error& error) {
    PyErr_SetString(PyExc_ValueError, error.what());
  } catch (const std::range_error& error) {
    PyErr_SetString(PyExc_ValueError, error.what());
  } catch (const std::exception& error) {
    PyErr_SetString(PyExc_RuntimeError, error.what());
  } catch (...) {
    PyErr_SetString(PyExc_RuntimeError, "unknown C++ exception");
  }
}

void match_arguments(const char* function, const char* const* names, int count, int required, PyObject* const* args,
                     Py_ssize_t nargs, PyObject* kwnames, PyObject** out) {
  const std::string prefix = std::string(function) + "() ";
  if (nargs > count) {
    throw py::type_error(prefix + "takes at most " + std::to_string(count) + " arguments, got " +
                         std::to_string(nargs));
  }
  for (int i = 0; i < count; ++i) out[i] = i < nargs ? args[i] : nullptr;
  const Py_ssize_t keywords = kwnames ? PyTuple_GET_SIZE(kwnames) : 0;
  for (Py_ssize_t k = 0; k < keywords; ++k) {
    PyObject* keyword = PyTuple_GET_ITEM(kwnames, k);
    int i = 0;
    while (i < count && PyUnicode_CompareWithASCIIString(keyword, names[i]) != 0) ++i;
    if (i == count) {
      throw py::type_error(prefix + "got an unexpected keyword argument '" + py::str(keyword).cast<std::string>() +
                           "'");
    }
    if (out[i]) throw py::type_error(prefix + "got multiple values for argument '" + names[i] + "'");
    out[i] = args[nargs + k];
  }
  for (int i = 0; i < required; ++i) {
    if (!out[i]) throw py::type_error(prefix + "missing required argument '" + names[i] + "'");
  }
}

namespace {
std::string type_name(PyObject* value) { return Py_TYPE(value)->tp_name; }
}  // namespace

int64_t integer_argument(PyObject* value, const char* name) {
  if (PyLong_CheckExact(value)) {
    int overflow = 0;
    const long long result = PyLong_AsLongLongAndOverflow(value, &overflow);
    if (overflow != 0) {
      throw py::value_error(std::string(name) + ": expected a 64-bit integer, got " + py::str(value).cast<std::string>());
    }
    return result;
  }
  if (PyFloat_Check(value) || !PyIndex_Check(value)) {
    throw py::type_error(std::string(name) + ": expected an integer, got " + type_name(value));
  }
  const py::object index = py::reinterpret_steal<py::object>(PyNumber_Index(value));
  if (!index) throw py::error_already_set();
  return integer_argument(index.ptr(), name);
}

double number_argument(PyObject* value, const char* name) {
  if (PyFloat_CheckExact(value)) return PyFloat_AS_DOUBLE(value);
  const PyNumberMethods* number = Py_TYPE(value)->tp_as_number;
  if (!number || (!number->nb_float && !number->nb_index)) {
    throw py::type_error(std::string(name) + ": expected a number, got " + type_name(value));
  }
  const double result = PyFloat_AsDouble(value);
  if (result == -1.0 && PyErr_Occurred()) {
    if (!PyErr_ExceptionMatches(PyExc_OverflowError)) throw py::error_already_set();
    PyErr_Clear();
    throw py::value_error(std::string(name) + ": expected a number that fits a float, got a larger integer");
  }
  return result;
}

bool flag_argument(PyObject* value, const char* name) {
  if (value == Py_True) return true;
  if (value == Py_False || value == Py_None) return false;
  const PyNumberMethods* number = Py_TYPE(value)->tp_as_number;
  if (!number || !number->nb_bool) throw py::type_error(std::string(name) + ": expected a bool, got " + type_name(value));
  const int truth = number->nb_bool(value);
  if (truth < 0) throw py::error_already_set();
  return truth != 0;
}

namespace detail {
py::object make_bound_function(PyMethodDef* def, py::handle owner, void* target) {
  PyObject* capsule = PyCapsule_New(target, nullptr, [](PyObject* self) {
    Py_XDECREF(static_cast<PyObject*>(PyCapsule_GetContext(self)));
  });
  if (!capsule) throw py::error_already_set();
  if (PyCapsule_SetContext(capsule, owner.inc_ref().ptr()) != 0) {
    owner.dec_ref();
    Py_DECREF(capsule);
    throw py::error_already_set();
  }
  PyObject* function = PyCFunction_NewEx(def, capsule, nullptr);
  Py_DECREF(capsule);  // the function holds it now
  if (!function) throw py::error_already_set();
  return py::reinterpret_steal<py::object>(function);
}
}  // namespace detail

}  // namespace replaycore::bindings
