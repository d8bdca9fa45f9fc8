// hal/led_pattern.h — the status LED's blink patterns as a pure function of time.
//
//   Off      dark
//   Ready    steady on
//   Busy     1 Hz blink, 500 ms on / 500 ms off (capturing, reconstructing, writing)
//   Error    double flash every second: 100 on, 100 off, 100 on, 700 off (a camera lost, a failed scan)
//
// A pattern starts at the set() time with its first "on" phase. level()
// and next_change_us() depend only on the pattern, its start and now_us
// (CLOCK_MONOTONIC microseconds; a time before the start counts as the start).
#pragma once

#include <cstdint>

namespace boothscan::hal {

enum class LedPattern { Off, Ready, Busy, Error };

const char* led_pattern_name(LedPattern pattern) noexcept;

class LedPatternClock {
 public:
  // Starts `pattern` at now_us; setting the pattern already shown keeps its phase.
  void set(LedPattern pattern, std::int64_t now_us) noexcept;
  LedPattern pattern() const noexcept { return pattern_; }
  // The LED's level (true = lit) at now_us.
  bool level(std::int64_t now_us) const noexcept;
  // The first time after now_us at which level() changes, or -1 for a steady pattern.
  std::int64_t next_change_us(std::int64_t now_us) const noexcept;

 private:
  LedPattern pattern_ = LedPattern::Off;
  std::int64_t start_us_ = 0;
};

}  // namespace boothscan::hal
