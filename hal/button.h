// hal/button.h — the trigger button interface the daemon's poll loop drives.
//
// open() claims the line; start() reads its current level (a button held at
// start-up is not a press) and begins reporting; read() is called when fd()
// is readable and drains every pending edge without blocking. Presses are
// debounced: one physical press is one press however much it bounces.
#pragma once

#include <cstdint>
#include <string_view>

#include "core/error.h"
#include "hal/camera.h"

namespace boothscan::hal {

struct ButtonRead {
  FrameStatus status = FrameStatus::Again;  // Ok (edges read), Again, NoDevice (once), Unsupported
  int presses = 0;                          // debounced presses in this call
  std::int64_t press_t_us = 0;              // CLOCK_MONOTONIC time of the last of them
};

class Button {
 public:
  virtual ~Button() = default;
  virtual core::Result<void> open() = 0;
  virtual core::Result<void> start() = 0;
  virtual void stop() = 0;   // edges arriving while stopped are discarded by the next start()
  virtual void close() = 0;  // idempotent
  virtual int fd() const noexcept = 0;  // -1 when not open
  virtual ButtonRead read() noexcept = 0;
  virtual std::string_view last_error() const noexcept = 0;
};

}  // namespace boothscan::hal
