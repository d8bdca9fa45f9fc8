// core/stage.h — the pipeline's stage names (DESIGN.md §3), used as keys of
// timings in scan.json and as prefixes in logs.
#pragma once

#include <array>
#include <cstddef>

namespace boothscan::core {

enum class Stage : int {
  Filter, Segment, Sample, Silhouette, Triangulate, Curtain, Bridge, Fill, Repair, Smooth, Track, Texture, Write,
};
inline constexpr std::size_t kStageCount = 13;

// "filter", "segment", ... as in DESIGN.md §3.
const char* stage_name(Stage stage) noexcept;

// Milliseconds spent per stage in one capture; a stage that did not run is 0.
struct StageTimings {
  std::array<double, kStageCount> ms{};
  double& operator[](Stage stage) noexcept { return ms[static_cast<std::size_t>(stage)]; }
  double operator[](Stage stage) const noexcept { return ms[static_cast<std::size_t>(stage)]; }
  double total_ms() const noexcept {
    double sum = 0;
    for (double t : ms) sum += t;
    return sum;
  }
};

}  // namespace boothscan::core
