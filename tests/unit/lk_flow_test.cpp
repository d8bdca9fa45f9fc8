#include "core/lk_flow.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <vector>

#include "tests/support/alloc_counter.h"

namespace boothscan::core {
namespace {

struct Grey {
  int w = 0, h = 0;
  std::vector<std::uint8_t> px;
  Grey(int width, int height, std::uint8_t v = 0) : w(width), h(height), px(static_cast<std::size_t>(width * height), v) {}
  std::uint8_t& at(int x, int y) { return px[static_cast<std::size_t>(y * w + x)]; }
  std::uint8_t at(int x, int y) const { return px[static_cast<std::size_t>(y * w + x)]; }
  GreyView view() const { return {px.data(), w, h, w}; }
  cv::Mat mat() const { return cv::Mat(h, w, CV_8U, const_cast<std::uint8_t*>(px.data())); }
};

// A smooth aperiodic texture: 900 Gaussian blobs (sigma 2.5..7 px, grey
// -70..70) at fixed pseudo-random places on grey 128 (a periodic texture
// aliases at coarse levels and both trackers then lock onto another period).
struct Blob {
  double x, y, inv2s2, amp;
};
// Blobs by 32-px cell of the places they reach (4 sigma at most 28 px).
constexpr int kCell = 32, kCellsX = 12, kCellsY = 10;
const std::vector<std::vector<Blob>>& blob_cells() {
  static const std::vector<std::vector<Blob>> cells = [] {
    std::vector<std::vector<Blob>> c(kCellsX * kCellsY);
    std::uint32_t seed = 12345;
    auto next = [&] {
      seed = seed * 1664525u + 1013904223u;
      return static_cast<double>(seed >> 8) / static_cast<double>(1u << 24);
    };
    for (int i = 0; i < 900; ++i) {
      const double x = -20 + 360 * next(), y = -20 + 280 * next(), s = 2.5 + 4.5 * next(), a = -70 + 140 * next();
      for (int cy = 0; cy < kCellsY; ++cy)
        for (int cx = 0; cx < kCellsX; ++cx)
          if (x > cx * kCell - 30 && x < (cx + 1) * kCell + 30 && y > cy * kCell - 30 && y < (cy + 1) * kCell + 30)
            c[static_cast<std::size_t>(cy * kCellsX + cx)].push_back({x, y, 1 / (2 * s * s), a});
    }
    return c;
  }();
  return cells;
}
double texture(double x, double y) {
  double v = 128;
  const int cx = std::clamp(static_cast<int>(std::floor(x / kCell)), 0, kCellsX - 1);
  const int cy = std::clamp(static_cast<int>(std::floor(y / kCell)), 0, kCellsY - 1);
  for (const Blob& b : blob_cells()[static_cast<std::size_t>(cy * kCellsX + cx)]) {
    const double dx = x - b.x, dy = y - b.y, r2 = (dx * dx + dy * dy) * b.inv2s2;
    if (r2 < 12) v += b.amp * std::exp(-r2);
  }
  return v;
}

std::uint8_t grey_level(double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); }

// next(p) = texture(inverse motion of p): a point q of `prev` is at motion(q) in `next`.
template <class Inverse>
Grey render(int w, int h, Inverse inverse) {
  Grey g(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double sx, sy;
      inverse(x, y, sx, sy);
      g.at(x, y) = grey_level(texture(sx, sy));
    }
  return g;
}

const LkLimits kLimits{320, 240, 4, 4};
const cv::Rect kWhole(0, 0, 320, 240);

struct Tracked {
  std::vector<cv::Point2f> ours, cv;
  std::vector<std::uint8_t> status, cv_status;
};

Tracked track_both(const Grey& a, const Grey& b, const std::vector<cv::Point2f>& pts) {
  LkPyramid pa(kLimits), pb(kLimits);
  const cv::Rect whole(0, 0, a.w, a.h);
  EXPECT_TRUE(pa.build(a.view(), {&whole, 1}, 3, 21).has_value());
  EXPECT_TRUE(pb.build(b.view(), {&whole, 1}, 3, 21).has_value());
  Tracked t;
  t.ours.resize(pts.size());
  t.status.resize(pts.size());
  std::vector<float> err(pts.size());
  lk_track(pa, pb, pts, t.ours, t.status, err, LkParams{});
  std::vector<float> cv_err;
  cv::calcOpticalFlowPyrLK(a.mat(), b.mat(), pts, t.cv, t.cv_status, cv_err, cv::Size(21, 21), 3,
                           cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03));
  return t;
}

std::vector<cv::Point2f> grid(int w, int h, int margin, int step) {
  std::vector<cv::Point2f> p;
  for (int y = margin; y < h - margin; y += step)
    for (int x = margin; x < w - margin; x += step) p.emplace_back(static_cast<float>(x) + 0.25f, static_cast<float>(y) + 0.6f);
  return p;
}

// Every point tracked within 0.05 px of the truth, and the mean error no
// worse than OpenCV's on the same images (within a hundredth of a pixel).
template <class Motion>
void expect_accurate(const Tracked& t, const std::vector<cv::Point2f>& pts, Motion motion, const char* what) {
  double ours_sum = 0, cv_sum = 0, ours_max = 0;
  int cv_n = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    double tx, ty;
    motion(pts[i].x, pts[i].y, tx, ty);
    EXPECT_EQ(t.status[i], 1) << what << ": point " << i << " at (" << pts[i].x << ", " << pts[i].y << ") lost (OpenCV: "
                              << int{t.cv_status[i]} << ")";
    if (!t.status[i]) continue;
    const double e = std::hypot(t.ours[i].x - tx, t.ours[i].y - ty);
    EXPECT_LT(e, 0.05) << what << ": point " << i << " expected (" << tx << ", " << ty << ") got (" << t.ours[i].x
                       << ", " << t.ours[i].y << "), OpenCV (" << t.cv[i].x << ", " << t.cv[i].y << ")";
    ours_sum += e, ours_max = std::max(ours_max, e);
    if (t.cv_status[i]) cv_sum += std::hypot(t.cv[i].x - tx, t.cv[i].y - ty), ++cv_n;
  }
  ASSERT_GT(cv_n, 0);
  const double ours_mean = ours_sum / static_cast<double>(pts.size()), cv_mean = cv_sum / cv_n;
  EXPECT_LE(ours_mean, cv_mean + 0.01) << what << ": mean error " << ours_mean << " px, OpenCV's " << cv_mean;
  std::printf("%s: mean error %.4f px (max %.4f), OpenCV %.4f px\n", what, ours_mean, ours_max, cv_mean);
}

// The 320x240 scene shifted by (tx, ty), tracked from a grid of points
// (`margin`, `step`: see grid()).
void expect_tracks_shift(double tx, double ty, int margin, int step, const char* what) {
  const Grey a = render(320, 240, [](int x, int y, double& sx, double& sy) { sx = x, sy = y; });
  const Grey b = render(320, 240, [&](int x, int y, double& sx, double& sy) { sx = x - tx, sy = y - ty; });
  const auto pts = grid(320, 240, margin, step);
  const Tracked t = track_both(a, b, pts);
  expect_accurate(t, pts, [&](double x, double y, double& ox, double& oy) { ox = x + tx, oy = y + ty; }, what);
}

TEST(LkFlow, TracksASubPixelShiftWithinFiveHundredthsOfAPixel) { expect_tracks_shift(3.37, -1.81, 24, 23, "shift"); }

TEST(LkFlow, TracksALargeShiftThroughThePyramid) { expect_tracks_shift(-17.6, 12.2, 40, 31, "large shift"); }

TEST(LkFlow, TracksASmallRotation) {
  const double ang = 0.005, c = std::cos(ang), s = std::sin(ang), cx = 160, cy = 120;
  const Grey a = render(320, 240, [](int x, int y, double& sx, double& sy) { sx = x, sy = y; });
  const Grey b = render(320, 240, [&](int x, int y, double& sx, double& sy) {
    sx = c * (x - cx) + s * (y - cy) + cx, sy = -s * (x - cx) + c * (y - cy) + cy;
  });
  const auto pts = grid(320, 240, 40, 29);
  const Tracked t = track_both(a, b, pts);
  expect_accurate(t, pts, [&](double x, double y, double& ox, double& oy) {
    ox = c * (x - cx) - s * (y - cy) + cx, oy = s * (x - cx) + c * (y - cy) + cy;
  }, "rotation");
}

TEST(LkFlow, LosesPointsThatLeaveTheImageOrLieOnFlatGrey) {
  // Texture on the right half only; the left half is flat grey.
  const double tx = 25;
  auto scene = [](double x, double y) { return x < 140 ? 100.0 : texture(x, y); };
  Grey a(320, 240), b(320, 240);
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x) a.at(x, y) = grey_level(scene(x, y)), b.at(x, y) = grey_level(scene(x - tx, y));
  LkPyramid pa(kLimits), pb(kLimits);
  ASSERT_TRUE(pa.build(a.view(), {&kWhole, 1}, 3, 21).has_value());
  ASSERT_TRUE(pb.build(b.view(), {&kWhole, 1}, 3, 21).has_value());
  const std::vector<cv::Point2f> pts{{40.5f, 120.f}, {310.f, 100.f}, {-30.f, 50.f}, {230.f, 120.f}};
  std::vector<cv::Point2f> out(pts.size());
  std::vector<std::uint8_t> status(pts.size());
  std::vector<float> err(pts.size());
  lk_track(pa, pb, pts, out, status, err, LkParams{});
  EXPECT_EQ(status[0], 0) << "a point on flat grey was tracked to (" << out[0].x << ", " << out[0].y << ")";
  EXPECT_EQ(status[1], 0) << "a point moving to x = 335 was tracked to (" << out[1].x << ", " << out[1].y << ")";
  EXPECT_EQ(status[2], 0) << "a point outside the image was tracked";
  EXPECT_EQ(status[3], 1) << "the textured point was lost";
  EXPECT_NEAR(out[3].x, 230 + tx, 0.05);
  EXPECT_NEAR(out[3].y, 120, 0.05);
  EXPECT_LT(err[3], 2.f) << "mean abs difference of a well tracked window";
}

// Reference pyramid level by the definition: 5x5 binomial / 256 at even
// pixels, the image edge replicated, rounded to nearest.
Grey reference_down(const Grey& g) {
  Grey o((g.w + 1) / 2, (g.h + 1) / 2);
  const double k[5] = {1, 4, 6, 4, 1};
  for (int y = 0; y < o.h; ++y)
    for (int x = 0; x < o.w; ++x) {
      double s = 0;
      for (int j = -2; j <= 2; ++j)
        for (int i = -2; i <= 2; ++i)
          s += k[i + 2] * k[j + 2] * g.at(std::clamp(2 * x + i, 0, g.w - 1), std::clamp(2 * y + j, 0, g.h - 1));
      o.at(x, y) = static_cast<std::uint8_t>(std::floor(s / 256.0 + 0.5));
    }
  return o;
}

TEST(LkFlow, PyramidInsideARoiEqualsTheDefinitionAndTheWholeImageBuild) {
  const Grey a = render(319, 237, [](int x, int y, double& sx, double& sy) { sx = 1.3 * x, sy = 0.9 * y; });
  LkPyramid whole(kLimits), part(kLimits);
  const cv::Rect all(0, 0, 319, 237), roi(250, 10, 60, 40);
  // The roi pyramid reads grey only inside grey_area(): poison the rest.
  Grey poisoned(319, 237, 7);
  cv::Rect area;
  ASSERT_EQ(LkPyramid::grey_area(319, 237, {&roi, 1}, 3, 21, {&area, 1}), 1);
  for (int y = area.y; y < area.y + area.height; ++y)
    for (int x = area.x; x < area.x + area.width; ++x) poisoned.at(x, y) = a.at(x, y);
  ASSERT_TRUE(whole.build(a.view(), {&all, 1}, 3, 21).has_value());
  ASSERT_TRUE(part.build(poisoned.view(), {&roi, 1}, 3, 21).has_value());
  Grey ref = a;
  for (int l = 1; l <= 3; ++l) {
    ref = reference_down(ref);
    ASSERT_EQ(whole.width(l), ref.w);
    ASSERT_EQ(whole.height(l), ref.h);
    int mismatches = 0, covered = 0;
    for (int y = 0; y < ref.h; ++y)
      for (int x = 0; x < ref.w; ++x) {
        mismatches += whole.at(l, x, y) != ref.at(x, y);
        if (part.covers(l, x, y, x, y, true)) {
          ++covered;
          mismatches += part.at(l, x, y) != ref.at(x, y);
          // Scharr by its definition on the reference level.
          auto r = [&](int u, int v) { return static_cast<int>(ref.at(std::clamp(u, 0, ref.w - 1), std::clamp(v, 0, ref.h - 1))); };
          const int gx = 3 * (r(x + 1, y - 1) - r(x - 1, y - 1) + r(x + 1, y + 1) - r(x - 1, y + 1)) + 10 * (r(x + 1, y) - r(x - 1, y));
          const int gy = 3 * (r(x - 1, y + 1) - r(x - 1, y - 1) + r(x + 1, y + 1) - r(x + 1, y - 1)) + 10 * (r(x, y + 1) - r(x, y - 1));
          mismatches += part.dx(l, x, y) != gx || part.dy(l, x, y) != gy;
        }
      }
    EXPECT_EQ(mismatches, 0) << "level " << l;
    EXPECT_GT(covered, 0) << "level " << l << ": the roi covers nothing";
    EXPECT_LT(covered, ref.w * ref.h) << "level " << l << ": the roi pyramid was built over the whole level";
  }
}

TEST(LkFlow, RoiTrackingEqualsWholeImageTrackingBitForBit) {
  const double tx = 2.3, ty = 1.1;
  const Grey a = render(320, 240, [](int x, int y, double& sx, double& sy) { sx = x, sy = y; });
  const Grey b = render(320, 240, [&](int x, int y, double& sx, double& sy) { sx = x - tx, sy = y - ty; });
  const std::vector<cv::Point2f> pts{{100.3f, 90.7f}, {120.f, 110.f}, {250.5f, 200.2f}};
  const cv::Rect rois[2] = {cv::Rect(90, 80, 40, 40), cv::Rect(240, 190, 20, 20)};
  LkPyramid wa(kLimits), wb(kLimits), ra(kLimits), rb(kLimits);
  ASSERT_TRUE(wa.build(a.view(), {&kWhole, 1}, 3, 21).has_value());
  ASSERT_TRUE(wb.build(b.view(), {&kWhole, 1}, 3, 21).has_value());
  ASSERT_TRUE(ra.build(a.view(), rois, 3, 21).has_value());
  ASSERT_TRUE(rb.build(b.view(), rois, 3, 21).has_value());
  std::vector<cv::Point2f> o1(3), o2(3);
  std::vector<std::uint8_t> s1(3), s2(3);
  std::vector<float> e1(3), e2(3);
  lk_track(wa, wb, pts, o1, s1, e1, LkParams{});
  lk_track(ra, rb, pts, o2, s2, e2, LkParams{});
  for (std::size_t i = 0; i < pts.size(); ++i) {
    EXPECT_EQ(s1[i], 1);
    EXPECT_EQ(s2[i], 1);
    EXPECT_EQ(o1[i].x, o2[i].x) << "point " << i;
    EXPECT_EQ(o1[i].y, o2[i].y) << "point " << i;
    EXPECT_EQ(e1[i], e2[i]) << "point " << i;
  }
}

TEST(LkFlow, ARoiBuiltOnLevelZeroOnlyTracksFromALevelZeroGuessAsTheFullPyramidDoes) {
  const double tx = 1.7, ty = -0.9;
  const Grey a = render(320, 240, [](int x, int y, double& sx, double& sy) { sx = x, sy = y; });
  const Grey b = render(320, 240, [&](int x, int y, double& sx, double& sy) { sx = x - tx, sy = y - ty; });
  const std::vector<cv::Point2f> pts{{100.3f, 90.7f}, {120.f, 110.f}, {112.5f, 84.2f}};
  const std::vector<cv::Point2f> near{{101.5f, 90.1f}, {121.9f, 109.3f}, {114.0f, 83.0f}};
  const cv::Rect roi(90, 80, 40, 40);
  const int level0_only = 0;
  LkPyramid pa(kLimits), full(kLimits), fine(kLimits);
  ASSERT_TRUE(pa.build(a.view(), {&kWhole, 1}, 3, 21).has_value());
  ASSERT_TRUE(full.build(b.view(), {&roi, 1}, 3, 21).has_value());
  ASSERT_TRUE(fine.build(b.view(), {&roi, 1}, 3, 21, {&level0_only, 1}).has_value());
  // Level 0 as the full build, and no coarser level at all.
  EXPECT_TRUE(fine.covers(0, 100, 90, 120, 110, true));
  for (int l = 1; l <= 3; ++l) {
    EXPECT_TRUE(full.covers(l, 110 >> l, 100 >> l, 110 >> l, 100 >> l, false)) << "level " << l;
    EXPECT_FALSE(fine.covers(l, 110 >> l, 100 >> l, 110 >> l, 100 >> l, false)) << "level " << l;
  }
  for (int y = 80; y < 120; ++y)
    for (int x = 90; x < 130; ++x) ASSERT_EQ(fine.dx(0, x, y), full.dx(0, x, y)) << x << ", " << y;
  // Its grey area is smaller: the coarse levels' downsampling needs none.
  cv::Rect area_full, area_fine;
  ASSERT_EQ(LkPyramid::grey_area(320, 240, {&roi, 1}, 3, 21, {&area_full, 1}), 1);
  ASSERT_EQ(LkPyramid::grey_area(320, 240, {&roi, 1}, 3, 21, {&area_fine, 1}, {&level0_only, 1}), 1);
  EXPECT_LT(area_fine.area(), area_full.area() / 2);
  std::vector<cv::Point2f> o1(3), o2(3), o3(3);
  std::vector<std::uint8_t> s1(3), s2(3), s3(3);
  std::vector<float> e1(3), e2(3), e3(3);
  lk_track(pa, full, pts, o1, s1, e1, LkParams{}, LkGuess{near, 0});
  lk_track(pa, fine, pts, o2, s2, e2, LkParams{}, LkGuess{near, 0});
  for (std::size_t i = 0; i < pts.size(); ++i) {
    EXPECT_EQ(s1[i], 1);
    EXPECT_EQ(s2[i], 1);
    EXPECT_EQ(std::memcmp(&o1[i], &o2[i], sizeof(cv::Point2f)), 0) << "point " << i;
    EXPECT_EQ(e1[i], e2[i]) << "point " << i;
    EXPECT_LT(std::hypot(o2[i].x - (pts[i].x + tx), o2[i].y - (pts[i].y + ty)), 0.05) << "point " << i;
  }
  // Searched over every level, the coarse windows are outside what was built
  // and are skipped (not read from pixels never made): the estimate is
  // carried down, so the answer is level 0's from the point itself.
  std::vector<cv::Point2f> o4(3);
  std::vector<std::uint8_t> s4(3);
  std::vector<float> e4(3);
  lk_track(pa, fine, pts, o3, s3, e3, LkParams{});
  lk_track(pa, full, pts, o4, s4, e4, LkParams{}, LkGuess{pts, 0});
  for (std::size_t i = 0; i < pts.size(); ++i) {
    EXPECT_EQ(s3[i], 1) << "point " << i;
    EXPECT_EQ(std::memcmp(&o3[i], &o4[i], sizeof(cv::Point2f)), 0) << "point " << i;
  }
}

TEST(LkFlow, TemplatesTrackAsLkTrackDoesBitForBitKeptOrNot) {
  const Grey a = render(320, 240, [](int x, int y, double& sx, double& sy) { sx = x, sy = y; });
  LkPyramid pa(kLimits), pb(kLimits);
  ASSERT_TRUE(pa.build(a.view(), {&kWhole, 1}, 3, 21).has_value());
  // Points inside, near the edge, off the image, and not finite.
  std::vector<cv::Point2f> pts;
  for (int i = 0; i < 24; ++i) pts.emplace_back(15.f + 12.3f * static_cast<float>(i), 20.f + 8.7f * static_cast<float>(i));
  pts.emplace_back(1.5f, 2.5f);
  pts.emplace_back(-30.f, 50.f);
  pts.emplace_back(std::nanf(""), 10.f);
  const std::size_t n = pts.size();
  const LkParams params;
  // Room for the windows of 10 points at 21 px and 4 levels: the rest are
  // prepared per call.
  LkTemplates kept(n, 10 * 3 * 21 * 22 * 4);
  kept.prepare(pa, pts, params);
  EXPECT_EQ(kept.size(), n);
  EXPECT_EQ(kept.cached(), 10u);
  int tracked = 0;
  for (double t : {0.0, 1.3, 4.7}) {
    const Grey b = render(320, 240, [&](int x, int y, double& sx, double& sy) { sx = x - t, sy = y + 0.6 * t; });
    ASSERT_TRUE(pb.build(b.view(), {&kWhole, 1}, 3, 21).has_value());
    std::vector<cv::Point2f> o1(n), o2(n);
    std::vector<std::uint8_t> s1(n), s2(n);
    std::vector<float> e1(n), e2(n);
    lk_track(pa, pb, pts, o1, s1, e1, params);
    // In two calls, from an offset, as sway compensation tracks one hole's points.
    lk_track(kept, 0, pb, {o2.data(), 13}, {s2.data(), 13}, {e2.data(), 13});
    lk_track(kept, 13, pb, {o2.data() + 13, n - 13}, {s2.data() + 13, n - 13}, {e2.data() + 13, n - 13});
    for (std::size_t i = 0; i < n; ++i) {
      EXPECT_EQ(s1[i], s2[i]) << "shift " << t << " point " << i;
      EXPECT_EQ(std::memcmp(&o1[i], &o2[i], sizeof(cv::Point2f)), 0) << "shift " << t << " point " << i;
      EXPECT_EQ(std::memcmp(&e1[i], &e2[i], sizeof(float)), 0) << "shift " << t << " point " << i;
      tracked += s1[i];
    }
  }
  EXPECT_GT(tracked, 3 * 20) << "most points must track for the comparison to mean something";
}

// Sway compensation searches each border feature from where the next later
// frame showed it, on level 0 only: near the answer that finds what the full
// pyramid finds from the point itself, and the guess is what does it (level 0
// from the point itself cannot reach a shift of 30 px). The occluding part's
// features take guesses through the plain lk_track the same way.
TEST(LkFlow, TemplatesFromANearGuessFindALargeShiftOnLevelZeroAsThePyramidDoes) {
  constexpr double tx = -24.2, ty = 17.1;
  const Grey a = render(320, 240, [](int x, int y, double& sx, double& sy) { sx = x, sy = y; });
  const Grey b = render(320, 240, [&](int x, int y, double& sx, double& sy) { sx = x - tx, sy = y - ty; });
  LkPyramid pa(kLimits), pb(kLimits);
  ASSERT_TRUE(pa.build(a.view(), {&kWhole, 1}, 3, 21).has_value());
  ASSERT_TRUE(pb.build(b.view(), {&kWhole, 1}, 3, 21).has_value());
  const auto pts = grid(320, 240, 56, 23);
  const std::size_t n = pts.size();
  const LkParams params;
  LkTemplates kept(n, n * 3 * 21 * 22 * 4);
  kept.prepare(pa, pts, params);
  // The guesses: the truth off by up to 1.5 px, as a frame-to-frame sway leaves it.
  std::vector<cv::Point2f> near(n), self(pts);
  for (std::size_t i = 0; i < n; ++i)
    near[i] = cv::Point2f(static_cast<float>(pts[i].x + tx + 1.5 * std::cos(0.7 * static_cast<double>(i))),
                          static_cast<float>(pts[i].y + ty + 1.5 * std::sin(0.7 * static_cast<double>(i))));
  std::vector<cv::Point2f> full(n), guessed(n), unguided(n);
  std::vector<std::uint8_t> sf(n), sg(n), su(n);
  std::vector<float> ef(n), eg(n), eu(n);
  lk_track(kept, 0, pb, full, sf, ef);
  lk_track(kept, 0, pb, guessed, sg, eg, LkGuess{near, 0});
  lk_track(kept, 0, pb, unguided, su, eu, LkGuess{self, 0});
  // The same guesses without templates: the same answers bit for bit.
  std::vector<cv::Point2f> plain(n);
  std::vector<std::uint8_t> sp(n);
  std::vector<float> ep(n);
  lk_track(pa, pb, pts, plain, sp, ep, params, LkGuess{near, 0});
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_EQ(sp[i], sg[i]) << "point " << i;
    EXPECT_EQ(std::memcmp(&plain[i], &guessed[i], sizeof(cv::Point2f)), 0) << "point " << i;
  }
  int reached_full = 0, reached_unguided = 0;
  auto reached = [&](const std::vector<cv::Point2f>& out, const std::vector<std::uint8_t>& st, std::size_t i,
                     double tol) {
    return st[i] && std::hypot(out[i].x - (pts[i].x + tx), out[i].y - (pts[i].y + ty)) < tol;
  };
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_TRUE(reached(guessed, sg, i, 0.05)) << "point " << i << " from the guess (" << near[i].x << ", "
                                               << near[i].y << ") ended at (" << guessed[i].x << ", " << guessed[i].y
                                               << "), status " << int{sg[i]};
    // Where the full pyramid finds it too, the same answer.
    if (reached(full, sf, i, 0.05)) {
      ++reached_full;
      EXPECT_LT(std::hypot(guessed[i].x - full[i].x, guessed[i].y - full[i].y), 0.02) << "point " << i;
    }
    reached_unguided += reached(unguided, su, i, 0.5);
  }
  EXPECT_GT(reached_full, static_cast<int>(n) / 2) << "the full pyramid must find most for the comparison";
  EXPECT_LT(reached_unguided, static_cast<int>(n) / 4) << "level 0 alone from the point itself reaches the shift: "
                                                          "the test does not show the guess doing the work";
}

// A plain sleeve in front of a patterned shirt: a bar 8 px high (depth 1.5
// m), of less contrast than the textured background (2.0 m) that stays put
// while the bar moves by (4, 2). The 21-px window is mostly background, so
// plain LK stays with the background; counting only the pixels at the
// point's own depth follows the bar (the tracker's part features, LkSupport).
TEST(LkFlow, ASupportAtThePointsDepthFollowsAThinBarOverAStaticBackground) {
  constexpr int kBarY0 = 116, kBarY1 = 124;  // rows [y0, y1) in the previous image
  constexpr double tx = 4, ty = 2;
  // Along the bar an aperiodic wave (its local period 8-20 px), across it a weaker one.
  auto bar = [](double x, double y) { return 128 + 18 * std::sin(x / 2.1 + 1.3 * std::sin(x / 6.3)) + 8 * std::sin(0.9 * y + x / 4.7); };
  Grey a(320, 240), b(320, 240);
  std::vector<std::uint16_t> depth(320 * 240, 2000);
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x) {
      const bool on_a = y >= kBarY0 && y < kBarY1, on_b = y - ty >= kBarY0 && y - ty < kBarY1;
      a.at(x, y) = grey_level(on_a ? bar(x, y) : texture(x, y));
      b.at(x, y) = grey_level(on_b ? bar(x - tx, y - ty) : texture(x, y));
      if (on_a) depth[static_cast<std::size_t>(y * 320 + x)] = 1500;
    }
  LkPyramid pa(kLimits), pb(kLimits);
  ASSERT_TRUE(pa.build(a.view(), {&kWhole, 1}, 3, 21).has_value());
  ASSERT_TRUE(pb.build(b.view(), {&kWhole, 1}, 3, 21).has_value());
  std::vector<cv::Point2f> pts;
  for (int x = 50; x <= 250; x += 20) pts.emplace_back(static_cast<float>(x), 0.5f * (kBarY0 + kBarY1 - 1));
  const std::size_t n = pts.size();
  const std::vector<float> ref(n, 1500.f);
  const DepthView dv{depth.data(), 320, 240, 320 * 2};
  std::vector<cv::Point2f> plain(n), held(n);
  std::vector<std::uint8_t> sp(n), sh(n);
  std::vector<float> ep(n), eh(n);
  lk_track(pa, pb, pts, plain, sp, ep, LkParams{});
  lk_track(pa, pb, pts, held, sh, eh, LkParams{}, LkGuess{}, LkSupport{dv, ref, 50.f});
  int followed = 0, plain_followed = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double e = std::hypot(held[i].x - (pts[i].x + tx), held[i].y - (pts[i].y + ty));
    EXPECT_TRUE(sh[i] && e < 0.3) << "point " << i << " at (" << pts[i].x << ", " << pts[i].y << "): status "
                                  << int{sh[i]} << ", ended at (" << held[i].x << ", " << held[i].y << ")";
    followed += sh[i] && e < 0.3;
    plain_followed += sp[i] && std::hypot(plain[i].x - (pts[i].x + tx), plain[i].y - (pts[i].y + ty)) < 1.0;
  }
  std::printf("thin bar: %d of %zu points follow it with the support, %d without\n", followed, n, plain_followed);
  EXPECT_EQ(followed, static_cast<int>(n));
  EXPECT_LT(plain_followed, static_cast<int>(n) / 3)
      << "plain LK follows the bar too: the scene does not show what the support does";
  // Points without a reference depth: plain LK bit for bit.
  std::vector<cv::Point2f> none(n);
  std::vector<std::uint8_t> sn(n);
  std::vector<float> en(n);
  const std::vector<float> no_ref(n, std::nanf(""));
  lk_track(pa, pb, pts, none, sn, en, LkParams{}, LkGuess{}, LkSupport{dv, no_ref, 50.f});
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_EQ(sn[i], sp[i]) << "point " << i;
    EXPECT_EQ(std::memcmp(&none[i], &plain[i], sizeof(cv::Point2f)), 0) << "point " << i;
  }
}

// A checkerboard of 8-px squares over the whole image, grey 140 +- contrast / 2
// (200 left of x = 80, `contrast_right` right of it); its inner corners sit
// between pixels at (8i - 0.5, 8j - 0.5), i = 1..19, j = 1..14.
Grey checkerboard(int contrast_right = 200) {
  Grey g(160, 120, 140);
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) {
      const bool odd = (x / 8 + y / 8) % 2;
      const int c = x < 80 ? 200 : contrast_right;
      g.at(x, y) = static_cast<std::uint8_t>(odd ? 140 - c / 2 : 140 + c / 2);
    }
  return g;
}
constexpr int kInnerCorners = 19 * 14;

bool near_inner_corner(const cv::Point2f& p, double tol) {
  const double i = std::round((p.x + 0.5) / 8), j = std::round((p.y + 0.5) / 8);
  return i >= 1 && i <= 19 && j >= 1 && j <= 14 && std::hypot(p.x - (8 * i - 0.5), p.y - (8 * j - 0.5)) <= tol;
}

TEST(CornerSelect, FindsEveryInnerCornerOfACheckerboardAsOpenCvDoes) {
  const Grey g = checkerboard();
  CornerSelector sel(kLimits);
  std::vector<cv::Point2f> out(300);
  const int n = sel.select(g.view(), cv::Rect(0, 0, 160, 120), GreyView{}, 300, 0.01, 4, out);
  EXPECT_EQ(n, kInnerCorners) << "inner corners of a 20 x 15 board";
  for (int i = 0; i < n; ++i)
    EXPECT_TRUE(near_inner_corner(out[static_cast<std::size_t>(i)], 1.0))
        << "corner " << i << " at (" << out[static_cast<std::size_t>(i)].x << ", " << out[static_cast<std::size_t>(i)].y << ")";
  std::vector<cv::Point2f> cvc;
  cv::goodFeaturesToTrack(g.mat(), cvc, 300, 0.01, 4);
  EXPECT_EQ(static_cast<int>(cvc.size()), n) << "OpenCV's count";
  for (const cv::Point2f& p : cvc) {
    double best = 1e9;
    for (int i = 0; i < n; ++i) best = std::min(best, cv::norm(p - out[static_cast<std::size_t>(i)]));
    EXPECT_LE(best, 1.5) << "OpenCV's corner (" << p.x << ", " << p.y << ") has none of ours near";
  }
}

TEST(CornerSelect, QualityDropsCornersWeakerThanTheFractionOfTheBest) {
  const Grey g = checkerboard(20);  // right half: a tenth of the contrast, a hundredth of the score
  CornerSelector sel(kLimits);
  std::vector<cv::Point2f> out(300);
  const int strict = sel.select(g.view(), cv::Rect(0, 0, 160, 120), GreyView{}, 300, 0.05, 4, out);
  for (int i = 0; i < strict; ++i) EXPECT_LT(out[static_cast<std::size_t>(i)].x, 80.f) << "a weak corner passed quality 0.05";
  EXPECT_GE(strict, 9 * 14) << "strong corners left of x = 80";
  const int loose = sel.select(g.view(), cv::Rect(0, 0, 160, 120), GreyView{}, 300, 0.001, 4, out);
  int right = 0;
  for (int i = 0; i < loose; ++i) right += out[static_cast<std::size_t>(i)].x > 80.f;
  EXPECT_GE(right, 8 * 14) << "weak corners at quality 0.001";
}

TEST(CornerSelect, KeepsMinDistanceMaskAndMaxCount) {
  const Grey g = checkerboard();
  CornerSelector sel(kLimits);
  std::vector<cv::Point2f> out(300);
  const int n = sel.select(g.view(), cv::Rect(0, 0, 160, 120), GreyView{}, 300, 0.01, 12, out);
  ASSERT_GT(n, 20);
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      EXPECT_GE(cv::norm(out[static_cast<std::size_t>(i)] - out[static_cast<std::size_t>(j)]), 12.0) << i << ", " << j;
  // Mask (roi-sized): only the lower right quarter of the roi.
  const cv::Rect roi(10, 10, 140, 100);
  Grey mask(roi.width, roi.height, 0);
  for (int y = 50; y < 100; ++y)
    for (int x = 70; x < 140; ++x) mask.at(x, y) = 255;
  const int m = sel.select(g.view(), roi, mask.view(), 300, 0.01, 4, out);
  EXPECT_GT(m, 10);
  for (int i = 0; i < m; ++i) {
    const cv::Point2f p = out[static_cast<std::size_t>(i)];
    EXPECT_TRUE(p.x >= 80 && p.y >= 60) << "corner (" << p.x << ", " << p.y << ") outside the mask";
    EXPECT_TRUE(near_inner_corner(p, 1.0));
  }
  EXPECT_EQ(sel.select(g.view(), cv::Rect(0, 0, 160, 120), GreyView{}, 5, 0.01, 4, out), 5);
}

TEST(LkFlow, SecondBuildTrackAndSelectAllocateNothing) {
  if (!test::kAllocationCounting) GTEST_SKIP() << "allocation counting is off under sanitizers";
  const Grey a = render(320, 240, [](int x, int y, double& sx, double& sy) { sx = x, sy = y; });
  const Grey b = render(320, 240, [](int x, int y, double& sx, double& sy) { sx = x - 1.5, sy = y; });
  LkPyramid pa(kLimits), pb(kLimits);
  CornerSelector sel(kLimits);
  std::vector<cv::Point2f> corners(64), out(64);
  std::vector<std::uint8_t> status(64);
  std::vector<float> err(64);
  const cv::Rect rois[2] = {cv::Rect(40, 40, 100, 80), cv::Rect(200, 100, 60, 60)};
  test::AllocationCounts counts;
  for (int pass = 0; pass < 2; ++pass) {
    test::AllocationScope scope;
    ASSERT_TRUE(pa.build(a.view(), rois, 3, 21).has_value());
    ASSERT_TRUE(pb.build(b.view(), rois, 3, 21).has_value());
    const int n = sel.select(a.view(), rois[0], GreyView{}, 64, 0.01, 4, corners);
    lk_track(pa, pb, std::span<const cv::Point2f>(corners.data(), static_cast<std::size_t>(n)), out, status, err, LkParams{});
    counts = scope.counts();
  }
  EXPECT_EQ(counts.total(), 0) << "allocations on the second call: " << counts.ours << " ours, " << counts.libraries
                               << " in libraries";
}

}  // namespace
}  // namespace boothscan::core
