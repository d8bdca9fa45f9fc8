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

TEST(DepthFilter, RangeGateZeroesTooNearAndTooFar) {
  DepthImage in(40, 30);
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) in.at(x, y) = x < 10 ? 200 : (x < 30 ? 1500 : 6000);
  DepthImage out(40, 30);
  DepthFilter filter(small_limits());
  DepthFilterParams p;
  p.median_px = 1;
  p.close_px = 1;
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
  DepthFilterParams p;
  p.median_px = 1;
  p.close_px = 1;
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
