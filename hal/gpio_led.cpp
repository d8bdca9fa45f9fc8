#include "hal/gpio_led.h"

#include <gpiod.h>

#include <cerrno>
#include <cstring>
#include <utility>

#include "hal/clock.h"

namespace boothscan::hal {

GpioLed::GpioLed(GpioLedParams params) : params_(std::move(params)) {}

GpioLed::~GpioLed() { close(); }

core::Result<void> GpioLed::open() {
  close();
  if (params_.chip.empty() || params_.line.empty())
    return core::fail(core::Errc::InvalidInput, "led: chip and line must both be configured");
  auto chip = open_gpio_chip(params_.chip);
  if (!chip) return std::unexpected(chip.error());
  auto line = find_gpio_line(chip->get(), params_.chip, params_.line);
  if (!line) return std::unexpected(line.error());
  const std::string label = params_.chip + " line " + params_.line;
  if (gpiod_line_is_used(*line)) {
    const char* who = gpiod_line_consumer(*line);
    return core::fail(core::Errc::Busy, label + ": busy (used by '" + (who != nullptr ? who : "the kernel") + "')");
  }
  const int flags = params_.active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
  if (gpiod_line_request_output_flags(*line, params_.consumer.c_str(), flags, 0) != 0) {
    const int err = errno;
    return core::fail(core::Errc::Device, label + ": cannot request as output: " + std::strerror(err));
  }
  chip_ = std::move(*chip);
  line_ = *line;
  written_ = 0;
  lost_ = false;
  last_error_.clear();
  return {};
}

core::Result<void> GpioLed::start() {
  if (line_ == nullptr) return core::fail(core::Errc::Device, params_.chip + " line " + params_.line + ": start() before open()");
  started_ = true;
  written_ = -1;
  if (update(monotonic_now_us()) == FrameStatus::NoDevice) return core::fail(core::Errc::Device, last_error_);
  return {};
}

void GpioLed::stop() {
  if (line_ != nullptr && !lost_) write(false);
  started_ = false;
}

void GpioLed::close() {
  stop();
  if (line_ != nullptr) gpiod_line_release(line_);
  line_ = nullptr;
  chip_.reset();
}

FrameStatus GpioLed::write(bool lit) noexcept {
  if (written_ == static_cast<int>(lit)) return FrameStatus::Ok;
  if (gpiod_line_set_value(line_, lit ? 1 : 0) != 0) {
    const int err = errno;
    lost_ = true;
    last_error_ = params_.chip + " line " + params_.line + ": GPIO line lost (" + std::strerror(err) + ")";
    return FrameStatus::NoDevice;
  }
  written_ = lit ? 1 : 0;
  return FrameStatus::Ok;
}

FrameStatus GpioLed::update(std::int64_t now_us) noexcept {
  if (line_ == nullptr || !started_ || lost_) return FrameStatus::Unsupported;
  return write(clock_.level(now_us));
}

}  // namespace boothscan::hal
