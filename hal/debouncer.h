// hal/debouncer.h — software debounce of a push button, fed raw edges.
//
// A transition of the debounced state is accepted only when at least
// debounce_ms has passed since the previous accepted one; edges inside that
// window are contact bounce and only update the remembered raw level. When
// the bouncing ends on a level that differs from the debounced state (a tap
// shorter than the window), that level is accepted lazily: at the next
// feed()/settle() call that happens at least debounce_ms after the last
// accepted transition. So one physical press gives exactly one press however
// much it bounces, and nothing needs a timer unless the caller wants the
// release reported promptly (then call settle() when a timer fires).
//
// Times are CLOCK_MONOTONIC microseconds; a timestamp earlier than the last
// one seen is treated as equal to it. Pure: no I/O, no allocation.
#pragma once

#include <cstdint>

namespace boothscan::hal {

struct DebounceParams {
  int debounce_ms = 30;  // config: button.debounce_ms
};

// What one call changed. At most one press and one release per call.
struct DebounceResult {
  int presses = 0;
  int releases = 0;
  std::int64_t press_t_us = 0;  // when the press was accepted (valid when presses > 0)
};

class Debouncer {
 public:
  explicit Debouncer(DebounceParams params = {}) noexcept;

  // Sets the state without reporting anything (after reading the line's level at start).
  void reset(bool pressed, std::int64_t t_us) noexcept;
  // One raw edge or level sample: the line's logical level (true = pressed) at t_us.
  DebounceResult feed(std::int64_t t_us, bool pressed) noexcept;
  // No new edge; accepts a pending level whose window has passed by now_us.
  DebounceResult settle(std::int64_t now_us) noexcept;

  bool pressed() const noexcept { return state_; }
  // When settle() could next change something, or -1 when nothing is pending.
  std::int64_t pending_until_us() const noexcept;

 private:
  void accept(bool level, std::int64_t t_us, DebounceResult& result) noexcept;
  std::int64_t window_us_;
  bool state_ = false;  // debounced
  bool raw_ = false;    // last raw level seen
  std::int64_t last_accept_us_;
  std::int64_t last_seen_us_;
};

}  // namespace boothscan::hal
