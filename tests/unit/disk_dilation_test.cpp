#include "core/disk_dilation.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <string>

#include "tests/support/alloc_counter.h"

namespace boothscan::core {
namespace {

// Random blobs and specks, 0 or 255, inside a view of a larger buffer whose
// surroundings hold other blobs (what an earlier hole or capture left).
struct Scene {
  cv::Mat buffer, view;
};
Scene scene(int w, int h, std::uint32_t seed) {
  Scene s;
  s.buffer = cv::Mat(h + 40, w + 60, CV_8U, cv::Scalar(0));
  std::uint32_t state = seed;
  auto next = [&](int n) {
    state = state * 1664525u + 1013904223u;
    return static_cast<int>((state >> 8) % static_cast<std::uint32_t>(n));
  };
  for (int i = 0; i < 12; ++i)
    cv::circle(s.buffer, {next(w + 60), next(h + 40)}, 1 + next(12), cv::Scalar(255), cv::FILLED);
  for (int i = 0; i < 40; ++i) s.buffer.at<std::uint8_t>(next(h + 40), next(w + 60)) = 255;
  s.view = s.buffer(cv::Rect(30, 20, w, h));
  return s;
}

TEST(DiskDilation, EqualsIsolatedCvDilateForEllipseCrossAndRectElements) {
  DiskDilation dilation(200, 160);
  int cases = 0;
  for (std::uint32_t seed = 1; seed <= 20; ++seed) {
    const int w = 20 + static_cast<int>(seed * 37 % 180), h = 10 + static_cast<int>(seed * 53 % 150);
    const Scene s = scene(w, h, seed);
    for (int shape : {cv::MORPH_ELLIPSE, cv::MORPH_CROSS, cv::MORPH_RECT})
      for (int r : {0, 1, 3, 6, 24}) {
        const cv::Mat element = cv::getStructuringElement(shape, cv::Size(2 * r + 1, 2 * r + 1));
        cv::Mat want, got(h, w, CV_8U, cv::Scalar(7));
        cv::dilate(s.view, want, element, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT | cv::BORDER_ISOLATED);
        ASSERT_TRUE(dilation.run(s.view, got, element).has_value());
        EXPECT_EQ(cv::countNonZero(want != got), 0)
            << "seed " << seed << " " << w << "x" << h << " shape " << shape << " radius " << r;
        ++cases;
      }
  }
  EXPECT_EQ(cases, 300);
}

TEST(DiskDilation, IgnoresWhatTheBufferHoldsAroundTheView) {
  DiskDilation dilation(100, 100);
  cv::Mat buffer(100, 100, CV_8U, cv::Scalar(0));
  buffer.at<std::uint8_t>(50, 45) = 255;  // 5 px left of the view
  const cv::Mat element = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(21, 21));
  cv::Mat out(20, 20, CV_8U);
  ASSERT_TRUE(dilation.run(buffer(cv::Rect(50, 40, 20, 20)), out, element).has_value());
  EXPECT_EQ(cv::countNonZero(out), 0);
  // cv::dilate without BORDER_ISOLATED does read it: the reason for the class.
  cv::Mat cv_out;
  cv::dilate(buffer(cv::Rect(50, 40, 20, 20)), cv_out, element);
  EXPECT_GT(cv::countNonZero(cv_out), 0);
}

TEST(DiskDilation, RejectsBadArgumentsNamingThem) {
  DiskDilation dilation(64, 48);
  cv::Mat src(48, 64, CV_8U, cv::Scalar(0)), dst(48, 64, CV_8U);
  const cv::Mat even = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(4, 4));
  auto r = dilation.run(src, dst, even);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("odd"), std::string::npos) << r.error().message;
  cv::Mat ring(5, 5, CV_8U, cv::Scalar(255));
  ring.at<std::uint8_t>(2, 2) = 0;  // a row of two runs
  r = dilation.run(src, dst, ring);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("row 2"), std::string::npos) << r.error().message;
  cv::Mat big(49, 64, CV_8U, cv::Scalar(0)), big_dst(49, 64, CV_8U);
  r = dilation.run(big, big_dst, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3)));
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, Errc::LimitExceeded);
  cv::Mat small(10, 10, CV_8U);
  r = dilation.run(src, small, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3)));
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("size"), std::string::npos) << r.error().message;
}

TEST(DiskDilation, AllocatesNothingPerRun) {
  if (!test::kAllocationCounting) GTEST_SKIP() << "allocation counting is off under sanitizers";
  DiskDilation dilation(320, 240);
  const Scene s = scene(320, 200, 7);
  const cv::Mat element = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(49, 49));
  cv::Mat out(200, 320, CV_8U);
  ASSERT_TRUE(dilation.run(s.view, out, element).has_value());
  const test::AllocationScope scope;
  ASSERT_TRUE(dilation.run(s.view, out, element).has_value());
  EXPECT_EQ(scope.counts().total(), 0);
}

}  // namespace
}  // namespace boothscan::core
