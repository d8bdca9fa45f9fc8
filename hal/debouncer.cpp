#include "hal/debouncer.h"

#include <algorithm>
#include <limits>

namespace boothscan::hal {

namespace {
// Before any accepted transition the first edge must be taken at once.
constexpr std::int64_t kLongAgo = std::numeric_limits<std::int64_t>::min() / 2;
}  // namespace

Debouncer::Debouncer(DebounceParams params) noexcept
    : window_us_(static_cast<std::int64_t>(std::max(params.debounce_ms, 0)) * 1000),
      last_accept_us_(kLongAgo),
      last_seen_us_(kLongAgo) {}

void Debouncer::reset(bool pressed, std::int64_t t_us) noexcept {
  state_ = raw_ = pressed;
  last_accept_us_ = kLongAgo;
  last_seen_us_ = t_us;
}

void Debouncer::accept(bool level, std::int64_t t_us, DebounceResult& result) noexcept {
  state_ = level;
  last_accept_us_ = t_us;
  if (level) {
    ++result.presses;
    result.press_t_us = t_us;
  } else {
    ++result.releases;
  }
}

DebounceResult Debouncer::settle(std::int64_t now_us) noexcept {
  DebounceResult result;
  now_us = std::max(now_us, last_seen_us_);
  last_seen_us_ = now_us;
  if (raw_ != state_ && now_us - last_accept_us_ >= window_us_)
    // Accepted as of the moment its window closed: that is when a timer-driven
    // debouncer would have taken it, and it keeps the next window honest.
    accept(raw_, last_accept_us_ + window_us_, result);
  return result;
}

DebounceResult Debouncer::feed(std::int64_t t_us, bool pressed) noexcept {
  DebounceResult result = settle(t_us);
  t_us = last_seen_us_;
  raw_ = pressed;
  if (pressed != state_ && t_us - last_accept_us_ >= window_us_) accept(pressed, t_us, result);
  return result;
}

std::int64_t Debouncer::pending_until_us() const noexcept {
  return raw_ != state_ ? last_accept_us_ + window_us_ : -1;
}

}  // namespace boothscan::hal
