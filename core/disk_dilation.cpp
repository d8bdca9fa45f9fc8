// core/disk_dilation.cpp — see disk_dilation.h.
#include "core/disk_dilation.h"

#include <algorithm>
#include <string>

// As in lk_flow.cpp: GCC's -O2 cost model declines loops of a runtime trip
// count; the comparison loop below is integer only.
#if defined(__GNUC__) && !defined(__clang__)
#define BOOTHSCAN_DILATE_VECTORISE [[gnu::optimize("vect-cost-model=dynamic")]]
#else
#define BOOTHSCAN_DILATE_VECTORISE
#endif

namespace boothscan::core {
namespace {

constexpr std::uint16_t kFar = 0xFFFF;  // no set pixel in the row (distances saturate here)

// out[x] = 255 where d[x] <= half (or-ed into what out holds).
BOOTHSCAN_DILATE_VECTORISE void mark_within(const std::uint16_t* d, int w, int half, std::uint8_t* out) noexcept {
  const std::uint16_t h = static_cast<std::uint16_t>(half);
  for (int x = 0; x < w; ++x) out[x] = static_cast<std::uint8_t>(out[x] | (d[x] <= h ? 255 : 0));
}

}  // namespace

DiskDilation::DiskDilation(int max_width, int max_height)
    : max_width_(std::max(1, max_width)),
      max_height_(std::max(1, max_height)),
      dist_(static_cast<std::size_t>(max_width_) * static_cast<std::size_t>(max_height_), kFar),
      half_(2 * static_cast<std::size_t>(std::max(max_width_, max_height_)) + 1, -1) {}

Result<void> DiskDilation::run(const cv::Mat& src, cv::Mat& dst, const cv::Mat& element) {
  if (src.type() != CV_8U || dst.type() != CV_8U || element.type() != CV_8U)
    return fail(Errc::InvalidInput, "dilation: src, dst and element must be 8-bit single-channel");
  if (src.size() != dst.size()) return fail(Errc::InvalidInput, "dilation: dst size differs from src");
  if (src.cols > max_width_ || src.rows > max_height_)
    return fail(Errc::LimitExceeded, "dilation: image " + std::to_string(src.cols) + "x" + std::to_string(src.rows) +
                                         " beyond core.limits.max_width/max_height");
  const int kh = element.rows, kw = element.cols;
  if (kh % 2 == 0 || kw % 2 == 0 || static_cast<std::size_t>(kh) > half_.size() || kw > 2 * max_width_ + 1)
    return fail(Errc::InvalidInput, "dilation: element " + std::to_string(kw) + "x" + std::to_string(kh) +
                                        " is not odd-sized within the image limits");
  const int ax = kw / 2, ay = kh / 2;
  for (int i = 0; i < kh; ++i) {
    const std::uint8_t* e = element.ptr<std::uint8_t>(i);
    int j1 = -1, j2 = -1;  // first and last non-zero
    for (int j = 0; j < kw; ++j)
      if (e[j]) {
        if (j1 < 0) j1 = j;
        else if (j2 != j - 1) return fail(Errc::InvalidInput, "dilation: element row " + std::to_string(i) + " is not one run");
        j2 = j;
      }
    if (j1 >= 0 && ax - j1 != j2 - ax)
      return fail(Errc::InvalidInput, "dilation: element row " + std::to_string(i) + " is not centred");
    half_[static_cast<std::size_t>(i)] = j1 < 0 ? -1 : ax - j1;
  }
  const int w = src.cols, h = src.rows;
  // Per row, the distance to the nearest non-zero pixel on either side.
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* s = src.ptr<std::uint8_t>(y);
    std::uint16_t* d = dist_.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
    std::uint16_t run = kFar;
    for (int x = 0; x < w; ++x) {
      run = s[x] ? 0 : (run == kFar ? kFar : static_cast<std::uint16_t>(run + 1));
      d[x] = run;
    }
    run = kFar;
    for (int x = w - 1; x >= 0; --x) {
      run = s[x] ? 0 : (run == kFar ? kFar : static_cast<std::uint16_t>(run + 1));
      d[x] = std::min(d[x], run);
    }
  }
  // A pixel is set when element row i, over image row y + i - ay, reaches a
  // set pixel: that row's nearest one lies within the row's half-width.
  for (int y = 0; y < h; ++y) {
    std::uint8_t* out = dst.ptr<std::uint8_t>(y);
    std::fill_n(out, w, std::uint8_t{0});
    for (int i = 0; i < kh; ++i) {
      const int yy = y + i - ay, half = half_[static_cast<std::size_t>(i)];
      if (yy < 0 || yy >= h || half < 0) continue;
      mark_within(dist_.data() + static_cast<std::size_t>(yy) * static_cast<std::size_t>(w), w, std::min(half, kFar - 1), out);
    }
  }
  return {};
}

}  // namespace boothscan::core
