#include "core/stage.h"

namespace boothscan::core {

const char* stage_name(Stage stage) noexcept {
  static constexpr const char* kNames[kStageCount] = {"filter", "segment", "sample",  "silhouette", "triangulate",
                                                      "curtain", "bridge", "fill",    "repair",     "smooth",
                                                      "track",  "texture", "write"};
  const auto i = static_cast<std::size_t>(stage);
  return i < kStageCount ? kNames[i] : "unknown";
}

}  // namespace boothscan::core
