#include "core/frame.h"

#include <cmath>

namespace boothscan::core {

bool Intrinsics::valid() const noexcept {
  return std::isfinite(fx) && std::isfinite(fy) && std::isfinite(cx) && std::isfinite(cy) && fx > 0 &&
         fy > 0 && width > 0 && height > 0;
}

}  // namespace boothscan::core
