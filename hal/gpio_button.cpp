#include "hal/gpio_button.h"

#include <fcntl.h>
#include <gpiod.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <utility>

#include "hal/clock.h"

namespace boothscan::hal {
namespace {

constexpr std::int64_t kClockSanity_us = 10'000'000;

std::string line_label(const GpioButtonParams& p) { return p.chip + " line " + p.line; }

}  // namespace

GpioButton::GpioButton(GpioButtonParams params) : params_(std::move(params)), debouncer_(params_.debounce) {}

GpioButton::~GpioButton() { close(); }

core::Result<void> GpioButton::open() {
  close();
  if (params_.chip.empty() || params_.line.empty())
    return core::fail(core::Errc::InvalidInput, "button: chip and line must both be configured");
  auto chip = open_gpio_chip(params_.chip);
  if (!chip) return std::unexpected(chip.error());
  auto line = find_gpio_line(chip->get(), params_.chip, params_.line);
  if (!line) return std::unexpected(line.error());
  if (gpiod_line_is_used(*line)) {
    const char* who = gpiod_line_consumer(*line);
    return core::fail(core::Errc::Busy,
                      line_label(params_) + ": busy (used by '" + (who != nullptr ? who : "the kernel") + "')");
  }
  int flags = 0;
  if (params_.active_low) flags |= GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW;
  if (params_.pull_up) flags |= GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP;
  if (gpiod_line_request_both_edges_events_flags(*line, params_.consumer.c_str(), flags) != 0) {
    const int err = errno;
    return core::fail(core::Errc::Device, line_label(params_) + ": cannot request both-edge events" +
                                              (params_.pull_up ? " with pull-up" : "") + ": " + std::strerror(err));
  }
  const int fd = gpiod_line_event_get_fd(*line);
  if (fd < 0 || fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK) != 0) {
    const int err = errno;
    gpiod_line_release(*line);
    return core::fail(core::Errc::Device, line_label(params_) + ": event fd: " + std::strerror(err));
  }
  chip_ = std::move(*chip);
  line_ = *line;
  fd_ = fd;
  lost_ = false;
  last_error_.clear();
  return {};
}

core::Result<void> GpioButton::start() {
  if (line_ == nullptr) return core::fail(core::Errc::Device, line_label(params_) + ": start() before open()");
  // Discard edges from before start: they belong to no press we should act on.
  gpiod_line_event events[16];
  while (gpiod_line_event_read_fd_multiple(fd_, events, 16) > 0) {
  }
  const int level = gpiod_line_get_value(line_);
  if (level < 0) {
    const int err = errno;
    return core::fail(core::Errc::Device, line_label(params_) + ": cannot read the level: " + std::strerror(err));
  }
  debouncer_.reset(level == 1, monotonic_now_us());
  started_ = true;
  return {};
}

void GpioButton::close() {
  if (line_ != nullptr) gpiod_line_release(line_);
  line_ = nullptr;
  fd_ = -1;
  chip_.reset();
  started_ = false;
}

ButtonRead GpioButton::read() noexcept {
  ButtonRead out;
  if (line_ == nullptr || lost_) {
    out.status = FrameStatus::Unsupported;
    return out;
  }
  gpiod_line_event events[16];
  bool any = false;
  for (;;) {
    const int n = gpiod_line_event_read_fd_multiple(fd_, events, 16);
    if (n < 0) {
      const int err = errno;
      if (err == EAGAIN || err == EINTR) break;
      lost_ = true;
      last_error_ = line_label(params_) + ": GPIO line lost (" + std::strerror(err) + ")";
      out.status = FrameStatus::NoDevice;
      return out;
    }
    if (n == 0) break;
    any = true;
    if (!started_) continue;
    const std::int64_t now = monotonic_now_us();
    for (int i = 0; i < n; ++i) {
      std::int64_t t = static_cast<std::int64_t>(events[i].ts.tv_sec) * 1'000'000 + events[i].ts.tv_nsec / 1000;
      if (std::llabs(t - now) > kClockSanity_us) t = now;
      const DebounceResult r = debouncer_.feed(t, events[i].event_type == GPIOD_LINE_EVENT_RISING_EDGE);
      if (r.presses > 0) {
        out.presses += r.presses;
        out.press_t_us = r.press_t_us;
      }
    }
    if (n < 16) break;
  }
  out.status = any ? FrameStatus::Ok : FrameStatus::Again;
  return out;
}

}  // namespace boothscan::hal
