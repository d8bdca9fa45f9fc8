// daemon/state.h — the daemon's states (DESIGN.md §5), as status and
// systemd's STATUS= show them:
//   starting -> ready -> capturing -> reconstructing -> writing -> ready
//   calibrating (recording the empty booth), degraded (a camera is lost and
//   being reopened), stopping.
// capturing covers the countdown and the post-trigger frames.
#pragma once

#include <string_view>

namespace boothscan::daemon {

enum class State { Starting, Ready, Capturing, Reconstructing, Writing, Calibrating, Degraded, Stopping };

// "starting", "ready", ... (stable: the control protocol and tests use them).
std::string_view state_name(State state) noexcept;

// True for the states in which a trigger is refused as busy.
bool state_is_busy(State state) noexcept;

}  // namespace boothscan::daemon
