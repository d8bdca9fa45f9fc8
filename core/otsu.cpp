#include "core/otsu.h"

#include <algorithm>
#include <cmath>

namespace boothscan::core {

OtsuThreshold::OtsuThreshold(int bins) : histogram_(static_cast<std::size_t>(std::max(bins, 2)), 0u) {}

double OtsuThreshold::threshold(std::span<const float> values, double max_value) {
  std::fill(histogram_.begin(), histogram_.end(), 0u);
  const int n_bins = bins();
  if (!(max_value > 0.0) || !std::isfinite(max_value)) return -1.0;
  const double bin_width = max_value / n_bins;
  double total = 0.0, sum = 0.0;
  for (float v : values) {
    if (!(v >= 0.f)) continue;
    const int b = std::min(n_bins - 1, static_cast<int>(v / bin_width));
    ++histogram_[static_cast<std::size_t>(b)];
  }
  int occupied = 0;
  for (int b = 0; b < n_bins; ++b) {
    const double count = histogram_[static_cast<std::size_t>(b)];
    occupied += count > 0;
    total += count;
    sum += count * (b + 0.5);
  }
  if (occupied < 2) return -1.0;
  // Maximise w0 w1 (mu0 - mu1)^2 over the split after bin t; the split is
  // the upper edge of that bin.
  double w0 = 0.0, sum0 = 0.0, best = -1.0;
  int best_t = 0;
  for (int t = 0; t < n_bins - 1; ++t) {
    const double count = histogram_[static_cast<std::size_t>(t)];
    w0 += count;
    sum0 += count * (t + 0.5);
    const double w1 = total - w0;
    if (w0 == 0.0 || w1 == 0.0) continue;
    const double mu0 = sum0 / w0, mu1 = (sum - sum0) / w1;
    const double between = w0 * w1 * (mu0 - mu1) * (mu0 - mu1);
    if (between > best) {
      best = between;
      best_t = t;
    }
  }
  return (best_t + 1) * bin_width;
}

}  // namespace boothscan::core
