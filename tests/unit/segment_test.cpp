#include "core/segment.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

namespace boothscan::core {
namespace {

constexpr int kW = 160, kH = 120;

Intrinsics intrinsics() { return Intrinsics{120.0, 120.0, 79.5, 59.5, kW, kH}; }

Limits limits() {
  Limits l;
  l.max_width = kW;
  l.max_height = kH;
  return l;
}

// World: y up, floor y = 0, camera at height 1.2 m pitched down by `pitch`;
// axis-aligned boxes stand on the floor; a wall at world z = wall_mm.
struct Box {
  double x0, x1, y0, y1, z0, z1;  // mm
};
struct Scene {
  double pitch_deg = 20.0;
  double camera_height_mm = 1200.0;
  double wall_mm = 4000.0;
  bool floor = true;
  std::vector<Box> boxes;
};

// Renders depth (camera z, mm); `hit_box` (optional) receives 1 + box index
// of the first surface hit, 0 for floor/wall/nothing.
DepthImage render(const Scene& s, std::vector<int>* hit_box = nullptr) {
  const Intrinsics k = intrinsics();
  const double th = s.pitch_deg * std::numbers::pi / 180.0;
  // Camera axes in the world: right, down, forward.
  const double down_y = -std::cos(th), down_z = -std::sin(th);
  const double fwd_y = -std::sin(th), fwd_z = std::cos(th);
  DepthImage img(kW, kH);
  if (hit_box) hit_box->assign(kW * kH, 0);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      const double a = (u - k.cx) / k.fx, b = (v - k.cy) / k.fy;
      const double dx = a, dy = b * down_y + fwd_y, dz = b * down_z + fwd_z;
      const double oy = s.camera_height_mm;
      double best = 1e18;
      int which = 0;
      if (s.floor && dy < 0) best = std::min(best, -oy / dy);
      if (dz > 0) best = std::min(best, s.wall_mm / dz);
      for (std::size_t i = 0; i < s.boxes.size(); ++i) {
        const Box& bx = s.boxes[i];
        double t0 = 0, t1 = 1e18;
        auto slab = [&](double o, double d, double lo, double hi) {
          if (std::abs(d) < 1e-12) return o >= lo && o <= hi;
          double ta = (lo - o) / d, tb = (hi - o) / d;
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
          return t0 <= t1;
        };
        if (slab(0, dx, bx.x0, bx.x1) && slab(oy, dy, bx.y0, bx.y1) && slab(0, dz, bx.z0, bx.z1) &&
            t0 < best) {
          best = t0;
          which = static_cast<int>(i) + 1;
        }
      }
      if (best < 65000) img.at(u, v) = static_cast<std::uint16_t>(std::lround(best));
      if (hit_box) (*hit_box)[v * kW + u] = which;
    }
  return img;
}

struct Counts {
  int inside = 0, outside = 0, total_object = 0;
};
Counts compare(const GreyImage& mask, const std::vector<int>& hit, int object) {
  Counts c;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const bool on = hit[y * kW + x] == object;
      c.total_object += on;
      if (mask.at(x, y)) (on ? c.inside : c.outside)++;
    }
  return c;
}

TEST(Segment, FloorRemovalKeepsOnlyTheBoxStandingOnATiltedFloor) {
  Scene s;
  s.boxes.push_back({-300, 300, 0, 900, 1800, 2100});
  std::vector<int> hit;
  DepthImage depth = render(s, &hit);
  GreyImage mask(kW, kH);
  Segmenter seg(limits());
  auto stats = seg.run(depth.view(), {}, intrinsics(), mask.view(), SegmentParams{});
  ASSERT_TRUE(stats) << stats.error().message;
  ASSERT_TRUE(stats->floor_removed);
  const double th = 20.0 * std::numbers::pi / 180.0;
  EXPECT_NEAR(stats->floor.ny, -std::cos(th), 0.01);
  EXPECT_NEAR(stats->floor.nz, -std::sin(th), 0.01);
  EXPECT_NEAR(stats->floor.d_mm, 1200.0, 10.0) << "camera height above the floor";
  const Counts c = compare(mask, hit, 1);
  EXPECT_EQ(c.outside, 0) << "mask pixels off the box";
  EXPECT_GE(c.inside, c.total_object * 95 / 100) << "box pixels kept: " << c.inside << " of " << c.total_object;
  EXPECT_EQ(stats->components, 1);
  EXPECT_EQ(stats->kept_area_px, c.inside);
}

TEST(Segment, WithoutTheFloorFitTheFloorJoinsTheBox) {
  // The negative control: the same scene with floor removal off gives one
  // component holding box and floor, so the test above measures the fit.
  Scene s;
  s.boxes.push_back({-300, 300, 0, 900, 1800, 2100});
  std::vector<int> hit;
  DepthImage depth = render(s, &hit);
  GreyImage mask(kW, kH);
  Segmenter seg(limits());
  SegmentParams p;
  p.remove_floor = false;
  auto stats = seg.run(depth.view(), {}, intrinsics(), mask.view(), p);
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_FALSE(stats->floor_removed);
  EXPECT_GT(compare(mask, hit, 1).outside, 1000);
}

TEST(Segment, BackgroundSubtractionKeepsOnlyTheObject) {
  Scene empty;
  empty.wall_mm = 2600;  // within range: only the background frame removes it
  DepthImage bg = render(empty);
  Scene s = empty;
  s.boxes.push_back({-250, 250, 0, 1100, 1500, 1800});
  std::vector<int> hit;
  DepthImage depth = render(s, &hit);
  // Holes in the background (no data) count as far: the object stays.
  for (int y = 40; y < 60; ++y)
    for (int x = 70; x < 90; ++x) bg.at(x, y) = 0;
  GreyImage mask(kW, kH);
  Segmenter seg(limits());
  auto stats = seg.run(depth.view(), bg.view(), intrinsics(), mask.view(), SegmentParams{});
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_TRUE(stats->used_background);
  EXPECT_FALSE(stats->floor_removed);
  const Counts c = compare(mask, hit, 1);
  EXPECT_EQ(c.outside, 0);
  // Box pixels within tol(z) of the floor behind them (the feet) are lost.
  EXPECT_GE(c.inside, c.total_object * 95 / 100) << c.inside << " of " << c.total_object;
  for (int y = 40; y < 60; ++y)
    for (int x = 70; x < 90; ++x)
      if (hit[y * kW + x] == 1) {
        ASSERT_EQ(mask.at(x, y), 255) << "at " << x << "," << y;
      }
}

TEST(Segment, ReportsEveryPersonAndKeepsTheLargest) {
  Scene s;
  s.boxes.push_back({-700, -300, 0, 1000, 1800, 2000});  // larger (nearer, taller)
  s.boxes.push_back({250, 550, 0, 700, 2200, 2400});
  std::vector<int> hit;
  DepthImage depth = render(s, &hit);
  // An island: a few flying pixels in front of the wall, high up.
  for (int y = 5; y < 9; ++y)
    for (int x = 150; x < 154; ++x) depth.at(x, y) = 1000;
  GreyImage mask(kW, kH);
  Segmenter seg(limits());
  auto stats = seg.run(depth.view(), {}, intrinsics(), mask.view(), SegmentParams{});
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->components, 2) << "two people above min_component_px, the island not counted";
  EXPECT_GT(stats->component_areas_px[0], stats->component_areas_px[1]);
  EXPECT_EQ(stats->component_areas_px[2], 0);
  EXPECT_EQ(compare(mask, hit, 2).inside, 0) << "the smaller person must not be in the mask";
  EXPECT_GT(compare(mask, hit, 1).inside, 0);
  EXPECT_EQ(mask.at(151, 6), 0) << "island removed";
  EXPECT_EQ(stats->kept_area_px, stats->component_areas_px[0]);
}

TEST(Segment, FrontalBodyIsNotTakenForTheFloor) {
  // No floor in view, a large frontal surface filling the lower half: the
  // tilt constraint must reject it as a floor plane.
  Scene s;
  s.floor = false;
  s.pitch_deg = 0;
  s.boxes.push_back({-2000, 2000, -3000, 1100, 1500, 1700});
  std::vector<int> hit;
  DepthImage depth = render(s, &hit);
  GreyImage mask(kW, kH);
  Segmenter seg(limits());
  auto stats = seg.run(depth.view(), {}, intrinsics(), mask.view(), SegmentParams{});
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_FALSE(stats->floor_removed);
  const Counts c = compare(mask, hit, 1);
  EXPECT_GT(c.total_object, kW * kH / 3);
  EXPECT_EQ(c.inside, c.total_object) << "the whole frontal surface is kept";
}

TEST(Segment, EmptySceneGivesAnEmptyMaskNotAnError) {
  DepthImage depth(kW, kH);
  GreyImage mask(kW, kH);
  mask.at(3, 3) = 255;
  Segmenter seg(limits());
  auto stats = seg.run(depth.view(), {}, intrinsics(), mask.view(), SegmentParams{});
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->components, 0);
  EXPECT_EQ(stats->kept_area_px, 0);
  EXPECT_EQ(mask.at(3, 3), 0);
}

TEST(Segment, RejectsMismatchedSizesAndOversizedImages) {
  Segmenter seg(limits());
  DepthImage depth(kW, kH), bg(10, 10), big(kW + 1, kH);
  GreyImage mask(kW, kH), big_mask(kW + 1, kH);
  EXPECT_EQ(seg.run(depth.view(), bg.view(), intrinsics(), mask.view(), {}).error().code, Errc::InvalidInput);
  auto r = seg.run(big.view(), {}, intrinsics(), big_mask.view(), {});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::LimitExceeded);
  EXPECT_NE(r.error().message.find("core.limits.max_width"), std::string::npos) << r.error().message;
  EXPECT_EQ(seg.run(depth.view(), {}, Intrinsics{}, mask.view(), {}).error().code, Errc::InvalidInput)
      << "floor removal without intrinsics";
}

}  // namespace
}  // namespace boothscan::core
