#include "core/depth_filter.h"

#include <gtest/gtest.h>

#include <cstdlib>

#include <opencv2/imgproc.hpp>

namespace boothscan::core {
namespace {

Limits small_limits() {
  Limits l;
  l.max_width = 160;
  l.max_height = 120;
  return l;
}

DepthImage disc(int w, int h, int cx, int cy, int radius, std::uint16_t depth) {
  DepthImage img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if ((x - cx) * (x - cx) + (y - cy) * (y - cy) <= radius * radius) img.at(x, y) = depth;
  return img;
}

int count_nonzero(const DepthImage& img) {
  int n = 0;
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) n += img.at(x, y) != 0;
  return n;
}

// Neither median nor closing: what the range gate and the pixel rejection
// leave.
DepthFilterParams rejection_only() {
  DepthFilterParams p;
  p.median_px = 1;
  p.close_px = 1;
  return p;
}

TEST(DepthFilter, RangeGateZeroesTooNearAndTooFar) {
  DepthImage in(40, 30);
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) in.at(x, y) = x < 10 ? 200 : (x < 30 ? 1500 : 6000);
  DepthImage out(40, 30);
  DepthFilter filter(small_limits());
  DepthFilterParams p = rejection_only();
  auto stats = filter.run(in.view(), out.view(), p);
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->gated_px, 20 * 30) << "10 columns too near + 10 too far";
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x)
      ASSERT_EQ(out.at(x, y), (x >= 10 && x < 30) ? 1500 : 0) << "at " << x << "," << y;
}

TEST(DepthFilter, BadPixelMaskDropsMarkedPixels) {
  DepthImage in(20, 20);
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 20; ++x) in.at(x, y) = 1000;
  GreyImage bad(20, 20);
  bad.at(3, 4) = 1;
  bad.at(10, 11) = 255;
  DepthImage out(20, 20);
  DepthFilter filter(small_limits());
  DepthFilterParams p = rejection_only();
  auto stats = filter.run(in.view(), out.view(), p, bad.view());
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->bad_px, 2);
  EXPECT_EQ(out.at(3, 4), 0);
  EXPECT_EQ(out.at(10, 11), 0);
  EXPECT_EQ(out.at(5, 5), 1000);
}

TEST(DepthFilter, MedianRemovesSaltNoise) {
  DepthImage in = disc(80, 60, 40, 30, 20, 1500);
  // Salt: isolated flying pixels in the background and spikes on the body.
  const int salt[][2] = {{5, 5}, {70, 8}, {60, 50}, {10, 50}};
  for (auto& s : salt) in.at(s[0], s[1]) = 900;
  in.at(40, 30) = 3500;
  in.at(35, 25) = 500;
  DepthImage out(80, 60);
  DepthFilter filter(small_limits());
  DepthFilterParams p;
  p.close_px = 1;
  auto stats = filter.run(in.view(), out.view(), p);
  ASSERT_TRUE(stats) << stats.error().message;
  for (auto& s : salt) EXPECT_EQ(out.at(s[0], s[1]), 0) << "salt at " << s[0] << "," << s[1];
  EXPECT_EQ(out.at(40, 30), 1500) << "spike on the body";
  EXPECT_EQ(out.at(35, 25), 1500) << "dip on the body";
  EXPECT_GE(stats->median_dropped_px, 4);
}

TEST(DepthFilter, ALoneSpikeBesideTheOutlineDoesNotBecomeTheOutlinesDepth) {
  // A body (columns 10-28) with a two-pixel bump at (29, 29) and (29, 30),
  // and a stuck pixel at 1.2 m just outside the bump. The 5x5 window of the
  // bump's pixel (29, 30) then holds 12 body pixels, the spike and 12 empty
  // ones: its median is the spike, and the outline there would stand 1 m in
  // front of the body (seen on synth arm-across seed 1).
  DepthImage in(80, 60);
  for (int y = 10; y < 50; ++y)
    for (int x = 10; x <= 28; ++x) in.at(x, y) = 2200;
  in.at(29, 29) = in.at(29, 30) = 2200;
  in.at(30, 30) = 1200;
  DepthImage out(80, 60);
  DepthFilter filter(small_limits());
  auto stats = filter.run(in.view(), out.view(), DepthFilterParams{});
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->spike_px, 1);
  EXPECT_EQ(out.at(30, 30), 0);
  // The bump's pixel keeps the body's depth or, a thin spur once the spike
  // is gone, is dropped by the median; never the spike's 1.2 m.
  EXPECT_TRUE(out.at(29, 30) == 0 || std::abs(out.at(29, 30) - 2200) <= 30) << "(29, 30) at " << out.at(29, 30);
  // Two stuck pixels one and two pixels inside a staircase outline: the
  // capture of synth arm-across seed 13 (columns 309-319, rows 112-120 of the
  // image, the body continuing below and to the right at 2.11 m).
  const std::uint16_t patch[9][11] = {
      {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0},
      {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0},
      {0, 0, 0, 0, 0, 0, 0, 0, 2142, 2123, 2134},
      {0, 0, 0, 0, 0, 0, 0, 2137, 2128, 2130, 2134},
      {0, 0, 0, 0, 0, 2144, 2133, 2138, 2127, 2123, 2111},
      {0, 0, 0, 0, 2140, 2134, 2130, 2123, 1139, 2116, 2109},
      {0, 0, 0, 2151, 2139, 1139, 2126, 2132, 2105, 2098, 2098},
      {0, 0, 0, 2143, 2115, 2118, 2112, 2105, 2099, 2103, 2107},
      {0, 0, 2145, 2136, 2125, 2127, 2102, 2112, 2116, 2098, 2098}};
  DepthImage stair(80, 60);
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 80; ++x) {
      const int py = y - 10, px = x - 10;  // the patch's top-left at (10, 10)
      if (py >= 0 && py < 9 && px >= 0 && px < 11) stair.at(x, y) = patch[py][px];
      else if ((py >= 9 && px >= 0) || (py >= 0 && px >= 11)) stair.at(x, y) = 2110;
    }
  stats = filter.run(stair.view(), out.view(), DepthFilterParams{});
  ASSERT_TRUE(stats);
  EXPECT_EQ(stats->spike_px, 2);
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 80; ++x)
      EXPECT_TRUE(out.at(x, y) == 0 || out.at(x, y) > 2000) << "(" << x << ", " << y << ") at " << out.at(x, y);
  // Deep inside the body the median still handles a spike alone.
  DepthImage on_body = disc(80, 60, 40, 30, 20, 1500);
  on_body.at(35, 25) = 500;
  stats = filter.run(on_body.view(), out.view(), DepthFilterParams{});
  ASSERT_TRUE(stats);
  EXPECT_EQ(stats->spike_px, 0);
  EXPECT_EQ(out.at(35, 25), 1500);
}

// Copies an R x C patch of depths into a 40x30 image, top-left at (10, 10).
template <std::size_t R, std::size_t C>
DepthImage patch_image(const std::uint16_t (&patch)[R][C]) {
  DepthImage img(40, 30);
  for (std::size_t y = 0; y < R; ++y)
    for (std::size_t x = 0; x < C; ++x) img.at(static_cast<int>(x) + 10, static_cast<int>(y) + 10) = patch[y][x];
  return img;
}

TEST(DepthFilter, AMixedPixelOneLostPixelFromTheNearerSurfaceIsDropped) {
  // Synth arm-across with wall and floor, seed 1, capture frame: columns
  // 288-299, rows 272-282, the wall at 3.2 m on the left, a leg at 2.15 m on
  // the right, mixed values between. (294, 277) at 2.747 m (here (16, 15))
  // has one agreeing neighbour (2.730 m), the wall, and lost pixels where the
  // leg would be; past them lies the leg. It became a silhouette vertex 0.6 m
  // behind the body.
  const std::uint16_t leg[11][12] = {
      {3199, 3211, 3182, 3213, 3189, 3196, 3220, 2983, 2156, 2138, 2134, 2136},
      {3203, 3206, 3194, 3219, 3196, 3197, 3008, 2166, 2154, 2144, 2141, 2129},
      {3190, 3205, 3205, 3197, 3195, 3225, 3206, 2591, 2150, 2141, 2133, 2128},
      {3192, 3162, 3190, 3202, 3205, 3171, 0, 2170, 2165, 2155, 2140, 2145},
      {3181, 3176, 3203, 3173, 3204, 3176, 3201, 2730, 2143, 2157, 2136, 2143},
      {3183, 3217, 3173, 3186, 3169, 3221, 2747, 0, 2148, 2142, 2134, 2132},
      {3196, 3197, 3196, 3189, 3185, 3171, 0, 0, 2152, 2147, 2135, 2128},
      {3192, 3200, 3198, 3197, 3225, 3210, 2713, 2166, 2157, 2150, 2141, 2127},
      {3194, 3188, 3183, 3194, 3191, 3203, 2969, 3041, 2149, 2150, 2138, 2128},
      {3200, 3216, 3220, 3195, 3199, 3210, 0, 0, 2156, 2137, 2134, 2138},
      {3195, 3209, 3176, 3187, 3189, 3228, 0, 2361, 0, 2147, 2135, 2138}};
  DepthFilter filter(small_limits());
  DepthImage in = patch_image(leg), out(40, 30);
  auto stats = filter.run(in.view(), out.view(), rejection_only());
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(out.at(16, 15), 0) << "the mixed pixel at 2.747 m";
  EXPECT_EQ(out.at(17, 14), 0) << "its agreeing mixed neighbour at 2.730 m";
  EXPECT_EQ(out.at(18, 15), 2148) << "the leg";
  // With the median and closing too, nothing between leg and wall is left
  // in the rows where the leg's edge was lost.
  stats = filter.run(in.view(), out.view(), DepthFilterParams{});
  ASSERT_TRUE(stats);
  for (int y = 13; y <= 17; ++y)
    for (int x = 10; x < 22; ++x)
      EXPECT_TRUE(out.at(x, y) < 2300 || out.at(x, y) > 3100) << "(" << x << ", " << y << ") at " << out.at(x, y);

  // The same recording, columns 290-301, rows 203-211: a forearm at 2.03 m
  // above a lost row, the torso's flank below it at 2.12-2.18 m and the wall
  // at 3.2 m. (296, 207) at 2.182 m (here (16, 14)) has one agreeing
  // neighbour, lost ones with the forearm past them, and the wall: a pixel of
  // the flank, near the forearm's depth against the gap to the wall. It
  // bounds the hole behind the forearm and is kept.
  const std::uint16_t flank[9][12] = {
      {2036, 2030, 2032, 2029, 2023, 2023, 2020, 2024, 2022, 2015, 2018, 2023},
      {2033, 2038, 2030, 2035, 2027, 2035, 2037, 2025, 2022, 2022, 2035, 2024},
      {2036, 2039, 2050, 2039, 2041, 2043, 2036, 2032, 2028, 2023, 2030, 0},
      {2046, 0, 2787, 0, 0, 0, 0, 0, 2116, 0, 0, 2093},
      {2063, 3197, 0, 0, 2587, 3174, 2182, 2164, 0, 2121, 2143, 2142},
      {3208, 3223, 3219, 3205, 3201, 3194, 0, 0, 2146, 2129, 2137, 2122},
      {3190, 3194, 3208, 3161, 3200, 3169, 3205, 2170, 2156, 2149, 2147, 2133},
      {3177, 3203, 3198, 3184, 3201, 3211, 0, 0, 2159, 2154, 2144, 2136},
      {3189, 3190, 3200, 3215, 3195, 3176, 0, 2184, 2164, 2155, 2147, 2146}};
  in = patch_image(flank);
  stats = filter.run(in.view(), out.view(), rejection_only());
  ASSERT_TRUE(stats);
  EXPECT_EQ(out.at(16, 14), 2182) << "the flank pixel";
  EXPECT_EQ(out.at(14, 14), 0) << "the mixed pixel at 2.587 m beside it";
}

TEST(DepthFilter, AMixedPixelFarFromBothSidesNeedsThreeAgreeingNeighbours) {
  // Synth no-occlusion with wall and floor, seed 5, capture frame: columns
  // 346-358, rows 156-166, the shoulder at 2.15-2.19 m below left, the wall
  // at 3.2 m. (352, 161) at 2.809 m (here (16, 15)) is the middle of three
  // mixed pixels and agrees with two (2.793 and 2.822 m); it became a
  // silhouette vertex 0.6 m behind the body.
  const std::uint16_t shoulder[11][13] = {
      {3195, 3175, 3203, 3205, 3210, 3194, 3191, 3209, 3202, 3209, 3176, 3190, 3196},
      {3192, 3228, 3211, 3171, 3190, 3200, 3184, 3200, 3190, 3202, 3166, 3202, 3202},
      {0, 3194, 3184, 3195, 3213, 3211, 3208, 3222, 3182, 3177, 3213, 3208, 3223},
      {0, 0, 3209, 3178, 0, 3186, 3216, 3203, 3195, 3195, 3179, 3193, 3212},
      {2166, 2176, 2452, 0, 2182, 2793, 3178, 3217, 3210, 3185, 3190, 3216, 3227},
      {2157, 2164, 2175, 2167, 2188, 2822, 2809, 2606, 3201, 3180, 3220, 3218, 3211},
      {2148, 2157, 2153, 2172, 2173, 2171, 2176, 0, 3203, 3201, 3204, 3172, 3210},
      {2163, 2155, 2163, 2174, 2168, 2181, 2171, 2191, 3225, 3198, 3182, 3172, 3201},
      {2141, 2147, 2150, 2160, 2161, 2166, 2172, 2181, 2179, 2842, 3190, 3174, 3195},
      {2142, 2137, 2165, 2144, 2176, 2153, 2166, 2176, 0, 2774, 3181, 3216, 3215},
      {2142, 2151, 2147, 2163, 2165, 2172, 2160, 2186, 0, 0, 3207, 3226, 3189}};
  DepthFilter filter(small_limits());
  DepthFilterParams p = rejection_only();
  const DepthImage in = patch_image(shoulder);
  DepthImage out(40, 30);
  auto stats = filter.run(in.view(), out.view(), p);
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(out.at(16, 15), 0) << "the middle mixed pixel at 2.809 m";
  EXPECT_EQ(out.at(15, 14), 0) << "its neighbour at 2.793 m";
  EXPECT_EQ(out.at(15, 15), 0) << "its neighbour at 2.822 m";
  for (int x = 10; x <= 16; ++x) EXPECT_NE(out.at(x, 16), 0) << "the shoulder's top row at x " << x;
  // The rule is what drops it: with two agreeing neighbours enough, it stays.
  p.flying_wide_min_neighbours = 2;
  stats = filter.run(in.view(), out.view(), p);
  ASSERT_TRUE(stats);
  EXPECT_EQ(out.at(16, 15), 2809);
}

TEST(DepthFilter, ARunOfMixedPixelsTwoDeepIsDroppedWhole) {
  // Synth no-occlusion with wall and floor, seed 13, capture frame: columns
  // 307-317, rows 321-329, the shoulder at 2.13-2.18 m on the left, the wall
  // at 3.2 m. (312, 323) at 2.557 m (here (15, 12)) lies beyond two mixed
  // pixels (2.590 and 2.544 m) and has no nearer neighbour of its own; it
  // became a silhouette vertex 0.4 m behind the body.
  const std::uint16_t edge[9][11] = {
      {2143, 2145, 2150, 2159, 2170, 3213, 3202, 3197, 3215, 3216, 3207},
      {2146, 2133, 2157, 2165, 2696, 3178, 3212, 3187, 3202, 3171, 3171},
      {2132, 2147, 2156, 2174, 2590, 2557, 3203, 3190, 3187, 3200, 3200},
      {2143, 2158, 2160, 2161, 2544, 0, 3221, 3209, 3181, 3185, 3191},
      {2147, 2157, 2144, 2167, 2171, 3215, 3192, 3198, 3219, 3203, 3212},
      {2158, 2143, 2163, 2147, 2174, 3178, 3164, 3197, 3195, 3194, 3192},
      {2131, 2153, 2154, 2169, 2164, 0, 3194, 3207, 3199, 3200, 3232},
      {2145, 2146, 2157, 2153, 0, 2619, 3209, 3199, 3197, 3185, 3192},
      {2141, 2146, 2163, 2155, 2176, 2792, 3199, 3212, 3188, 3190, 3194}};
  DepthFilter filter(small_limits());
  DepthFilterParams p = rejection_only();
  const DepthImage in = patch_image(edge);
  DepthImage out(40, 30);
  auto stats = filter.run(in.view(), out.view(), p);
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(out.at(14, 12), 0) << "the inner mixed pixel at 2.590 m";
  EXPECT_EQ(out.at(14, 13), 0) << "the inner mixed pixel at 2.544 m";
  EXPECT_EQ(out.at(15, 12), 0) << "the outer mixed pixel at 2.557 m";
  for (int y = 10; y < 19; ++y) EXPECT_NE(out.at(10, y), 0) << "the shoulder at row " << y;
  // One pass drops the inner pixels only.
  p.flying_wall_passes = 1;
  stats = filter.run(in.view(), out.view(), p);
  ASSERT_TRUE(stats);
  EXPECT_EQ(out.at(14, 12), 0);
  EXPECT_EQ(out.at(15, 12), 2557);
}

TEST(DepthFilter, ClosingFillsAHoleButNotANotchOutside) {
  DepthImage in(80, 60);
  // A rectangle body with a 3x3 hole inside and a 3-px-wide notch cut into
  // its top edge (open to the empty background).
  for (int y = 10; y < 50; ++y)
    for (int x = 15; x < 65; ++x) in.at(x, y) = 1500;
  for (int y = 29; y < 32; ++y)
    for (int x = 39; x < 42; ++x) in.at(x, y) = 0;
  for (int y = 10; y < 20; ++y)
    for (int x = 25; x < 28; ++x) in.at(x, y) = 0;
  DepthImage out(80, 60);
  DepthFilter filter(small_limits());
  DepthFilterParams p;
  p.median_px = 1;
  auto stats = filter.run(in.view(), out.view(), p);
  ASSERT_TRUE(stats) << stats.error().message;
  for (int y = 29; y < 32; ++y)
    for (int x = 39; x < 42; ++x) EXPECT_EQ(out.at(x, y), 1500) << "hole pixel " << x << "," << y;
  for (int y = 10; y < 20; ++y)
    for (int x = 25; x < 28; ++x) EXPECT_EQ(out.at(x, y), 0) << "notch pixel " << x << "," << y;
  EXPECT_EQ(stats->filled_px, 9);
}

TEST(DepthFilter, ClosingDoesNotBridgeAShadowBetweenBodyAndWall) {
  // Body at 1.5 m, wall at 3 m, a 2-px zero gap (IR shadow) between them,
  // closed at both ends so it is a hole topologically.
  DepthImage in(80, 60);
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 80; ++x) in.at(x, y) = 3000;
  for (int y = 10; y < 50; ++y)
    for (int x = 20; x < 40; ++x) in.at(x, y) = 1500;
  for (int y = 15; y < 45; ++y)
    for (int x = 40; x < 42; ++x) in.at(x, y) = 0;
  DepthImage out(80, 60);
  DepthFilter filter(small_limits());
  DepthFilterParams p;
  p.median_px = 1;
  auto stats = filter.run(in.view(), out.view(), p);
  ASSERT_TRUE(stats) << stats.error().message;
  for (int y = 17; y < 43; ++y)
    for (int x = 40; x < 42; ++x) EXPECT_EQ(out.at(x, y), 0) << "shadow pixel " << x << "," << y;
}

// The guarantee in the header: after the filter, the non-zero set is within
// the closing of the gated input's non-zero set, and no pixel outside the
// input's outline (zero and connected to the border) turns non-zero.
TEST(DepthFilter, NeverGrowsTheSilhouette) {
  // A person-like blob with ragged edges, notches, speckle holes and salt.
  DepthImage in(120, 100);
  cv::Mat m(100, 120, CV_16UC1, in.data());
  cv::ellipse(m, cv::Point(60, 55), cv::Size(22, 35), 0, 0, 360, cv::Scalar(1500), -1);
  cv::circle(m, cv::Point(60, 14), 10, cv::Scalar(1450), -1);
  cv::rectangle(m, cv::Rect(82, 40, 25, 6), cv::Scalar(1300), -1);  // arm
  cv::RNG rng(7);
  for (int i = 0; i < 400; ++i) {
    const int x = rng.uniform(0, 120), y = rng.uniform(0, 100);
    m.at<std::uint16_t>(y, x) = (i % 3 == 0) ? 1480 : 0;
  }
  for (int i = 0; i < 10; ++i) {  // notches along the right flank
    const int y = 40 + 3 * i;
    cv::line(m, cv::Point(80, y), cv::Point(76, y), cv::Scalar(0));
  }
  DepthImage out(120, 100);
  Limits limits = small_limits();
  DepthFilter filter(limits);
  auto stats = filter.run(in.view(), out.view(), DepthFilterParams{});
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_GT(stats->filled_px, 0) << "speckle holes inside the body should be filled";

  cv::Mat valid = (m > 0);
  cv::Mat closed;
  cv::morphologyEx(valid, closed, cv::MORPH_CLOSE,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)), cv::Point(-1, -1), 1,
                   cv::BORDER_CONSTANT, cv::Scalar(0));
  // Outside = zero pixels 4-connected to the border (flood fill of the zero set).
  cv::Mat zero = (m == 0) / 255;
  cv::Mat padded;
  cv::copyMakeBorder(zero, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(1));
  cv::floodFill(padded, cv::Point(0, 0), cv::Scalar(2), nullptr, cv::Scalar(0), cv::Scalar(0), 4);
  int grown = 0, outside_closed = 0;
  for (int y = 0; y < 100; ++y)
    for (int x = 0; x < 120; ++x) {
      if (out.at(x, y) == 0) continue;
      if (padded.at<std::uint8_t>(y + 1, x + 1) == 2) ++grown;
      if (closed.at<std::uint8_t>(y, x) == 0) ++outside_closed;
    }
  EXPECT_EQ(grown, 0) << "pixels outside the input outline turned non-zero";
  EXPECT_EQ(outside_closed, 0) << "non-zero pixels outside the closed input mask";
  EXPECT_LE(count_nonzero(out), cv::countNonZero(closed));
}

TEST(DepthFilter, OutputMayAliasInput) {
  DepthImage in = disc(60, 40, 30, 20, 12, 2000);
  in.at(30, 20) = 0;
  DepthImage copy = in;
  DepthImage out(60, 40);
  DepthFilter filter(small_limits());
  ASSERT_TRUE(filter.run(copy.view(), out.view(), DepthFilterParams{}));
  ASSERT_TRUE(filter.run(in.view(), in.view(), DepthFilterParams{}));
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 60; ++x) ASSERT_EQ(in.at(x, y), out.at(x, y)) << "at " << x << "," << y;
}

TEST(DepthFilter, RejectsImagesOverTheLimitNamingTheKey) {
  DepthImage in(200, 50), out(200, 50);
  DepthFilter filter(small_limits());
  auto r = filter.run(in.view(), out.view(), DepthFilterParams{});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::LimitExceeded);
  EXPECT_NE(r.error().message.find("core.limits.max_width"), std::string::npos) << r.error().message;
}

TEST(DepthFilter, RejectsBadParameters) {
  DepthImage in(20, 20), out(20, 20);
  DepthFilter filter(small_limits());
  DepthFilterParams p;
  p.close_px = 4;
  EXPECT_EQ(filter.run(in.view(), out.view(), p).error().code, Errc::InvalidInput);
  p = {};
  p.far_mm = p.near_mm;
  EXPECT_EQ(filter.run(in.view(), out.view(), p).error().code, Errc::InvalidInput);
  DepthImage small(10, 10);
  EXPECT_EQ(filter.run(in.view(), small.view(), DepthFilterParams{}).error().code, Errc::InvalidInput);
}

}  // namespace
}  // namespace boothscan::core
