#include "core/sway_map.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

namespace boothscan::core {
namespace {

// A torso as a vertical cylinder (radius 0.15 m, axis 2.25 m away) seen by a
// pinhole camera (f = 330 px, centre 320,240), turned by turn_deg about its
// axis and moved by shift_m sideways. Points on its front half, a ring of them
// around (but not on) the front-most strip, which is the part an arm hides.
struct Torso {
  static constexpr double kF = 330, kCx = 320, kCy = 240, kAxisZ = 2.25, kRadius = 0.15;
  // Surface point at angle a (0 = facing the camera) and height y (m).
  static void point(double a, double y, double turn_rad, double shift_m, double& x, double& z) {
    const double t = a + turn_rad;
    x = kRadius * std::sin(t) + shift_m;
    z = kAxisZ - kRadius * std::cos(t);
    (void)y;
  }
  static cv::Point2f project(double x, double y, double z) {
    return {static_cast<float>(kF * x / z + kCx), static_cast<float>(kF * y / z + kCy)};
  }
};

struct Pairs {
  std::vector<cv::Point2f> src, dst;
  std::vector<float> z;
  std::vector<std::uint8_t> keep;
};

Pairs ring_pairs(double turn_deg, double shift_m) {
  Pairs p;
  const double turn = turn_deg * std::numbers::pi / 180;
  for (int i = -8; i <= 8; ++i)
    for (int j = -4; j <= 4; ++j) {
      const double a = i * 0.09, y = j * 0.04;
      if (std::abs(i) <= 2 && std::abs(j) <= 1) continue;  // the hidden strip: no feature there
      double x0, z0, x1, z1;
      Torso::point(a, y, 0, 0, x0, z0);
      Torso::point(a, y, turn, shift_m, x1, z1);
      p.src.push_back(Torso::project(x0, y, z0));
      p.dst.push_back(Torso::project(x1, y, z1));
      p.z.push_back(static_cast<float>(z0));
      p.keep.push_back(1);
    }
  return p;
}

// Where the front-most point (the hidden belly) really goes, and where a map puts it.
double front_error_px(const SwayMap& map, double turn_deg, double shift_m, bool with_depth) {
  double x0, z0, x1, z1;
  Torso::point(0, 0, 0, 0, x0, z0);
  Torso::point(0, 0, turn_deg * std::numbers::pi / 180, shift_m, x1, z1);
  const cv::Point2f a = Torso::project(x0, 0, z0), b = Torso::project(x1, 0, z1);
  float u, v;
  if (with_depth) map.apply(a.x, a.y, static_cast<float>(z0), u, v);
  else map.apply(a.x, a.y, u, v);
  return std::hypot(u - b.x, v - b.y);
}

TEST(SwayMap, ParallaxFollowsATurningBodyWhereAnAffineMapCannot) {
  const double turn_deg = 3, shift_m = 0.02;
  Pairs p = ring_pairs(turn_deg, shift_m);
  const int n = static_cast<int>(p.src.size());
  SwayMap affine;
  ASSERT_TRUE(fit_affine(p.src.data(), p.dst.data(), p.keep.data(), n, affine));
  SwayMap parallax = affine;  // as core/track calls it: the affine fit is the map to beat
  std::vector<float> scratch(p.src.size());
  ASSERT_TRUE(fit_parallax(p.src.data(), p.dst.data(), p.z.data(), p.keep.data(), n, {}, scratch, parallax));
  const double affine_err = front_error_px(affine, turn_deg, shift_m, false);
  const double parallax_err = front_error_px(parallax, turn_deg, shift_m, true);
  std::printf("front of a torso turned %.0f deg: affine map %.3f px off, with parallax %.3f px\n", turn_deg, affine_err, parallax_err);
  EXPECT_GT(affine_err, 0.15) << "the scene should need parallax: an affine map already fits it";
  EXPECT_LT(parallax_err, affine_err / 4) << "affine error " << affine_err;
  EXPECT_LT(parallax.dz[0], 0) << "turning toward +x moves the front (nearer) more to +x: z below z0, dz < 0";
}

TEST(SwayMap, PureShiftGivesNoParallaxAndTheSameMapAtEveryDepth) {
  Pairs p = ring_pairs(0, 0.02);
  SwayMap map;
  ASSERT_TRUE(fit_affine(p.src.data(), p.dst.data(), p.keep.data(), static_cast<int>(p.src.size()), map));
  std::vector<float> scratch(p.src.size());
  fit_parallax(p.src.data(), p.dst.data(), p.z.data(), p.keep.data(), static_cast<int>(p.src.size()), {},
               scratch, map);  // taken or not: either map must hold at every depth
  // A sideways shift moves nearer points a little more (1/z): still well under a pixel across the torso.
  float u0, v0, u1, v1;
  map.apply(320, 240, 2.10f, u0, v0);
  map.apply(320, 240, 2.25f, u1, v1);
  EXPECT_LT(std::hypot(u1 - u0, v1 - v0), 0.2);
  EXPECT_LT(front_error_px(map, 0, 0.02, true), 0.05);
}

TEST(SwayMap, TrackingNoiseOnABodyThatStoodStillFitsNoParallax) {
  Pairs p = ring_pairs(0, 0);
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0, 0.1f);  // LK's error on a still body, pixels
  for (cv::Point2f& q : p.dst) q += cv::Point2f(noise(rng), noise(rng));
  SwayMap map;
  ASSERT_TRUE(fit_affine(p.src.data(), p.dst.data(), p.keep.data(), static_cast<int>(p.src.size()), map));
  std::vector<float> scratch(p.src.size());
  EXPECT_FALSE(fit_parallax(p.src.data(), p.dst.data(), p.z.data(), p.keep.data(), static_cast<int>(p.src.size()), {},
                            scratch, map))
      << "a depth term fitted to noise: dz " << map.dz[0] << ", " << map.dz[1];
}

TEST(SwayMap, FlatRingFitsNoParallax) {
  Pairs p = ring_pairs(3, 0.02);
  for (float& z : p.z) z = 2.1f;  // no depth spread: the depth term cannot be told apart
  SwayMap map;
  std::vector<float> scratch(p.src.size());
  EXPECT_FALSE(fit_parallax(p.src.data(), p.dst.data(), p.z.data(), p.keep.data(), static_cast<int>(p.src.size()), {},
                            scratch, map));
  EXPECT_EQ(map.dz[0], 0);
  EXPECT_EQ(map.m[0], 1) << "left unchanged";
}

TEST(SwayMap, DepthBeyondTheFittedRangeIsClamped) {
  SwayMap map;
  map.dz[0] = -10;
  map.z0 = 2.0f, map.z_lo = 1.9f, map.z_hi = 2.1f;
  float u, v;
  map.apply(100, 50, 1.0f, u, v);
  EXPECT_FLOAT_EQ(u, 101) << "1.0 m clamps to 1.9 m: -10 px/m x -0.1 m";
  EXPECT_FLOAT_EQ(v, 50);
  map.apply(100, 50, 5.0f, u, v);
  EXPECT_FLOAT_EQ(u, 99);
}

TEST(SwayMap, TooFewPairsLeaveTheMapAlone) {
  Pairs p = ring_pairs(3, 0.02);
  std::fill(p.keep.begin() + 5, p.keep.end(), 0);
  SwayMap map;
  std::vector<float> scratch(p.src.size());
  EXPECT_FALSE(fit_parallax(p.src.data(), p.dst.data(), p.z.data(), p.keep.data(), static_cast<int>(p.src.size()), {},
                            scratch, map));
  EXPECT_EQ(map.m[2], 0);
}

}  // namespace
}  // namespace boothscan::core
