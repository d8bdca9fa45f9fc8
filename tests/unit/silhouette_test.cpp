#include "core/silhouette.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <vector>

#include "core/adaptive_sample.h"
#include "core/depth_filter.h"
#include "core/segment.h"
#include "tests/support/alloc_counter.h"
#include "tests/support/opencv_threads.h"

// Heap allocations are counted by tests/support/alloc_counter (linked into
// every test binary), so a warm run can be shown to allocate nothing.

namespace boothscan::core {
namespace {

Limits limits(int w, int h) {
  Limits l;
  l.max_width = w;
  l.max_height = h;
  return l;
}

GreyImage mask_from(const cv::Mat& m) {
  GreyImage g(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) g.at(x, y) = m.at<std::uint8_t>(y, x);
  return g;
}

// --- independent checks (brute force, not the code under test) -----------

long long cross(PixelPoint o, PixelPoint a, PixelPoint b) {
  return static_cast<long long>(a.x - o.x) * (b.y - o.y) - static_cast<long long>(a.y - o.y) * (b.x - o.x);
}
bool on_seg(PixelPoint a, PixelPoint b, PixelPoint p) {
  return cross(a, b, p) == 0 && std::min(a.x, b.x) <= p.x && p.x <= std::max(a.x, b.x) &&
         std::min(a.y, b.y) <= p.y && p.y <= std::max(a.y, b.y);
}
bool meet(PixelPoint a, PixelPoint b, PixelPoint c, PixelPoint d) {
  const long long d1 = cross(c, d, a), d2 = cross(c, d, b), d3 = cross(a, b, c), d4 = cross(a, b, d);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) return true;
  return on_seg(c, d, a) || on_seg(c, d, b) || on_seg(a, b, c) || on_seg(a, b, d);
}

// Every pair of segments over all contours: only consecutive segments of one
// contour may meet, and only at their shared vertex.
int count_conflicts(const SilhouettePolygons& poly) {
  struct S {
    PixelPoint a, b;
    int c, i, n;
  };
  std::vector<S> segs;
  for (int c = 0; c < static_cast<int>(poly.contours.size()); ++c) {
    const auto& r = poly.contours[c];
    for (int i = 0; i < r.count; ++i)
      segs.push_back({poly.points[r.begin + i], poly.points[r.begin + (i + 1) % r.count], c, i, r.count});
  }
  int conflicts = 0;
  for (std::size_t s = 0; s < segs.size(); ++s)
    for (std::size_t t = s + 1; t < segs.size(); ++t) {
      const S &u = segs[s], &v = segs[t];
      if (u.c == v.c && ((u.i + 1) % u.n == v.i || (v.i + 1) % v.n == u.i)) {
        // Consecutive: the far endpoints must not lie on the other segment.
        const bool v_after = (u.i + 1) % u.n == v.i;
        const PixelPoint far_u = v_after ? u.a : u.b, far_v = v_after ? v.b : v.a;
        if (on_seg(u.a, u.b, far_v) || on_seg(v.a, v.b, far_u)) ++conflicts;
        continue;
      }
      if (meet(u.a, u.b, v.a, v.b)) ++conflicts;
    }
  return conflicts;
}

long long area2(const SilhouettePolygons& poly, const ContourRange& r) {
  long long s = 0;
  for (int i = 0; i < r.count; ++i) {
    const PixelPoint a = poly.points[r.begin + i], b = poly.points[r.begin + (i + 1) % r.count];
    s += static_cast<long long>(a.x) * b.y - static_cast<long long>(b.x) * a.y;
  }
  return s;
}

bool inside_even_odd(const SilhouettePolygons& poly, double x, double y) {
  bool in = false;
  for (const auto& r : poly.contours)
    for (int i = 0; i < r.count; ++i) {
      const PixelPoint a = poly.points[r.begin + i], b = poly.points[r.begin + (i + 1) % r.count];
      if ((a.y > y) != (b.y > y) && x < a.x + (b.x - a.x) * (y - a.y) / static_cast<double>(b.y - a.y)) in = !in;
    }
  return in;
}

double distance_to_polygons(const SilhouettePolygons& poly, PixelPoint p) {
  double best = 1e18;
  for (const auto& r : poly.contours)
    for (int i = 0; i < r.count; ++i) {
      const PixelPoint a = poly.points[r.begin + i], b = poly.points[r.begin + (i + 1) % r.count];
      const double ux = b.x - a.x, uy = b.y - a.y, wx = p.x - a.x, wy = p.y - a.y;
      const double l2 = ux * ux + uy * uy;
      const double t = l2 > 0 ? std::clamp((ux * wx + uy * wy) / l2, 0.0, 1.0) : 0.0;
      best = std::min(best, std::hypot(wx - t * ux, wy - t * uy));
    }
  return best;
}

void expect_clean(const SilhouettePolygons& poly) {
  for (const auto& r : poly.contours) {
    ASSERT_GE(r.count, 3);
    for (int i = 0; i < r.count; ++i)
      EXPECT_NE(poly.points[r.begin + i], poly.points[r.begin + (i + 1) % r.count])
          << "consecutive duplicate at index " << i;
    EXPECT_EQ(area2(poly, r) > 0, r.outer) << "orientation: outer > 0, inner < 0";
  }
  EXPECT_EQ(count_conflicts(poly), 0) << "segments cross or touch";
}

// A person-like blob at any scale: torso, head, legs, one arm held out and
// one bent to the hip (leaving a hole between arm and waist).
cv::Mat person_mask(int w, int h) {
  cv::Mat m(h, w, CV_8UC1, cv::Scalar(0));
  const double s = h / 120.0;
  auto P = [&](double x, double y) { return cv::Point(static_cast<int>(x * s), static_cast<int>(y * s)); };
  auto S = [&](double a, double b) { return cv::Size(static_cast<int>(a * s), static_cast<int>(b * s)); };
  const double cx = w / (2 * s);
  cv::ellipse(m, P(cx, 55), S(16, 26), 0, 0, 360, 255, -1);            // torso
  cv::circle(m, P(cx, 20), static_cast<int>(8 * s), 255, -1);          // head
  cv::rectangle(m, cv::Rect(P(cx - 12, 75), S(9, 40)), 255, -1);       // legs
  cv::rectangle(m, cv::Rect(P(cx + 3, 75), S(9, 40)), 255, -1);
  cv::rectangle(m, cv::Rect(P(cx + 12, 38), S(30, 6)), 255, -1);       // arm out
  cv::line(m, P(cx - 14, 36), P(cx - 30, 52), 255, static_cast<int>(5 * s));  // arm to hip
  cv::line(m, P(cx - 30, 52), P(cx - 14, 66), 255, static_cast<int>(5 * s));
  return m;
}

TEST(Silhouette, DiscGivesOneSimpleOuterContourOnTheCircle) {
  cv::Mat m(100, 100, CV_8UC1, cv::Scalar(0));
  cv::circle(m, cv::Point(50, 50), 30, 255, -1);
  GreyImage g = mask_from(m);
  SilhouetteExtractor ex(limits(100, 100));
  SilhouetteParams p;
  auto stats = ex.run(g.view(), p);
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->outer, 1);
  EXPECT_EQ(stats->inner, 0);
  const auto poly = ex.polygons();
  ASSERT_EQ(poly.contours.size(), 1u);
  expect_clean(poly);
  const int n = poly.contours[0].count;
  EXPECT_NEAR(n, 2 * 3.14159 * 30 / p.step_px, 4) << "points at about step_px spacing";
  for (int i = 0; i < n; ++i) {
    const auto q = poly.points[i];
    EXPECT_NEAR(std::hypot(q.x - 50, q.y - 50), 30, 1.5) << "point " << q.x << "," << q.y;
  }
}

TEST(Silhouette, RingHasAnInnerContour) {
  cv::Mat m(100, 100, CV_8UC1, cv::Scalar(0));
  cv::circle(m, cv::Point(50, 50), 35, 255, -1);
  cv::circle(m, cv::Point(50, 50), 15, 0, -1);
  GreyImage g = mask_from(m);
  SilhouetteExtractor ex(limits(100, 100));
  auto stats = ex.run(g.view(), SilhouetteParams{});
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->outer, 1);
  EXPECT_EQ(stats->inner, 1);
  const auto poly = ex.polygons();
  expect_clean(poly);
  for (const auto& r : poly.contours) {
    const double radius = r.outer ? 35 : 16;  // the hole's chain runs on the ring's pixels
    for (int i = 0; i < r.count; ++i) {
      const auto q = poly.points[r.begin + i];
      EXPECT_NEAR(std::hypot(q.x - 50, q.y - 50), radius, 1.6) << (r.outer ? "outer " : "inner ") << q.x << "," << q.y;
    }
  }
  EXPECT_FALSE(inside_even_odd(poly, 50, 50)) << "the hole is outside the region";
  EXPECT_TRUE(inside_even_odd(poly, 50, 25));
}

TEST(Silhouette, PersonWithArmOnHipHasTheGapAsAHole) {
  cv::Mat m = person_mask(160, 120);
  GreyImage g = mask_from(m);
  SilhouetteExtractor ex(limits(160, 120));
  auto stats = ex.run(g.view(), SilhouetteParams{});
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->outer, 1);
  EXPECT_EQ(stats->inner, 1) << "gap between the bent arm and the waist";
  expect_clean(ex.polygons());
}

TEST(Silhouette, NarrowGapsAndNecksStaySimple) {
  // Shapes whose smoothed, rounded contours come within a pixel of
  // themselves or of a hole: a U with a 1-px slot, two discs joined by a
  // 1-px neck, a ring with a 1-px wall, and random blob unions.
  std::vector<cv::Mat> masks;
  {
    cv::Mat m(80, 80, CV_8UC1, cv::Scalar(0));
    cv::rectangle(m, cv::Rect(10, 10, 60, 60), 255, -1);
    cv::rectangle(m, cv::Rect(40, 10, 1, 45), 0, -1);
    masks.push_back(m);
  }
  {
    cv::Mat m(80, 80, CV_8UC1, cv::Scalar(0));
    cv::circle(m, cv::Point(22, 40), 15, 255, -1);
    cv::circle(m, cv::Point(58, 40), 15, 255, -1);
    cv::line(m, cv::Point(30, 40), cv::Point(50, 40), 255, 1);
    masks.push_back(m);
  }
  {
    cv::Mat m(80, 80, CV_8UC1, cv::Scalar(0));
    cv::circle(m, cv::Point(40, 40), 30, 255, -1);
    cv::circle(m, cv::Point(41, 40), 29, 0, -1);
    masks.push_back(m);
  }
  cv::RNG rng(12345);
  for (int k = 0; k < 20; ++k) {
    cv::Mat m(80, 80, CV_8UC1, cv::Scalar(0));
    for (int e = 0; e < 6; ++e)
      cv::ellipse(m, cv::Point(rng.uniform(15, 65), rng.uniform(15, 65)),
                  cv::Size(rng.uniform(2, 18), rng.uniform(1, 6)), rng.uniform(0, 180), 0, 360,
                  e % 3 == 2 ? 0 : 255, -1);
    masks.push_back(m);
  }
  SilhouetteExtractor ex(limits(80, 80));
  int repaired = 0;
  for (std::size_t i = 0; i < masks.size(); ++i) {
    for (double step : {2.0, 4.0}) {
      GreyImage g = mask_from(masks[i]);
      SilhouetteParams p;
      p.step_px = step;
      auto stats = ex.run(g.view(), p);
      ASSERT_TRUE(stats) << stats.error().message;
      SCOPED_TRACE("mask " + std::to_string(i) + " step " + std::to_string(step));
      expect_clean(ex.polygons());
      repaired += stats->removed_vertices;
    }
  }
  EXPECT_GT(repaired, 0) << "these shapes are meant to need the simplicity repair";
}

TEST(Silhouette, DegenerateContoursAreDropped) {
  cv::Mat m(40, 40, CV_8UC1, cv::Scalar(0));
  m.at<std::uint8_t>(5, 5) = 255;                          // a single pixel
  cv::line(m, cv::Point(10, 20), cv::Point(14, 20), 255);  // a 1-px line: zero area
  cv::rectangle(m, cv::Rect(20, 20, 12, 12), 255, -1);
  GreyImage g = mask_from(m);
  SilhouetteExtractor ex(limits(40, 40));
  auto stats = ex.run(g.view(), SilhouetteParams{});
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->outer, 1) << "only the square survives";
  EXPECT_GE(stats->dropped_contours, 2);
  expect_clean(ex.polygons());
}

TEST(Silhouette, OverCapacityNamesTheConfigKey) {
  cv::Mat m(100, 100, CV_8UC1, cv::Scalar(0));
  cv::circle(m, cv::Point(50, 50), 40, 255, -1);
  GreyImage g = mask_from(m);
  Limits l = limits(100, 100);
  l.max_contour_points = 10;
  SilhouetteExtractor ex(l);
  auto r = ex.run(g.view(), SilhouetteParams{});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::LimitExceeded);
  EXPECT_NE(r.error().message.find("core.limits.max_contour_points"), std::string::npos) << r.error().message;
}

TEST(SampleFilter, KeepsOnlySamplesInsideAndAwayFromConstraints) {
  const int w = 160, h = 120;
  cv::Mat m = person_mask(w, h);
  GreyImage g = mask_from(m);
  DepthImage depth(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (g.at(x, y)) depth.at(x, y) = static_cast<std::uint16_t>(1500 + (x * 7 + y * 3) % 40);
  AdaptiveSampler sampler(limits(w, h));
  std::vector<PixelPoint> samples(20000);
  auto s = sampler.run(depth.view(), g.view(), SampleParams{}, samples);
  ASSERT_TRUE(s) << s.error().message;
  SilhouetteExtractor ex(limits(w, h));
  ASSERT_TRUE(ex.run(g.view(), SilhouetteParams{}));
  const auto poly = ex.polygons();
  // Add points that must go: polygon vertices, an edge midpoint on a
  // horizontal run, a point in the hole, a point outside.
  std::vector<PixelPoint> pts(samples.begin(), samples.begin() + s->samples);
  pts.push_back(poly.points[0]);
  pts.push_back(poly.points[3]);
  pts.push_back({0, 0});
  SampleFilter filter(limits(w, h));
  std::span<PixelPoint> span(pts);
  auto kept = filter.run(poly, span);
  ASSERT_TRUE(kept) << kept.error().message;
  EXPECT_GT(*kept, s->samples / 3);
  EXPECT_LT(*kept, s->samples) << "samples on the outline must go";
  for (int i = 0; i < *kept; ++i) {
    const PixelPoint q = pts[i];
    EXPECT_TRUE(inside_even_odd(poly, q.x, q.y)) << "kept sample outside " << q.x << "," << q.y;
    EXPECT_GE(distance_to_polygons(poly, q), 1.0) << "kept sample near a constraint " << q.x << "," << q.y;
  }
  // Everything that was inside and far enough is still there.
  int expected = 0;
  for (int i = 0; i < s->samples; ++i)
    expected += inside_even_odd(poly, samples[i].x, samples[i].y) && distance_to_polygons(poly, samples[i]) >= 1.0;
  EXPECT_EQ(*kept, expected);
}

// Warm runs: the second run on the same size allocates nothing in our code.
// OpenCV's own scratch is counted too and reported; where it allocates
// internally (morphology's filter engine, connected components' label
// table, findContours' chains) the count is printed and bounded.
TEST(ImageStages, WarmRunsAllocateNothingAndPrintTimesAt640x480) {
  const boothscan::test::OneOpenCvThread single_thread;  // a deterministic allocation count
  const int w = 640, h = 480;
  const Limits lim = limits(w, h);
  const Intrinsics k{525, 525, 319.5, 239.5, w, h};
  cv::Mat pm = person_mask(w, h);
  DepthImage raw(w, h), filtered(w, h);
  cv::RNG rng(3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      int d = pm.at<std::uint8_t>(y, x) ? 1500 + static_cast<int>(80 * std::cos((x - 320) / 60.0)) : 0;
      if (d && rng.uniform(0, 100) == 0) d = 0;  // dropped pixels
      raw.at(x, y) = static_cast<std::uint16_t>(d);
    }
  GreyImage mask(w, h);
  std::vector<PixelPoint> samples(static_cast<std::size_t>(lim.max_samples));

  DepthFilter filter(lim);
  Segmenter segmenter(lim);
  AdaptiveSampler sampler(lim);
  SilhouetteExtractor extractor(lim);
  SampleFilter sample_filter(lim);
  SegmentParams sp;
  sp.remove_floor = false;  // no floor in this image; the fit is timed in the next line
  double ms[6] = {};
  long news[6] = {};
  int n_samples = 0, n_kept = 0, n_contour = 0;
  for (int round = 0; round < 3; ++round) {
    using clock = std::chrono::steady_clock;
    auto t0 = clock::now();
    long a0 = boothscan::test::allocation_counts().total();
    ASSERT_TRUE(filter.run(raw.view(), filtered.view(), DepthFilterParams{}));
    auto t1 = clock::now();
    long a1 = boothscan::test::allocation_counts().total();
    ASSERT_TRUE(segmenter.run(filtered.view(), {}, k, mask.view(), sp));
    auto t2 = clock::now();
    long a2 = boothscan::test::allocation_counts().total();
    SegmentParams with_floor;
    ASSERT_TRUE(segmenter.run(filtered.view(), {}, k, mask.view(), with_floor));
    auto t3 = clock::now();
    long a3 = boothscan::test::allocation_counts().total();
    auto s = sampler.run(filtered.view(), mask.view(), SampleParams{}, samples);
    ASSERT_TRUE(s) << s.error().message;
    auto t4 = clock::now();
    long a4 = boothscan::test::allocation_counts().total();
    auto c = extractor.run(mask.view(), SilhouetteParams{});
    ASSERT_TRUE(c) << c.error().message;
    auto t5 = clock::now();
    long a5 = boothscan::test::allocation_counts().total();
    auto kept = sample_filter.run(extractor.polygons(), std::span(samples.data(), static_cast<std::size_t>(s->samples)));
    ASSERT_TRUE(kept);
    auto t6 = clock::now();
    long a6 = boothscan::test::allocation_counts().total();
    if (round == 0) continue;  // the first run may size OpenCV's internals
    const clock::time_point t[] = {t0, t1, t2, t3, t4, t5, t6};
    const long a[] = {a0, a1, a2, a3, a4, a5, a6};
    for (int i = 0; i < 6; ++i) {
      ms[i] += std::chrono::duration<double, std::milli>(t[i + 1] - t[i]).count() / 2;
      news[i] = std::max(news[i], a[i + 1] - a[i]);
    }
    n_samples = s->samples;
    n_kept = *kept;
    n_contour = c->points;
  }
  // What the OpenCV calls alone allocate, warm, on the same data: the stages
  // must allocate exactly that and nothing of their own.
  cv::Mat depth16(h, w, CV_16UC1, filtered.data()), med(h, w, CV_16UC1), valid = depth16 > 0,
      closed(h, w, CV_8UC1), kernel(15, 15, CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < 5; ++y)  // the filter's 5-px disc
    for (int x = 0; x < 5; ++x)
      kernel.at<std::uint8_t>(y, x) = (x - 2) * (x - 2) + (y - 2) * (y - 2) <= 6 ? 1 : 0;
  cv::Mat cand = (depth16 > 0) & (depth16 <= sp.far_mm), labels(h, w, CV_32S), st, cen;
  cv::Mat mk(h, w, CV_8UC1, mask.data());
  std::vector<std::vector<cv::Point>> chains;
  std::vector<cv::Vec4i> hier;
  long base[3] = {};
  for (int round = 0; round < 2; ++round) {
    const long b0 = boothscan::test::allocation_counts().total();
    cv::medianBlur(depth16, med, 5);
    cv::morphologyEx(valid, closed, cv::MORPH_CLOSE, kernel(cv::Rect(0, 0, 5, 5)), cv::Point(-1, -1), 1,
                     cv::BORDER_CONSTANT, cv::Scalar(0));
    const long b1 = boothscan::test::allocation_counts().total();
    cv::connectedComponentsWithStats(cand, labels, st, cen, 8, CV_32S);
    const long b2 = boothscan::test::allocation_counts().total();
    cv::findContours(mk, chains, hier, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE);
    const long b3 = boothscan::test::allocation_counts().total();
    base[0] = b1 - b0;
    base[1] = b2 - b1;
    base[2] = b3 - b2;
  }
  const char* names[] = {"filter", "segment", "segment+floor", "sample", "silhouette", "sample_filter"};
  const long opencv[] = {base[0], base[1], base[1], 0, base[2], 0};
  std::printf("image stages at %dx%d (person blob; %d samples, %d kept, %d contour points):\n", w, h, n_samples,
              n_kept, n_contour);
  for (int i = 0; i < 6; ++i)
    std::printf("  %-14s %8.2f ms  operator new in a warm run: %3ld (its OpenCV calls alone: %ld)\n", names[i],
                ms[i], news[i], opencv[i]);
  for (int i = 0; i < 6; ++i)
    EXPECT_EQ(news[i], opencv[i]) << names[i] << ": allocations beyond those of its OpenCV calls";
}

}  // namespace
}  // namespace boothscan::core
