#include "hal/led_pattern.h"

#include <algorithm>
#include <span>

namespace boothscan::hal {
namespace {

// Alternating phase lengths, starting lit; the period is their sum.
constexpr std::int64_t kBusyPhases_us[] = {500'000, 500'000};
constexpr std::int64_t kErrorPhases_us[] = {100'000, 100'000, 100'000, 700'000};

std::span<const std::int64_t> phases(LedPattern p) noexcept {
  switch (p) {
    case LedPattern::Busy: return kBusyPhases_us;
    case LedPattern::Error: return kErrorPhases_us;
    case LedPattern::Off:
    case LedPattern::Ready: break;
  }
  return {};
}

std::int64_t period(std::span<const std::int64_t> ph) noexcept {
  std::int64_t sum = 0;
  for (auto d : ph) sum += d;
  return sum;
}

}  // namespace

const char* led_pattern_name(LedPattern pattern) noexcept {
  switch (pattern) {
    case LedPattern::Off: return "off";
    case LedPattern::Ready: return "ready";
    case LedPattern::Busy: return "busy";
    case LedPattern::Error: return "error";
  }
  return "unknown";
}

void LedPatternClock::set(LedPattern pattern, std::int64_t now_us) noexcept {
  if (pattern == pattern_) return;
  pattern_ = pattern;
  start_us_ = now_us;
}

bool LedPatternClock::level(std::int64_t now_us) const noexcept {
  const auto ph = phases(pattern_);
  if (ph.empty()) return pattern_ == LedPattern::Ready;
  std::int64_t t = std::max<std::int64_t>(now_us - start_us_, 0) % period(ph);
  for (std::size_t i = 0; i < ph.size(); ++i) {
    if (t < ph[i]) return i % 2 == 0;
    t -= ph[i];
  }
  return false;
}

std::int64_t LedPatternClock::next_change_us(std::int64_t now_us) const noexcept {
  const auto ph = phases(pattern_);
  if (ph.empty()) return -1;
  now_us = std::max(now_us, start_us_);
  const std::int64_t cycle = period(ph);
  const std::int64_t elapsed = now_us - start_us_;
  const std::int64_t cycle_start = start_us_ + elapsed / cycle * cycle;
  std::int64_t edge = cycle_start;
  for (auto d : ph) {
    edge += d;
    if (edge > now_us) return edge;
  }
  return cycle_start + cycle + ph[0];  // not reached: the last phase ends the cycle
}

}  // namespace boothscan::hal
