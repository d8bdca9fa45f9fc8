#include "core/frame.h"

#include <cmath>

namespace boothscan::core {

bool Intrinsics::valid() const noexcept {
  return std::isfinite(fx) && std::isfinite(fy) && std::isfinite(cx) && std::isfinite(cy) && fx > 0 &&
         fy > 0 && width > 0 && height > 0;
}

std::array<int, 2> Intrinsics::nearest_pixel(double x, double y, double z) const noexcept {
  return {static_cast<int>(std::lround(fx * x / z + cx)), static_cast<int>(std::lround(fy * y / z + cy))};
}

}  // namespace boothscan::core
