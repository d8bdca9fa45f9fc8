// core/part_split.h — tells two occluding parts apart within one hidden
// region by how they moved (stage 11, core/track).
//
// Two forearms crossed in front of the body touch in the depth image, so the
// curtain stage sees one occluder and the bridge one hole behind it. Each arm
// swung in from its own side, though: tracked back from the capture frame,
// the features of one move one way and those of the other the opposite way.
// A single arm turning about its elbow moves all its features the same way
// (by more toward the hand), which must stay one part.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <span>

namespace boothscan::core {

inline constexpr int kMaxHoleParts = 2;
inline constexpr int kMaxSplitFeatures = 64;

struct PartSplitParams {
  int min_part_features = 4;     // each part has at least this many features with a known motion
  double min_part_share = 0.2;   // ... and this share of them
  double min_motion_px = 3;      // a known motion is at least this long
  // Each part's features point one way: the mean of their unit directions
  // is at least this long (1: all the same way). 0.7 left two of the 12
  // both-arms recordings of seeds 1-6 unsplit (one forearm's group 0.64 and
  // 0.68 long; the other's 0.85 and 0.86).
  double min_coherence = 0.5;
  // The parts' mean motions point apart: the cosine of the angle between
  // them is at most this (0: more than 90 degrees apart).
  double max_motion_cos = 0.0;
  int iterations = 10;           // two-means rounds
};

// Labels features 0 or 1 (`part`, same size as `position`) and returns how
// many parts were told apart: 2 when a two-means split of the directions of
// the features' motions (pixels, each over its own span of frames;
// non-finite = unknown) gives two groups meeting every PartSplitParams
// bound, else 1 (every label 0). Motions shorter than min_motion_px count as
// unknown: a feature of unknown motion takes the label of the feature of
// known motion nearest its `position` (capture-frame pixels). Allocates
// nothing; at most kMaxSplitFeatures features (more: 1 part).
int split_parts(std::span<const cv::Point2f> position, std::span<const cv::Point2f> motion,
                std::span<std::uint8_t> part, const PartSplitParams& params) noexcept;

}  // namespace boothscan::core
