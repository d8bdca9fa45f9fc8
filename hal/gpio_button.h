// hal/gpio_button.h — the trigger button on a GPIO line (libgpiod v1.6).
//
// The line is requested for both-edge events, active-low with the pull-up
// bias (a button to ground needs no resistor), so "pressed" is the logical
// value 1 and a press is the falling electrical edge. Edges go through a
// Debouncer (hal/debouncer.h). The event fd is made non-blocking; read()
// drains it in batches of 16 with no allocation.
//
// Event timestamps: libgpiod's, which kernels since 5.7 take on
// CLOCK_MONOTONIC; older kernels used CLOCK_REALTIME, so a timestamp more
// than 10 s away from the monotonic clock is replaced by the read time.
//
// open() errors: InvalidInput (no chip/line configured), Io/Device from
// hal/gpio_chip.h, Busy ("gpiochip0 line 17: busy (used by 'other')"),
// Device when the request fails (e.g. bias unsupported by the chip driver).
#pragma once

#include <string>

#include "hal/button.h"
#include "hal/debouncer.h"
#include "hal/gpio_chip.h"

namespace boothscan::hal {

struct GpioButtonParams {
  std::string chip;                 // config: button.chip (path, name, number or label)
  std::string line;                 // config: button.line (offset or line name)
  DebounceParams debounce;          // config: button.debounce_ms
  bool active_low = true;           // config: button.active_low
  bool pull_up = true;              // config: button.pull_up (false: leave the bias as is)
  std::string consumer = "boothscan";
};

class GpioButton final : public Button {
 public:
  explicit GpioButton(GpioButtonParams params);
  ~GpioButton() override;

  core::Result<void> open() override;
  core::Result<void> start() override;
  void stop() override { started_ = false; }
  void close() override;
  int fd() const noexcept override { return fd_; }
  ButtonRead read() noexcept override;
  std::string_view last_error() const noexcept override { return last_error_; }

 private:
  GpioButtonParams params_;
  GpioChipHandle chip_;
  gpiod_line* line_ = nullptr;
  int fd_ = -1;
  bool started_ = false;
  bool lost_ = false;
  Debouncer debouncer_;
  std::string last_error_;
};

}  // namespace boothscan::hal
