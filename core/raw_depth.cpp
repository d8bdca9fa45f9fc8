#include "core/raw_depth.h"

#include <algorithm>
#include <cmath>

namespace boothscan::core {

double deepest_raw_depth_m(DepthView raw, double u, double v, double z_ref_m, double tol_m, int radius_px) noexcept {
  if (raw.empty() || !std::isfinite(u) || !std::isfinite(v)) return 0;
  double best = 0;
  const long x = std::lround(u), y = std::lround(v);
  const int r = std::clamp(radius_px, 0, 3);
  for (long yy = std::max(0L, y - r); yy <= std::min<long>(raw.height - 1, y + r); ++yy)
    for (long xx = std::max(0L, x - r); xx <= std::min<long>(raw.width - 1, x + r); ++xx) {
      const double d_m = raw.at(static_cast<int>(xx), static_cast<int>(yy)) * 1e-3;
      if (d_m > 0 && std::abs(d_m - z_ref_m) <= tol_m) best = std::max(best, d_m);
    }
  return best;
}

}  // namespace boothscan::core
