// hal/gpio_led.h — the status LED on a GPIO output line (libgpiod v1.6).
//
// The line is requested as an output, initially dark; `active_low` for an
// LED wired from the supply to the pin. update() writes the line only when
// the pattern's level changes (one ioctl per blink edge).
//
// open() errors: as GpioButton (InvalidInput, Io, Device, Busy).
#pragma once

#include <string>

#include "hal/gpio_chip.h"
#include "hal/led.h"
#include "hal/led_pattern.h"

namespace boothscan::hal {

struct GpioLedParams {
  std::string chip;         // config: led.chip
  std::string line;         // config: led.line
  bool active_low = false;  // config: led.active_low
  std::string consumer = "boothscan";
};

class GpioLed final : public Led {
 public:
  explicit GpioLed(GpioLedParams params);
  ~GpioLed() override;

  core::Result<void> open() override;
  core::Result<void> start() override;
  void stop() override;
  void close() override;

  void set(LedPattern pattern, std::int64_t now_us) noexcept override { clock_.set(pattern, now_us); }
  FrameStatus update(std::int64_t now_us) noexcept override;
  std::int64_t next_change_us(std::int64_t now_us) const noexcept override { return clock_.next_change_us(now_us); }
  std::string_view last_error() const noexcept override { return last_error_; }

 private:
  FrameStatus write(bool lit) noexcept;
  GpioLedParams params_;
  GpioChipHandle chip_;
  gpiod_line* line_ = nullptr;
  bool started_ = false;
  bool lost_ = false;
  int written_ = -1;  // last level written, -1 = unknown
  LedPatternClock clock_;
  std::string last_error_;
};

}  // namespace boothscan::hal
