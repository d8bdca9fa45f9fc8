#include "hal/clock.h"

#include <ctime>

namespace boothscan::hal {

std::int64_t monotonic_now_us() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000 + ts.tv_nsec / 1000;
}

}  // namespace boothscan::hal
