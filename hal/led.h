// hal/led.h — the status LED interface.
//
// An LED has no events, so fd() is -1: the daemon calls update(now_us) from
// its loop, at the latest by next_change_us() (a timerfd), to advance the
// blink pattern (hal/led_pattern.h). set() changes the pattern; start()
// lights it as the pattern says; stop() turns it dark.
#pragma once

#include <cstdint>
#include <string_view>

#include "core/error.h"
#include "hal/camera.h"
#include "hal/led_pattern.h"

namespace boothscan::hal {

class Led {
 public:
  virtual ~Led() = default;
  virtual core::Result<void> open() = 0;
  virtual core::Result<void> start() = 0;
  virtual void stop() = 0;
  virtual void close() = 0;
  virtual int fd() const noexcept { return -1; }

  virtual void set(LedPattern pattern, std::int64_t now_us) noexcept = 0;
  // Writes the line if the pattern's level changed. Ok, NoDevice (once), Unsupported (not started).
  virtual FrameStatus update(std::int64_t now_us) noexcept = 0;
  // When update() must next run, or -1 for a steady pattern.
  virtual std::int64_t next_change_us(std::int64_t now_us) const noexcept = 0;
  virtual std::string_view last_error() const noexcept = 0;
};

}  // namespace boothscan::hal
