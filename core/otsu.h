// core/otsu.h — Otsu's threshold (maximum between-class variance, Otsu 1979)
// over a fixed-bin histogram of non-negative values.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace boothscan::core {

// Builds the histogram once at construction (`bins` >= 2); threshold()
// allocates nothing.
class OtsuThreshold {
 public:
  explicit OtsuThreshold(int bins = 256);

  // The threshold separating `values` (all >= 0, others ignored) into a low
  // and a high class: values > the result are the high class. `max_value` is
  // the largest value (the histogram spans [0, max_value]). Returns a value
  // below every input (so all are "high") when fewer than two bins are
  // occupied: one class only, nothing to separate.
  double threshold(std::span<const float> values, double max_value);

  int bins() const noexcept { return static_cast<int>(histogram_.size()); }

 private:
  std::vector<std::uint32_t> histogram_;
};

}  // namespace boothscan::core
