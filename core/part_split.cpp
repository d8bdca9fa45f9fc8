#include "core/part_split.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace boothscan::core {
namespace {

bool finite(const cv::Point2f& p) noexcept { return std::isfinite(p.x) && std::isfinite(p.y); }

float dist2(const cv::Point2f& a, const cv::Point2f& b) noexcept {
  const float dx = a.x - b.x, dy = a.y - b.y;
  return dx * dx + dy * dy;
}

}  // namespace

int split_parts(std::span<const cv::Point2f> position, std::span<const cv::Point2f> motion,
                std::span<std::uint8_t> part, const PartSplitParams& params) noexcept {
  const std::size_t n = std::min({position.size(), motion.size(), part.size()});
  std::fill(part.begin(), part.end(), std::uint8_t{0});
  if (n > static_cast<std::size_t>(kMaxSplitFeatures)) return 1;
  // A feature that barely moved (next to an elbow, the pivot) says nothing
  // of which part it is on: it takes its neighbour's, like one of unknown
  // motion.
  const float min_len2 = static_cast<float>(params.min_motion_px * params.min_motion_px);
  const auto known = [&](const cv::Point2f& m) { return finite(m) && m.x * m.x + m.y * m.y >= min_len2; };
  // Clustered by direction alone: features tracked over different spans
  // (each back to the oldest frame it was followed into) moved by different
  // lengths, and along one arm the length grows toward the hand anyway.
  std::array<cv::Point2f, kMaxSplitFeatures> dir;
  int n_known = 0;
  cv::Point2f mean(0, 0);
  for (std::size_t i = 0; i < n; ++i)
    if (known(motion[i])) {
      dir[i] = motion[i] * (1.0f / std::hypot(motion[i].x, motion[i].y));
      mean += dir[i];
      ++n_known;
    }
  if (n_known < 2 * std::max(1, params.min_part_features)) return 1;
  mean *= 1.0f / static_cast<float>(n_known);
  // Seeds: the direction farthest from the mean, then the one farthest from
  // it (deterministic, and on two opposed groups one seed lands in each).
  std::size_t a = n, b = n;
  float best = -1;
  for (std::size_t i = 0; i < n; ++i)
    if (known(motion[i]) && dist2(dir[i], mean) > best) best = dist2(dir[i], mean), a = i;
  best = -1;
  for (std::size_t i = 0; i < n; ++i)
    if (known(motion[i]) && dist2(dir[i], dir[a]) > best) best = dist2(dir[i], dir[a]), b = i;
  cv::Point2f centre[2] = {dir[a], dir[b]};
  int count[2] = {0, 0};
  for (int round = 0; round < std::max(1, params.iterations); ++round) {
    cv::Point2f sum[2] = {{0, 0}, {0, 0}};
    count[0] = count[1] = 0;
    bool moved = false;
    for (std::size_t i = 0; i < n; ++i) {
      if (!known(motion[i])) continue;
      const std::uint8_t p = dist2(dir[i], centre[1]) < dist2(dir[i], centre[0]) ? 1 : 0;
      moved = moved || p != part[i] || round == 0;
      part[i] = p;
      sum[p] += dir[i];
      ++count[p];
    }
    if (count[0] == 0 || count[1] == 0) break;
    for (int p = 0; p < 2; ++p) centre[p] = sum[p] * (1.0f / static_cast<float>(count[p]));
    if (!moved) break;
  }
  const auto reject = [&] {
    std::fill(part.begin(), part.end(), std::uint8_t{0});
    return 1;
  };
  const int min_count = std::max(params.min_part_features,
                                 static_cast<int>(std::ceil(params.min_part_share * static_cast<double>(n_known))));
  if (count[0] < min_count || count[1] < min_count) return reject();
  // Each group's mean direction: short when its members scatter (noise, not
  // a part), and the two must point apart.
  const double l0 = std::hypot(centre[0].x, centre[0].y), l1 = std::hypot(centre[1].x, centre[1].y);
  if (l0 < params.min_coherence || l1 < params.min_coherence) return reject();
  const double cosine = (centre[0].x * centre[1].x + centre[0].y * centre[1].y) / (l0 * l1);
  if (cosine > params.max_motion_cos) return reject();
  // Unknown motions: the part of the nearest known feature in the capture frame.
  for (std::size_t i = 0; i < n; ++i) {
    if (known(motion[i])) continue;
    float nearest = std::numeric_limits<float>::max();
    for (std::size_t j = 0; j < n; ++j)
      if (known(motion[j]) && dist2(position[i], position[j]) < nearest) {
        nearest = dist2(position[i], position[j]);
        part[i] = part[j];
      }
  }
  return 2;
}

}  // namespace boothscan::core
