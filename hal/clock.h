// hal/clock.h — the one clock of hal/: CLOCK_MONOTONIC in microseconds.
// Every t_us that hal/ hands out, and every now_us it takes, is on it.
#pragma once

#include <cstdint>

namespace boothscan::hal {

std::int64_t monotonic_now_us() noexcept;

}  // namespace boothscan::hal
