// core/lk_flow.h — deterministic sparse pyramidal Lucas-Kanade tracking and
// Shi-Tomasi corner selection, over regions of interest, in fixed memory.
//
// Why not OpenCV's calcOpticalFlowPyrLK / goodFeaturesToTrack: their SIMD
// paths (NEON on arm64, SSE/AVX on x86-64) round differently, so the same
// recording gave different texture coordinates on the booth (arm64) and on
// the build machine. Here every step is scalar C++ with integer arithmetic
// where it matters (grey levels, an exact integer 5-tap binomial pyramid,
// Scharr / Sobel derivatives in int16, window sums in int32/int64) and IEEE
// double elsewhere (the 2x2 solve, std::sqrt); the Makefile's
// -ffp-contract=off keeps the compiler from fusing multiply-adds, so the
// results are bit-identical on every architecture. Integer loops may be
// vectorised by the compiler (on x86-64 they are also built for AVX2 and
// picked at run time): integer results do not depend on it.
//
// The pyramid is computed only inside the caller's regions of interest
// (clipped to the image): its cost follows the tracked area, not the frame.
// Values never depend on the regions' extent: outside the image, pixels
// replicate the image's edge, never a region's edge.
//
// Meaning of the parameters follows OpenCV's (window size, max level,
// iteration count, epsilon, min-eigenvalue threshold, quality level, min
// distance), so TrackParams keep their tuned values.
#pragma once

#include <cstdint>
#include <opencv2/core/types.hpp>
#include <span>
#include <vector>

#include "core/error.h"
#include "core/frame.h"

namespace boothscan::core {

// Sizes the scratch of LkPyramid and CornerSelector (all allocated at
// construction).
struct LkLimits {
  int max_width = 1280;   // level-0 image size, pixels
  int max_height = 720;
  int max_levels = 4;     // highest pyramid level (0 = the image only)
  int max_rois = 16;      // regions of interest per pyramid
};

inline constexpr int kLkMaxWindowPx = 41;  // largest LK window side (odd)

// The grey levels of `color` inside `roi` (clipped to both images) into
// `grey` at the same coordinates: (1868 B + 9617 G + 4899 R + 8192) >> 14,
// the BT.601 weights of OpenCV's 8-bit BGR2GRAY. Pixels outside are untouched.
void bgr_to_grey(ColorView color, cv::Rect roi, GreyMutView grey) noexcept;

// An image pyramid with Scharr derivatives, valid inside the regions given
// to build(). Level l+1 = exact 5-tap binomial [1 4 6 4 1]/16 (separable,
// rounded to nearest) of level l, sampled at even pixels; level sizes as
// OpenCV's pyrDown: (w + 1) / 2. Not copyable (large buffers).
class LkPyramid {
 public:
  explicit LkPyramid(const LkLimits& limits);
  LkPyramid(const LkPyramid&) = delete;
  LkPyramid& operator=(const LkPyramid&) = delete;
  LkPyramid(LkPyramid&&) = default;
  LkPyramid& operator=(LkPyramid&&) = default;

  // Builds levels 0..levels from `grey`. `rois` (level-0 pixels, clipped to
  // the image; empty ones ignored) bound where tracked points may start and
  // end; the pixels an LK window of `window_px` reads around them, at every
  // level, are covered here. `grey` is read inside grey_area()'s rectangles
  // only (the rois grown by about 2^levels x window_px / 2).
  // Allocates nothing. Errors: LimitExceeded (image beyond the LkLimits,
  // levels outside 0..max_levels, more than max_rois non-empty rois),
  // InvalidInput (window even or outside 3..kLkMaxWindowPx).
  // `top_levels` (empty, or one per roi): roi i is built on levels
  // 0..min(top_levels[i], levels) only, for points searched from no coarser
  // level (a guess on level 0); the coarser levels of other rois still
  // cover what they cover.
  Result<void> build(GreyView grey, std::span<const cv::Rect> rois, int levels, int window_px,
                     std::span<const int> top_levels = {});

  // The level-0 rectangles of `grey` that build() with these arguments reads,
  // one per non-empty roi, into `out` (size >= rois.size()); returns the
  // count. Callers converting colour to grey only where needed convert these.
  static int grey_area(int width, int height, std::span<const cv::Rect> rois, int levels, int window_px,
                       std::span<cv::Rect> out, std::span<const int> top_levels = {}) noexcept;

  int levels() const noexcept { return levels_; }
  int width(int level = 0) const noexcept { return w_[static_cast<std::size_t>(level)]; }
  int height(int level = 0) const noexcept { return h_[static_cast<std::size_t>(level)]; }
  int window_px() const noexcept { return window_px_; }
  // Grey level at (x, y) of `level` (valid inside the built areas only).
  std::uint8_t at(int level, int x, int y) const noexcept {
    return img_[static_cast<std::size_t>(level)][static_cast<std::size_t>(y * stride_[static_cast<std::size_t>(level)] + x)];
  }
  // Scharr derivatives (3, 10, 3; 32 x the grey-level slope) at (x, y).
  std::int16_t dx(int level, int x, int y) const noexcept { return dx_row(level, y)[x]; }
  std::int16_t dy(int level, int x, int y) const noexcept { return dy_row(level, y)[x]; }
  // Row y of `level`: grey levels, x derivatives, y derivatives (one plane
  // each, so that a window's row is contiguous in each).
  const std::uint8_t* grey_row(int level, int y) const noexcept {
    return img_[static_cast<std::size_t>(level)].data() + static_cast<std::ptrdiff_t>(y) * stride_[static_cast<std::size_t>(level)];
  }
  const std::int16_t* dx_row(int level, int y) const noexcept {
    return dx_[static_cast<std::size_t>(level)].data() + static_cast<std::ptrdiff_t>(y) * stride_[static_cast<std::size_t>(level)];
  }
  const std::int16_t* dy_row(int level, int y) const noexcept {
    return dy_[static_cast<std::size_t>(level)].data() + static_cast<std::ptrdiff_t>(y) * stride_[static_cast<std::size_t>(level)];
  }
  // True when the pixels [x0, x1] x [y0, y1] of `level` (inside the level's
  // image) lie within one built area: with derivatives (`derivatives`) or
  // grey levels only.
  bool covers(int level, int x0, int y0, int x1, int y1, bool derivatives) const noexcept;

 private:
  LkLimits limits_;
  int levels_ = -1, window_px_ = 0, n_rois_ = 0;
  std::vector<int> w_, h_, stride_;
  std::vector<std::vector<std::uint8_t>> img_;
  std::vector<std::vector<std::int16_t>> dx_, dy_;
  std::vector<cv::Rect> grey_rect_, der_rect_;  // per (level, roi): level x max_rois
  std::vector<std::int32_t> row_;               // vertical sums of one row (downsampling)
};

struct LkParams {
  int window_px = 21;                  // odd, <= kLkMaxWindowPx
  int max_level = 3;                   // <= both pyramids' levels()
  int max_iterations = 20;             // per level
  double epsilon_px = 0.03;            // stop when an update is shorter
  // Points whose window's structure tensor has a smaller eigenvalue (per
  // pixel, Scharr units / 2^20 as OpenCV's minEigThreshold) are lost.
  double min_eigen_threshold = 1e-4;
};

// Where each point is expected in `next` (level-0 pixels) and the coarsest
// level to search from there: OpenCV's OPTFLOW_USE_INITIAL_FLOW with a lower
// maxLevel. A guess within about window_px / 2 x 2^top_level of the answer
// converges as the full pyramid from the point itself would; a non-finite
// guess (or an empty `at`) searches from the point over every level.
struct LkGuess {
  std::span<const cv::Point2f> at;  // one per tracked point, or empty
  int top_level = 0;
};

// Which pixels of each point's window count: those whose depth (level 0, on
// the grey images' pixel grid: registered colour) lies within band_mm of the
// point's own ref_mm[i]; the others add nothing to the structure tensor, the
// Newton steps or the error. A window over a thin part in front of a
// textured background then follows the part, not the background (OpenCV's
// LK has no such mask). A level where under a quarter of the point's window
// lies in the band is skipped (the finer levels go on from the estimate);
// on level 0 the point is then lost. Empty depth, a ref_mm of 0 or NaN:
// every pixel counts.
struct LkSupport {
  DepthView depth;                 // of the previous image
  std::span<const float> ref_mm;   // one per point, or empty
  float band_mm = 0;
};

// Tracks points from `prev` to `next` (pyramids of the same image size,
// built with window >= params.window_px). out[i] is the position in `next`
// (level-0 pixels, pixel centres at integers); status[i] 1 = tracked, 0 =
// lost: the window left the image or the built areas, its texture is flat
// (min eigenvalue below the threshold) or the result is outside the image.
// err[i] = mean absolute grey difference over the final window (0..255; over
// its supported pixels with a support). Sizes: out, status, err >=
// in.size(). Allocates nothing. With a guess,
// point i starts at guess.at[i] on guess.top_level (clamped to max_level).
void lk_track(const LkPyramid& prev, const LkPyramid& next, std::span<const cv::Point2f> in,
              std::span<cv::Point2f> out, std::span<std::uint8_t> status, std::span<float> err,
              const LkParams& params, const LkGuess& guess = {}, const LkSupport& support = {}) noexcept;

// The previous image's side of lk_track for a fixed set of points, computed
// once: each point's window at every level (interpolated grey levels and
// derivatives, structure tensor). Why: sway compensation tracks the same
// border features of the capture frame into every earlier frame, and this
// side is a third of the work. Sized at construction: up to `max_points`
// points, and the windows of as many as fit in `max_values` int16 values
// (3 x window_px x (window_px + 1) x (levels + 1) per point); the windows of
// points beyond are computed by each lk_track again, with the same results.
// Holds a pointer to the pyramid given to prepare(), which must outlive it
// unchanged. Allocates only at construction.
class LkTemplates {
 public:
  LkTemplates(std::size_t max_points, std::size_t max_values);
  void prepare(const LkPyramid& prev, std::span<const cv::Point2f> points, const LkParams& params) noexcept;
  std::size_t size() const noexcept { return n_; }       // points taken (at most max_points)
  std::size_t cached() const noexcept { return cached_; }  // of them, with their windows kept

 private:
  friend void lk_track(const LkTemplates& from, std::size_t first, const LkPyramid& next,
                       std::span<cv::Point2f> out, std::span<std::uint8_t> status, std::span<float> err,
                       const LkGuess& guess) noexcept;
  std::size_t offset(std::size_t i, int level) const noexcept;
  const LkPyramid* prev_ = nullptr;
  LkParams params_;
  int max_level_ = -1;
  std::size_t n_ = 0, cached_ = 0;
  std::vector<cv::Point2f> points_;
  std::vector<std::int16_t> values_;
  std::vector<double> tensor_;        // a11, a12, a22, 1 / det per (point, level)
  std::vector<std::uint8_t> usable_;  // per (point, level)
};

// lk_track(prev, next, points, ...) for the prepared points [first, first +
// out.size()) (clipped to size()), from their kept windows: the same results
// bit for bit. The parameters are those given to prepare(). With a guess,
// point first + i starts at guess.at[i] on guess.top_level (clamped to the
// prepared levels).
void lk_track(const LkTemplates& from, std::size_t first, const LkPyramid& next, std::span<cv::Point2f> out,
              std::span<std::uint8_t> status, std::span<float> err, const LkGuess& guess = {}) noexcept;

// Shi-Tomasi corners as goodFeaturesToTrack (block 3, Sobel 3, minimum
// eigenvalue): within `roi` of `grey` (clipped; read only inside it, its edge
// replicated), at pixels where `mask` (empty, or roi.width x roi.height:
// mask(x - roi.x, y - roi.y); another size gives no corner) is non-zero, not on the roi's outermost pixels; a 3x3 local
// maximum (ties: the first in row order) scoring above `quality` x the best
// score in the mask; strongest first (ties: row order), each at least
// `min_distance_px` from every stronger one taken. Writes at most
// min(max_count, out.size()) points (image coordinates); returns the count.
class CornerSelector {
 public:
  explicit CornerSelector(const LkLimits& limits);
  int select(GreyView grey, cv::Rect roi, GreyView mask, int max_count, double quality, double min_distance_px,
             std::span<cv::Point2f> out) noexcept;

 private:
  LkLimits limits_;
  std::vector<std::int16_t> der_;       // Sobel dx, dy per roi pixel
  std::vector<float> score_;            // minimum eigenvalue per roi pixel
  std::vector<std::uint32_t> cand_;     // candidate pixel indices
};

}  // namespace boothscan::core
