#include "core/adaptive_sample.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <set>
#include <utility>
#include <vector>

namespace boothscan::core {
namespace {

Limits limits(int w, int h) {
  Limits l;
  l.max_width = w;
  l.max_height = h;
  return l;
}

// A person-like blob: torso ellipse, head, one arm held out; depth a gentle
// dome so the interior is not perfectly flat.
void person(int w, int h, DepthImage& depth, GreyImage& mask) {
  depth.allocate(w, h);
  mask.allocate(w, h);
  cv::Mat m(h, w, CV_8UC1, mask.data());
  const double s = h / 120.0;
  cv::ellipse(m, cv::Point(w / 2, static_cast<int>(70 * s)), cv::Size(static_cast<int>(20 * s), static_cast<int>(35 * s)), 0, 0, 360, 255, -1);
  cv::circle(m, cv::Point(w / 2, static_cast<int>(25 * s)), static_cast<int>(10 * s), 255, -1);
  cv::rectangle(m, cv::Rect(w / 2 + static_cast<int>(18 * s), static_cast<int>(50 * s), static_cast<int>(30 * s), static_cast<int>(7 * s)), 255, -1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (mask.at(x, y)) {
        const double dx = (x - w / 2.0) / (25 * s);
        depth.at(x, y) = static_cast<std::uint16_t>(1500 + 60 * dx * dx);
      }
}

TEST(AdaptiveSample, SamplesAreInsideTheMaskWithDepthAndUnique) {
  DepthImage depth;
  GreyImage mask;
  person(160, 120, depth, mask);
  for (int x = 70; x < 80; ++x) depth.at(x, 80) = 0;  // a row of dropped pixels inside
  AdaptiveSampler sampler(limits(160, 120));
  std::vector<PixelPoint> out(5000);
  auto stats = sampler.run(depth.view(), mask.view(), SampleParams{}, out);
  ASSERT_TRUE(stats) << stats.error().message;
  ASSERT_GT(stats->samples, 20);
  std::set<std::pair<int, int>> seen;
  for (int i = 0; i < stats->samples; ++i) {
    const PixelPoint q = out[i];
    ASSERT_TRUE(q.x >= 0 && q.x < 160 && q.y >= 0 && q.y < 120);
    EXPECT_NE(mask.at(q.x, q.y), 0) << "sample outside the mask at " << q.x << "," << q.y;
    EXPECT_NE(depth.at(q.x, q.y), 0) << "sample without depth at " << q.x << "," << q.y;
    EXPECT_TRUE(seen.insert({q.x, q.y}).second) << "duplicate sample " << q.x << "," << q.y;
  }
}

TEST(AdaptiveSample, MoreSamplesWhereDepthVaries) {
  const int w = 128, h = 128;
  DepthImage depth(w, h);
  GreyImage mask(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      mask.at(x, y) = 255;
      // Left half a flat wall, right half a corrugated surface (+-80 mm).
      depth.at(x, y) = x < w / 2 ? 1500 : static_cast<std::uint16_t>(1500 + 80 * std::sin(x * 0.4) * std::cos(y * 0.3));
    }
  AdaptiveSampler sampler(limits(w, h));
  std::vector<PixelPoint> out(5000);
  auto stats = sampler.run(depth.view(), mask.view(), SampleParams{}, out);
  ASSERT_TRUE(stats) << stats.error().message;
  int left = 0, right = 0;
  for (int i = 0; i < stats->samples; ++i) (out[i].x < w / 2 - 1 ? left : right)++;
  EXPECT_GT(right, 4 * left) << "flat half " << left << " samples, varying half " << right;
}

TEST(AdaptiveSample, FlatInteriorIsSampledAtTheLargestBlock) {
  const int w = 160, h = 160;
  DepthImage depth(w, h);
  GreyImage mask(w, h);
  cv::Mat m(h, w, CV_8UC1, mask.data());
  cv::circle(m, cv::Point(80, 80), 70, 255, -1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (mask.at(x, y)) depth.at(x, y) = 2000;
  AdaptiveSampler sampler(limits(w, h));
  std::vector<PixelPoint> out(5000);
  SampleParams p;
  auto stats = sampler.run(depth.view(), mask.view(), p, out);
  ASSERT_TRUE(stats) << stats.error().message;
  // Deep inside (well away from the outline) neighbouring samples are a
  // whole max block apart; near the outline blocks shrink to min_block_px.
  int deep = 0, near_edge = 0;
  for (int i = 0; i < stats->samples; ++i) {
    const double r = std::hypot(out[i].x - 80, out[i].y - 80);
    if (r < 25) {
      ++deep;
      for (int j = 0; j < stats->samples; ++j) {
        if (j == i) continue;
        const int dx = std::abs(out[j].x - out[i].x), dy = std::abs(out[j].y - out[i].y);
        EXPECT_FALSE(dx < p.max_block_px && dy < p.max_block_px)
            << "samples " << out[i].x << "," << out[i].y << " and " << out[j].x << "," << out[j].y;
      }
    }
    if (r > 62) ++near_edge;
  }
  EXPECT_GT(deep, 0);
  EXPECT_GT(near_edge, 8 * deep) << "the outline is sampled densely";
}

TEST(AdaptiveSample, DepthScaledToleranceSamplesAFarRampMoreCoarsely) {
  const int w = 128, h = 128;
  DepthImage depth(w, h);
  GreyImage mask(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      mask.at(x, y) = 255;
      depth.at(x, y) = static_cast<std::uint16_t>(3000 + 2 * x);  // 64 mm per 32 px
    }
  AdaptiveSampler sampler(limits(w, h));
  std::vector<PixelPoint> out(5000);
  SampleParams p;
  auto fixed = sampler.run(depth.view(), mask.view(), p, out);
  p.depth_tol_mm_per_m = 20;  // 15 + 60 mm at 3 m
  auto scaled = sampler.run(depth.view(), mask.view(), p, out);
  ASSERT_TRUE(fixed && scaled);
  EXPECT_LT(scaled->samples, fixed->samples / 2) << scaled->samples << " vs " << fixed->samples;
}

TEST(AdaptiveSample, OverCapacityNamesTheConfigKey) {
  DepthImage depth;
  GreyImage mask;
  person(160, 120, depth, mask);
  Limits l = limits(160, 120);
  l.max_samples = 10;
  AdaptiveSampler sampler(l);
  std::vector<PixelPoint> out(5000);
  auto r = sampler.run(depth.view(), mask.view(), SampleParams{}, out);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::LimitExceeded);
  EXPECT_NE(r.error().message.find("core.limits.max_samples"), std::string::npos) << r.error().message;
}

TEST(AdaptiveSample, RejectsBlockSizesThatAreNotPowersOfTwoApart) {
  DepthImage depth(32, 32);
  GreyImage mask(32, 32);
  AdaptiveSampler sampler(limits(32, 32));
  std::vector<PixelPoint> out(100);
  SampleParams p;
  p.min_block_px = 3;
  p.max_block_px = 32;
  EXPECT_EQ(sampler.run(depth.view(), mask.view(), p, out).error().code, Errc::InvalidInput);
}

TEST(AdaptiveSample, EmptyMaskGivesNoSamples) {
  DepthImage depth(32, 32);
  GreyImage mask(32, 32);
  AdaptiveSampler sampler(limits(32, 32));
  std::vector<PixelPoint> out(100);
  auto r = sampler.run(depth.view(), mask.view(), SampleParams{}, out);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->samples, 0);
}

}  // namespace
}  // namespace boothscan::core
