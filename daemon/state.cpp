#include "daemon/state.h"

namespace boothscan::daemon {

std::string_view state_name(State state) noexcept {
  switch (state) {
    case State::Starting: return "starting";
    case State::Ready: return "ready";
    case State::Capturing: return "capturing";
    case State::Reconstructing: return "reconstructing";
    case State::Writing: return "writing";
    case State::Calibrating: return "calibrating";
    case State::Degraded: return "degraded";
    case State::Stopping: return "stopping";
  }
  return "unknown";
}

bool state_is_busy(State state) noexcept {
  return state == State::Capturing || state == State::Reconstructing || state == State::Writing ||
         state == State::Calibrating;
}

}  // namespace boothscan::daemon
