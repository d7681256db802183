// replaycore._core: wires the per-concept bindings together. Nothing else lives here.
#include <pybind11/pybind11.h>

namespace replaycore::bindings {
void bind_encoders(pybind11::module_& m);
void bind_replay_buffer(pybind11::module_& m);
}  // namespace replaycore::bindings

PYBIND11_MODULE(_core, m) {
  m.doc() = "C++ core of replaycore: transition ring, state encoders, indices and samplers.";
  replaycore::bindings::bind_encoders(m);
  replaycore::bindings::bind_replay_buffer(m);
}
