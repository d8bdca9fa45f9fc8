#include "core/part_split.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace boothscan::core {
namespace {

constexpr float kUnknown = std::numeric_limits<float>::quiet_NaN();

// Features along a forearm lying horizontally from (x0, y) to (x1, y) in the
// capture frame, tracked back to a frame in which the arm had turned about
// the elbow (x0, y) by turn_rad: a motion perpendicular to the arm, growing
// toward the hand. Pixel noise of sigma 0.3 px, as LK gives.
void add_arm(std::vector<cv::Point2f>& pos, std::vector<cv::Point2f>& motion, float x0, float x1, float y,
             double turn_rad, int n, std::mt19937& rng) {
  std::normal_distribution<float> noise(0.f, 0.3f);
  for (int i = 0; i < n; ++i) {
    const float x = x0 + (x1 - x0) * static_cast<float>(i) / static_cast<float>(n - 1);
    const float r = x - x0;
    pos.emplace_back(x, y);
    const double c = std::cos(turn_rad), s = std::sin(turn_rad);
    const float tx = x0 + static_cast<float>(c * r), ty = y + static_cast<float>(s * r);
    motion.emplace_back(tx - x + noise(rng), ty - y + noise(rng));
  }
}

// Both-arms' forearms: the upper one (elbow on the right) swung down into
// place, so tracked back it moves up; the lower one (elbow on the left)
// swung up, so back it moves down.
void add_two_forearms(std::vector<cv::Point2f>& pos, std::vector<cv::Point2f>& motion, int n_upper, int n_lower,
                      std::mt19937& rng) {
  add_arm(pos, motion, 350, 290, 180, 0.35, n_upper, rng);
  add_arm(pos, motion, 286, 346, 200, 0.35, n_lower, rng);
}

int split(const std::vector<cv::Point2f>& pos, const std::vector<cv::Point2f>& motion, std::vector<std::uint8_t>& part,
          const PartSplitParams& params = {}) {
  part.assign(pos.size(), 7);
  return split_parts(pos, motion, part, params);
}

TEST(PartSplit, TwoForearmsSwungInFromOppositeSidesAreTwoParts) {
  std::mt19937 rng(1);
  std::vector<cv::Point2f> pos, motion;
  add_two_forearms(pos, motion, 20, 18, rng);
  std::vector<std::uint8_t> part;
  ASSERT_EQ(split(pos, motion, part), 2);
  for (int i = 1; i < 20; ++i) EXPECT_EQ(part[static_cast<std::size_t>(i)], part[0]) << "feature " << i;
  for (int i = 21; i < 38; ++i) EXPECT_EQ(part[static_cast<std::size_t>(i)], part[20]) << "feature " << i;
  EXPECT_NE(part[0], part[20]);
}

TEST(PartSplit, OneForearmTurningAboutItsElbowStaysOnePart) {
  // All features move the same way, by 0 at the elbow to 20 px at the hand:
  // two-means splits them by length, which must not count as two parts.
  std::mt19937 rng(2);
  std::vector<cv::Point2f> pos, motion;
  add_arm(pos, motion, 270, 340, 190, 0.3, 30, rng);
  std::vector<std::uint8_t> part;
  EXPECT_EQ(split(pos, motion, part), 1);
  for (std::uint8_t p : part) EXPECT_EQ(p, 0);
}

TEST(PartSplit, AFewStrayFeaturesAreNoSecondPart) {
  std::mt19937 rng(3);
  std::vector<cv::Point2f> pos, motion;
  add_arm(pos, motion, 270, 340, 190, 0.3, 30, rng);
  // Three features lost to the body behind (moving the other way) are under
  // min_part_features.
  for (int i = 0; i < 3; ++i) {
    pos.emplace_back(300.f + static_cast<float>(i), 195.f);
    motion.emplace_back(0.f, -15.f);
  }
  std::vector<std::uint8_t> part;
  EXPECT_EQ(split(pos, motion, part), 1);
}

TEST(PartSplit, AFeatureOfUnknownMotionTakesThePartOfItsNearestNeighbour) {
  std::mt19937 rng(4);
  std::vector<cv::Point2f> pos, motion;
  add_two_forearms(pos, motion, 12, 12, rng);
  pos.emplace_back(300.f, 181.f);  // on the upper forearm, lost before the span's frame
  motion.emplace_back(kUnknown, kUnknown);
  pos.emplace_back(300.f, 201.f);  // on the lower one
  motion.emplace_back(kUnknown, kUnknown);
  std::vector<std::uint8_t> part;
  ASSERT_EQ(split(pos, motion, part), 2);
  EXPECT_EQ(part[24], part[0]);
  EXPECT_EQ(part[25], part[12]);
}

TEST(PartSplit, TooFewKnownMotionsOrTooManyFeaturesGiveOnePart) {
  std::mt19937 rng(5);
  std::vector<cv::Point2f> pos, motion;
  add_two_forearms(pos, motion, 3, 3, rng);
  std::vector<std::uint8_t> part;
  EXPECT_EQ(split(pos, motion, part), 1) << "6 features, under 2 x min_part_features";
  pos.clear(), motion.clear();
  add_two_forearms(pos, motion, kMaxSplitFeatures / 2 + 1, kMaxSplitFeatures / 2 + 1, rng);
  EXPECT_EQ(split(pos, motion, part), 1) << "over kMaxSplitFeatures";
  for (std::uint8_t p : part) EXPECT_EQ(p, 0);
}

TEST(PartSplit, TwoPartsMovingTheSameWayStayOne) {
  // Both forearms drifting down together (the body swaying) are no evidence
  // of two parts: their mean motions are not opposed.
  std::vector<cv::Point2f> pos, motion;
  for (int i = 0; i < 20; ++i) {
    pos.emplace_back(300.f + static_cast<float>(i), 180.f);
    motion.emplace_back(0.f, 4.f);
    pos.emplace_back(300.f + static_cast<float>(i), 200.f);
    motion.emplace_back(3.f, 12.f);
  }
  std::vector<std::uint8_t> part;
  EXPECT_EQ(split(pos, motion, part), 1);
}

}  // namespace
}  // namespace boothscan::core
