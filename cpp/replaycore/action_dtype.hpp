#pragma once
// The element types an action may have. Actions are stored as raw bytes (transition_ring.hpp);
// the dtype decides their size, what the bindings accept (integers >= 0, or finite reals) and
// whether (state, action) pairs can be keyed (integer actions only: uniform_state_action).
#include <cstddef>
#include <cstdint>

namespace replaycore {

// The values are stored in checkpoints: append new ones, never renumber.
enum class ActionDtype : uint8_t { int64, float32, float64 };

inline size_t itemsize(ActionDtype dtype) { return dtype == ActionDtype::float32 ? 4 : 8; }

inline bool is_integer(ActionDtype dtype) { return dtype == ActionDtype::int64; }

inline const char* dtype_name(ActionDtype dtype) {
  switch (dtype) {
    case ActionDtype::int64:
      return "int64";
    case ActionDtype::float32:
      return "float32";
    case ActionDtype::float64:
      return "float64";
  }
  return "?";
}

}  // namespace replaycore
