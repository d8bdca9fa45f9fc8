// core/lk_flow.cpp — see lk_flow.h. Bouguet's pyramidal LK (the scheme of
// OpenCV's implementation: per level a fixed structure tensor of the previous
// image's window, Newton steps on the next image, bilinear weights in 14-bit
// fixed point), written for bit-identical results across architectures.
#include "core/lk_flow.h"

#include <algorithm>
#include <cmath>
#include <string>

// GCC's -O2 cost model declines to vectorise loops of a runtime trip count;
// the integer kernels below ask for its dynamic model (clang vectorises them
// at -O2 anyway and knows no such attribute). On x86-64 they are also built
// for AVX2 and chosen when the processor has it: the baseline (SSE2) has no
// 32-bit multiply, and the kernels are mostly that. arm64's NEON has it.
// Not under AddressSanitizer or ThreadSanitizer: the resolver of an exported
// clone (bgr_to_grey) runs while the dynamic loader relocates the program,
// before the sanitizer's runtime is up, and its instrumentation crashes.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(__SANITIZE_ADDRESS__) && \
    !defined(__SANITIZE_THREAD__)
#define BOOTHSCAN_LK_VECTORISE [[gnu::optimize("vect-cost-model=dynamic"), gnu::target_clones("avx2", "default")]]
#elif defined(__GNUC__) && !defined(__clang__)
#define BOOTHSCAN_LK_VECTORISE [[gnu::optimize("vect-cost-model=dynamic")]]
#else
#define BOOTHSCAN_LK_VECTORISE
#endif

namespace boothscan::core {
namespace {

constexpr int kWeightBits = 14;           // bilinear weights sum to 2^14
constexpr int kGreyFracBits = 5;          // interpolated grey levels keep 5 fractional bits
constexpr double kTensorScale = 1.0 / (1 << 20);  // OpenCV's FLT_SCALE: A and b in these units
constexpr int kLevelCap = 12;             // highest level any pyramid may have (2^12 px per pixel)

int clampi(int v, int lo, int hi) noexcept { return v < lo ? lo : (v > hi ? hi : v); }

// Inclusive rectangle arithmetic (cv::Rect is half-open; inclusive bounds keep
// the level scaling readable).
struct Box {
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;
  bool empty() const noexcept { return x1 < x0 || y1 < y0; }
  Box grown(int g) const noexcept { return {x0 - g, y0 - g, x1 + g, y1 + g}; }
  Box clipped(int w, int h) const noexcept {
    return {std::max(x0, 0), std::max(y0, 0), std::min(x1, w - 1), std::min(y1, h - 1)};
  }
  Box united(const Box& o) const noexcept {
    if (empty()) return o;
    if (o.empty()) return *this;
    return {std::min(x0, o.x0), std::min(y0, o.y0), std::max(x1, o.x1), std::max(y1, o.y1)};
  }
  cv::Rect rect() const noexcept { return empty() ? cv::Rect() : cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1); }
  static Box of(const cv::Rect& r) noexcept { return {r.x, r.y, r.x + r.width - 1, r.y + r.height - 1}; }
  bool contains(int ax0, int ay0, int ax1, int ay1) const noexcept {
    return ax0 >= x0 && ay0 >= y0 && ax1 <= x1 && ay1 <= y1;
  }
};

// Level sizes as pyrDown.
void level_sizes(int w, int h, int levels, int* ws, int* hs) noexcept {
  ws[0] = w, hs[0] = h;
  for (int l = 1; l <= levels; ++l) ws[l] = (ws[l - 1] + 1) / 2, hs[l] = (hs[l - 1] + 1) / 2;
}

// Per level of one roi: where derivatives are kept (a window of any point in
// the roi fits in them) and where grey levels are (derivatives' support and
// the next level's downsampling support).
void roi_boxes(const cv::Rect& roi, int levels, int window_px, const int* ws, const int* hs, Box* grey,
               Box* der) noexcept {
  const Box r = Box::of(roi).clipped(ws[0], hs[0]);
  const int g = window_px / 2 + 2;
  for (int l = 0; l <= levels; ++l) {
    const int s = (1 << l) - 1;
    const Box scaled{r.x0 >> l, r.y0 >> l, (r.x1 + s) >> l, (r.y1 + s) >> l};
    der[l] = scaled.grown(g).clipped(ws[l], hs[l]);
  }
  for (int l = levels; l >= 0; --l) {
    Box b = der[l].grown(1).clipped(ws[l], hs[l]);
    if (l < levels) {
      const Box& up = grey[l + 1];
      b = b.united(Box{2 * up.x0 - 2, 2 * up.y0 - 2, 2 * up.x1 + 2, 2 * up.y1 + 2}.clipped(ws[l], hs[l]));
    }
    grey[l] = b;
  }
}

// The highest level roi i is built on.
int roi_top(int levels, std::span<const int> top_levels, std::size_t i) noexcept {
  return i < top_levels.size() ? clampi(top_levels[i], 0, levels) : levels;
}

// Bilinear weights of the fractional offsets (a, b), summing to 2^14 exactly.
void weights(double a, double b, std::int32_t w[4]) noexcept {
  const double one = 1 << kWeightBits;
  w[0] = static_cast<std::int32_t>(std::floor((1.0 - a) * (1.0 - b) * one + 0.5));
  w[1] = static_cast<std::int32_t>(std::floor(a * (1.0 - b) * one + 0.5));
  w[2] = static_cast<std::int32_t>(std::floor((1.0 - a) * b * one + 0.5));
  w[3] = (1 << kWeightBits) - w[0] - w[1] - w[2];
}

}  // namespace

BOOTHSCAN_LK_VECTORISE void bgr_to_grey(ColorView color, cv::Rect roi, GreyMutView grey) noexcept {
  const Box b = Box::of(roi).clipped(std::min(color.width, grey.width), std::min(color.height, grey.height));
  for (int y = b.y0; y <= b.y1; ++y) {
    const Bgr8* c = color.row(y);
    std::uint8_t* g = grey.row(y);
    for (int x = b.x0; x <= b.x1; ++x)
      g[x] = static_cast<std::uint8_t>((1868 * c[x].b + 9617 * c[x].g + 4899 * c[x].r + 8192) >> 14);
  }
}

LkPyramid::LkPyramid(const LkLimits& limits) : limits_(limits) {
  limits_.max_width = std::max(1, limits.max_width);
  limits_.max_height = std::max(1, limits.max_height);
  limits_.max_levels = std::clamp(limits.max_levels, 0, kLevelCap);
  limits_.max_rois = std::max(1, limits.max_rois);
  const std::size_t n = static_cast<std::size_t>(limits_.max_levels) + 1;
  w_.assign(n, 0), h_.assign(n, 0), stride_.assign(n, 0);
  img_.resize(n), dx_.resize(n), dy_.resize(n);
  int ws[kLevelCap + 1], hs[kLevelCap + 1];
  level_sizes(limits_.max_width, limits_.max_height, limits_.max_levels, ws, hs);
  for (std::size_t l = 0; l < n; ++l) {
    stride_[l] = ws[l];
    const std::size_t px = static_cast<std::size_t>(ws[l]) * static_cast<std::size_t>(hs[l]);
    img_[l].assign(px, 0);
    dx_[l].assign(px, 0);
    dy_[l].assign(px, 0);
  }
  grey_rect_.assign(n * static_cast<std::size_t>(limits_.max_rois), cv::Rect());
  der_rect_.assign(n * static_cast<std::size_t>(limits_.max_rois), cv::Rect());
  row_.assign(static_cast<std::size_t>(limits_.max_width) + 8, 0);
}

int LkPyramid::grey_area(int width, int height, std::span<const cv::Rect> rois, int levels, int window_px,
                         std::span<cv::Rect> out, std::span<const int> top_levels) noexcept {
  if (width <= 0 || height <= 0 || levels < 0 || levels > kLevelCap) return 0;
  int ws[kLevelCap + 1], hs[kLevelCap + 1];
  level_sizes(width, height, levels, ws, hs);
  int n = 0;
  for (std::size_t i = 0; i < rois.size(); ++i) {
    const cv::Rect& roi = rois[i];
    if (Box::of(roi).clipped(width, height).empty() || static_cast<std::size_t>(n) >= out.size()) continue;
    Box grey[kLevelCap + 1], der[kLevelCap + 1];
    roi_boxes(roi, roi_top(levels, top_levels, i), window_px, ws, hs, grey, der);
    out[static_cast<std::size_t>(n++)] = grey[0].rect();
  }
  return n;
}

// Integer only: the vectoriser may take its loops (see interpolate_rows).
BOOTHSCAN_LK_VECTORISE Result<void> LkPyramid::build(GreyView grey, std::span<const cv::Rect> rois,
                                                                            int levels, int window_px,
                                                                            std::span<const int> top_levels) {
  if (grey.width > limits_.max_width || grey.height > limits_.max_height)
    return fail(Errc::LimitExceeded, "lk pyramid: image " + std::to_string(grey.width) + "x" +
                                         std::to_string(grey.height) + " beyond core.limits.max_width/max_height");
  if (levels < 0 || levels > limits_.max_levels)
    return fail(Errc::LimitExceeded, "lk pyramid: " + std::to_string(levels) + " levels beyond the limit of " +
                                         std::to_string(limits_.max_levels));
  if (window_px < 3 || window_px > kLkMaxWindowPx || window_px % 2 == 0)
    return fail(Errc::InvalidInput, "lk pyramid: window " + std::to_string(window_px) +
                                        " px is not odd within 3.." + std::to_string(kLkMaxWindowPx));
  levels_ = levels;
  window_px_ = window_px;
  n_rois_ = 0;
  if (grey.empty()) return {};
  int ws[kLevelCap + 1], hs[kLevelCap + 1];
  level_sizes(grey.width, grey.height, levels, ws, hs);
  for (int l = 0; l <= levels; ++l) w_[static_cast<std::size_t>(l)] = ws[l], h_[static_cast<std::size_t>(l)] = hs[l];
  const std::size_t mr = static_cast<std::size_t>(limits_.max_rois);
  for (std::size_t ri = 0; ri < rois.size(); ++ri) {
    const cv::Rect& roi = rois[ri];
    if (Box::of(roi).clipped(grey.width, grey.height).empty()) continue;
    if (n_rois_ >= limits_.max_rois)
      return fail(Errc::LimitExceeded, "lk pyramid: more than " + std::to_string(limits_.max_rois) +
                                           " regions (core.limits.max_holes)");
    const int top = roi_top(levels, top_levels, ri);
    Box gb[kLevelCap + 1], db[kLevelCap + 1];
    roi_boxes(roi, top, window_px, ws, hs, gb, db);
    const std::size_t r = static_cast<std::size_t>(n_rois_++);
    for (int l = 0; l <= levels; ++l) {
      grey_rect_[static_cast<std::size_t>(l) * mr + r] = l <= top ? gb[l].rect() : cv::Rect();
      der_rect_[static_cast<std::size_t>(l) * mr + r] = l <= top ? db[l].rect() : cv::Rect();
    }
    // Level 0: the caller's grey levels.
    {
      std::uint8_t* img = img_[0].data();
      const int st = stride_[0];
      for (int y = gb[0].y0; y <= gb[0].y1; ++y)
        std::copy(grey.row(y) + gb[0].x0, grey.row(y) + gb[0].x1 + 1, img + y * st + gb[0].x0);
    }
    // Coarser levels: [1 4 6 4 1] x [1 4 6 4 1] / 256 on even pixels, rounded.
    // Sums stay below 2^16: exact in int32.
    for (int l = 1; l <= top; ++l) {
      const std::size_t lu = static_cast<std::size_t>(l);
      const std::uint8_t* src = img_[lu - 1].data();
      std::uint8_t* dst = img_[lu].data();
      const int sst = stride_[lu - 1], dst_st = stride_[lu], sw = ws[l - 1], sh = hs[l - 1];
      const Box& b = gb[l];
      const int sx0 = std::max(0, 2 * b.x0 - 2), sx1 = std::min(sw - 1, 2 * b.x1 + 2);
      std::int32_t* row = row_.data();
      for (int y = b.y0; y <= b.y1; ++y) {
        const std::uint8_t* r0 = src + clampi(2 * y - 2, 0, sh - 1) * sst;
        const std::uint8_t* r1 = src + clampi(2 * y - 1, 0, sh - 1) * sst;
        const std::uint8_t* r2 = src + clampi(2 * y, 0, sh - 1) * sst;
        const std::uint8_t* r3 = src + clampi(2 * y + 1, 0, sh - 1) * sst;
        const std::uint8_t* r4 = src + clampi(2 * y + 2, 0, sh - 1) * sst;
        for (int x = sx0; x <= sx1; ++x) row[x] = r0[x] + 4 * (r1[x] + r3[x]) + 6 * r2[x] + r4[x];
        std::uint8_t* out = dst + y * dst_st;
        auto edge = [&](int x) {
          const int c = 2 * x;
          const std::int32_t s = row[clampi(c - 2, 0, sw - 1)] + 4 * (row[clampi(c - 1, 0, sw - 1)] + row[clampi(c + 1, 0, sw - 1)]) +
                                 6 * row[clampi(c, 0, sw - 1)] + row[clampi(c + 2, 0, sw - 1)];
          return static_cast<std::uint8_t>((s + 128) >> 8);
        };
        // Pixels whose five taps lie inside the level need no clamping (and
        // so vectorise); only the level's first and last replicate its edge.
        const int xi0 = std::max(b.x0, 1), xi1 = std::min(b.x1, (sw - 3) / 2);
        int x = b.x0;
        for (; x <= b.x1 && x < xi0; ++x) out[x] = edge(x);
        for (; x <= xi1; ++x) {
          const std::int32_t* q = row + 2 * x;
          out[x] = static_cast<std::uint8_t>((q[-2] + 4 * (q[-1] + q[1]) + 6 * q[0] + q[2] + 128) >> 8);
        }
        for (; x <= b.x1; ++x) out[x] = edge(x);
      }
    }
    // Scharr derivatives (|d| <= 16 x 255: int16).
    for (int l = 0; l <= top; ++l) {
      const std::size_t lu = static_cast<std::size_t>(l);
      const std::uint8_t* img = img_[lu].data();
      const int st = stride_[lu], w = ws[l], h = hs[l];
      const Box& b = db[l];
      for (int y = b.y0; y <= b.y1; ++y) {
        const std::uint8_t* ra = img + clampi(y - 1, 0, h - 1) * st;
        const std::uint8_t* rb = img + y * st;
        const std::uint8_t* rc = img + clampi(y + 1, 0, h - 1) * st;
        std::int16_t* ox = dx_[lu].data() + y * st;
        std::int16_t* oy = dy_[lu].data() + y * st;
        auto edge = [&](int x) {
          const int xm = clampi(x - 1, 0, w - 1), xp = clampi(x + 1, 0, w - 1);
          ox[x] = static_cast<std::int16_t>(3 * (ra[xp] - ra[xm] + rc[xp] - rc[xm]) + 10 * (rb[xp] - rb[xm]));
          oy[x] = static_cast<std::int16_t>(3 * (rc[xm] - ra[xm] + rc[xp] - ra[xp]) + 10 * (rc[x] - ra[x]));
        };
        const int xi0 = std::max(b.x0, 1), xi1 = std::min(b.x1, w - 2);
        int x = b.x0;
        for (; x <= b.x1 && x < xi0; ++x) edge(x);
        for (; x <= xi1; ++x) {
          ox[x] = static_cast<std::int16_t>(3 * (ra[x + 1] - ra[x - 1] + rc[x + 1] - rc[x - 1]) + 10 * (rb[x + 1] - rb[x - 1]));
          oy[x] = static_cast<std::int16_t>(3 * (rc[x - 1] - ra[x - 1] + rc[x + 1] - ra[x + 1]) + 10 * (rc[x] - ra[x]));
        }
        for (; x <= b.x1; ++x) edge(x);
      }
    }
  }
  return {};
}

bool LkPyramid::covers(int level, int x0, int y0, int x1, int y1, bool derivatives) const noexcept {
  if (level < 0 || level > levels_) return false;
  const std::size_t base = static_cast<std::size_t>(level) * static_cast<std::size_t>(limits_.max_rois);
  const std::vector<cv::Rect>& rects = derivatives ? der_rect_ : grey_rect_;
  for (int r = 0; r < n_rois_; ++r)
    if (Box::of(rects[base + static_cast<std::size_t>(r)]).contains(x0, y0, x1, y1)) return true;
  return false;
}

namespace {

// A window's (n+1) x (n+1) pixels from (x0, y0) of a level, copied row after
// row into `patch` (row stride n + 1), the image's edge replicated where the
// window leaves the image. Why copy a window that lies inside: contiguous
// rows let the kernels below run over the whole window as one flat array
// (output o reads patch[o], [o + 1], [o + n + 1], [o + n + 2]), which the
// compiler vectorises without a scalar tail on every row. Output column n of
// each row is outside the window: the kernels give it no weight. The flat
// read ends one element past the patch: that element is set to 0.
template <class T, class RowOf>
void gather_window(int x0, int y0, int n, int w, int h, RowOf row_of, T* patch) noexcept {
  const int p = n + 1;
  const bool inside_x = x0 >= 0 && x0 + n <= w - 1;
  int cols[kLkMaxWindowPx + 1];
  if (!inside_x)
    for (int i = 0; i < p; ++i) cols[i] = clampi(x0 + i, 0, w - 1);
  for (int j = 0; j < p; ++j) {
    const T* src = row_of(clampi(y0 + j, 0, h - 1));
    T* out = patch + j * p;
    if (inside_x) std::copy(src + x0, src + x0 + p, out);
    else
      for (int i = 0; i < p; ++i) out[i] = src[cols[i]];
  }
  patch[p * p] = 0;
}

constexpr int kPatch = (kLkMaxWindowPx + 1) * (kLkMaxWindowPx + 1) + 1;

// The bilinear sum at flat position o of a gathered patch (weights sum to
// 2^kWeightBits; the caller rounds and shifts).
template <class T>
inline std::int32_t bilinear(const T* p, int o, int stride, const std::int32_t* wt) noexcept {
  return p[o] * wt[0] + p[o + 1] * wt[1] + p[o + stride] * wt[2] + p[o + stride + 1] * wt[3];
}

// Integer kernels: the vectoriser may take them; integer results do not
// depend on it. No floating point in here (nor in any BOOTHSCAN_LK_VECTORISE
// function), so the attribute cannot touch rounding either. `count` = win x
// (win + 1) values at row stride `stride` = win + 1. Window values are int16:
// grey levels with 5 fractional bits are below 2^13, Scharr derivatives at
// most 16 x 255 in magnitude.

// Bilinear grey levels with 5 fractional bits.
BOOTHSCAN_LK_VECTORISE void interpolate_grey(const std::uint8_t* p, int stride, int count, const std::int32_t* wt,
                                             std::int16_t* val) noexcept {
  constexpr int shift = kWeightBits - kGreyFracBits;
  for (int o = 0; o < count; ++o)
    val[o] = static_cast<std::int16_t>((bilinear(p, o, stride, wt) + (1 << (shift - 1))) >> shift);
}

// Bilinear Scharr derivatives, rounded to integers; the column outside the
// window set to 0, so that it adds nothing to the sums below.
BOOTHSCAN_LK_VECTORISE void interpolate_derivative(const std::int16_t* p, int stride, int count,
                                                   const std::int32_t* wt, std::int16_t* val) noexcept {
  constexpr std::int32_t half = 1 << (kWeightBits - 1);
  for (int o = 0; o < count; ++o)
    val[o] = static_cast<std::int16_t>((bilinear(p, o, stride, wt) + half) >> kWeightBits);
  for (int o = stride - 1; o < count; o += stride) val[o] = 0;
}

// Window sums are taken in blocks of kSumBlock values in int32, each block
// added to an int64: exact (a block of products below 2^25 stays below
// 2^30), and the vectoriser then works on twice the lanes it has for int64.
constexpr int kSumBlock = 32;

// The structure tensor sums of the window (each product below 2^24).
BOOTHSCAN_LK_VECTORISE void tensor_sums(const std::int16_t* ixv, const std::int16_t* iyv, int count,
                                        std::int64_t& a11, std::int64_t& a12, std::int64_t& a22) noexcept {
  std::int64_t s11 = 0, s12 = 0, s22 = 0;
  for (int o0 = 0; o0 < count; o0 += kSumBlock) {
    const int o1 = std::min(count, o0 + kSumBlock);
    std::int32_t t11 = 0, t12 = 0, t22 = 0;
    for (int o = o0; o < o1; ++o) {
      const std::int32_t gx = ixv[o], gy = iyv[o];
      t11 += gx * gx, t12 += gx * gy, t22 += gy * gy;
    }
    s11 += t11, s12 += t12, s22 += t22;
  }
  a11 = s11, a12 = s12, a22 = s22;
}

// Sums of (j - i) x gx and (j - i) x gy over the window, j interpolated from
// the next image's patch on the fly (each product below 2^25).
BOOTHSCAN_LK_VECTORISE void mismatch_sums(const std::uint8_t* p, int stride, int count, const std::int32_t* wt,
                                          const std::int16_t* ival, const std::int16_t* ixv,
                                          const std::int16_t* iyv, std::int64_t& b1, std::int64_t& b2) noexcept {
  constexpr int shift = kWeightBits - kGreyFracBits;
  std::int64_t s1 = 0, s2 = 0;
  for (int o0 = 0; o0 < count; o0 += kSumBlock) {
    const int o1 = std::min(count, o0 + kSumBlock);
    std::int32_t t1 = 0, t2 = 0;
    for (int o = o0; o < o1; ++o) {
      const std::int32_t j = (bilinear(p, o, stride, wt) + (1 << (shift - 1))) >> shift;
      const std::int32_t d = j - ival[o];
      t1 += d * ixv[o], t2 += d * iyv[o];
    }
    s1 += t1, s2 += t2;
  }
  b1 = s1, b2 = s2;
}

// Where a window with corner (cx, cy) lies at one level: its integer corner
// and bilinear weights. `placed` is false when the window is outside the
// image or the built areas (grey levels, or derivatives too).
struct WindowAt {
  int ix = 0, iy = 0;
  std::int32_t wt[4] = {};
  bool placed = false;
};
WindowAt place_window(const LkPyramid& pyr, int level, int win, double cx, double cy, bool derivatives) noexcept {
  WindowAt at;
  const int w = pyr.width(level), h = pyr.height(level);
  const double fx = std::floor(cx), fy = std::floor(cy);
  if (!(fx > -win - 1.0 && fy > -win - 1.0 && fx < w && fy < h)) return at;
  at.ix = static_cast<int>(fx), at.iy = static_cast<int>(fy);
  if (!pyr.covers(level, clampi(at.ix, 0, w - 1), clampi(at.iy, 0, h - 1), clampi(at.ix + win, 0, w - 1),
                  clampi(at.iy + win, 0, h - 1), derivatives))
    return at;
  weights(cx - fx, cy - fy, at.wt);
  at.placed = true;
  return at;
}

// The grey-level patch of a placed window.
void gather_grey(const LkPyramid& pyr, int level, int win, const WindowAt& at, std::uint8_t* patch) noexcept {
  gather_window(at.ix, at.iy, win, pyr.width(level), pyr.height(level),
                [&](int y) { return pyr.grey_row(level, y); }, patch);
}

bool track_usable(const LkPyramid& prev, const LkPyramid& next, int win, int max_level) noexcept {
  return win >= 3 && win % 2 == 1 && win <= prev.window_px() && win <= next.window_px() && max_level >= 0 &&
         prev.width() == next.width() && prev.height() == next.height() && prev.width() > 0;
}

// The previous image's window of one point at one level: the structure
// tensor (its values are in the caller's arrays). usable = placed in the
// built areas with texture enough (eigenvalue and determinant above the
// limits).
struct Window {
  double a11 = 0, a12 = 0, a22 = 0, inv_det = 0;
  bool usable = false;
};

// Values of one window: interpolated grey, x and y derivatives (each
// win x (win + 1), row stride win + 1).
struct WindowValues {
  const std::int16_t* grey;
  const std::int16_t* gx;
  const std::int16_t* gy;
  const std::uint8_t* keep = nullptr;  // per value, 0 = outside the support (nullptr: all count)
};

// A point's support at one level: the window values whose level-0 depth lies
// within the band of the point's own; the others' derivatives are zeroed, so
// they add nothing to the structure tensor nor to the mismatch.
struct SupportAt {
  DepthView depth;
  float ref_mm = 0, band_mm = 0;
  bool active() const noexcept { return !depth.empty() && ref_mm > 0 && band_mm > 0; }
};

// The depths d (mm) with d != 0 and |float(d) - ref_mm| <= band_mm, as the
// support rule states it, as one interval [lo, hi]: the rounded difference
// is monotonic in d, so the set is an interval, and its ends are found by
// bisection on that same float expression (no other rounding to agree with).
struct DepthRange {
  std::uint32_t lo = 1, hi = 0;  // empty when lo > hi
  static DepthRange of(float ref_mm, float band_mm) noexcept {
    auto above_low = [&](std::uint32_t d) { return static_cast<float>(d) - ref_mm >= -band_mm; };
    auto below_high = [&](std::uint32_t d) { return static_cast<float>(d) - ref_mm <= band_mm; };
    DepthRange r;
    // lo: the first d >= 1 above the low end (65536 when none).
    std::uint32_t a = 1, b = 65536;
    while (a < b) {
      const std::uint32_t m = (a + b) / 2;
      if (above_low(m)) b = m;
      else a = m + 1;
    }
    r.lo = a;
    // hi: the last d <= 65535 below the high end (0 when none).
    a = 0, b = 65535;
    while (a < b) {
      const std::uint32_t m = (a + b + 1) / 2;
      if (below_high(m)) a = m;
      else b = m - 1;
    }
    r.hi = below_high(a) ? a : 0;
    if (r.lo < 1) r.lo = 1;
    return r;
  }
  bool contains(std::uint16_t d) const noexcept { return d >= lo && d <= hi; }
};

struct Scratch {
  std::uint8_t grey[kPatch];
  std::int16_t dx[kPatch], dy[kPatch];
};

Window prepare_window(const LkPyramid& prev, int level, int win, double px, double py, const LkParams& params,
                      std::int16_t* grey, std::int16_t* gx, std::int16_t* gy, Scratch& scratch,
                      const SupportAt& support = {}, std::uint8_t* keep = nullptr) noexcept {
  Window tw;
  const double s = 1.0 / static_cast<double>(1 << level), hw = (win - 1) / 2;
  // Derivatives are built inside the grey area: checking them checks both.
  const WindowAt at = place_window(prev, level, win, px * s - hw, py * s - hw, true);
  if (!at.placed) return tw;
  const int stride = win + 1, count = win * stride;
  gather_grey(prev, level, win, at, scratch.grey);
  interpolate_grey(scratch.grey, stride, count, at.wt, grey);
  const int w = prev.width(level), h = prev.height(level);
  gather_window(at.ix, at.iy, win, w, h, [&](int y) { return prev.dx_row(level, y); }, scratch.dx);
  gather_window(at.ix, at.iy, win, w, h, [&](int y) { return prev.dy_row(level, y); }, scratch.dy);
  interpolate_derivative(scratch.dx, stride, count, at.wt, gx);
  interpolate_derivative(scratch.dy, stride, count, at.wt, gy);
  if (support.active() && keep) {
    // Each value's level-0 pixel (the centre of its 2^level block): the
    // depth is only at level 0.
    const int half = (1 << level) >> 1;
    const DepthRange in_band = DepthRange::of(support.ref_mm, support.band_mm);
    int cols[kLkMaxWindowPx + 1];
    for (int c = 0; c < stride; ++c) cols[c] = clampi(((at.ix + c) << level) + half, 0, support.depth.width - 1);
    int kept = 0;
    for (int r = 0; r < win; ++r) {
      const std::uint16_t* drow = support.depth.row(clampi(((at.iy + r) << level) + half, 0, support.depth.height - 1));
      for (int c = 0; c < stride; ++c) {
        const int o = r * stride + c;
        keep[o] = in_band.contains(drow[cols[c]]) ? 1 : 0;
        if (!keep[o]) gx[o] = gy[o] = 0;
        kept += keep[o] && c < win;
      }
    }
    if (kept < win * win / 4) return tw;  // too little of the window on the point's surface
  }
  std::int64_t a11 = 0, a12 = 0, a22 = 0;
  tensor_sums(gx, gy, count, a11, a12, a22);
  tw.a11 = static_cast<double>(a11) * kTensorScale, tw.a12 = static_cast<double>(a12) * kTensorScale;
  tw.a22 = static_cast<double>(a22) * kTensorScale;
  const double det = tw.a11 * tw.a22 - tw.a12 * tw.a12;
  const double min_eig = (tw.a22 + tw.a11 - std::sqrt((tw.a11 - tw.a22) * (tw.a11 - tw.a22) + 4.0 * tw.a12 * tw.a12)) /
                         (2.0 * static_cast<double>(win * win));
  if (min_eig < params.min_eigen_threshold || det < 1.1920929e-07) return tw;
  tw.inv_det = 1.0 / det;
  tw.usable = true;
  return tw;
}

// Newton steps of one level on `next` from (qx, qy); false when the window
// left the image or the built areas.
bool refine(const LkPyramid& next, int level, int win, const Window& tw, const WindowValues& v,
            const LkParams& params, double& qx, double& qy, std::uint8_t* patch) noexcept {
  const double hw = (win - 1) / 2, eps2 = params.epsilon_px * params.epsilon_px;
  const int stride = win + 1, count = win * stride;
  double prev_dx = 0, prev_dy = 0;
  for (int it = 0; it < params.max_iterations; ++it) {
    const WindowAt nx = place_window(next, level, win, qx - hw, qy - hw, false);
    if (!nx.placed) return false;
    gather_grey(next, level, win, nx, patch);
    std::int64_t b1 = 0, b2 = 0;
    mismatch_sums(patch, stride, count, nx.wt, v.grey, v.gx, v.gy, b1, b2);
    const double B1 = static_cast<double>(b1) * kTensorScale, B2 = static_cast<double>(b2) * kTensorScale;
    const double ddx = (tw.a12 * B2 - tw.a22 * B1) * tw.inv_det, ddy = (tw.a12 * B1 - tw.a11 * B2) * tw.inv_det;
    qx += ddx, qy += ddy;
    if (ddx * ddx + ddy * ddy <= eps2) break;
    // Oscillating between two positions: take the middle.
    if (it > 0 && std::fabs(ddx + prev_dx) < 0.01 && std::fabs(ddy + prev_dy) < 0.01) {
      qx -= ddx * 0.5, qy -= ddy * 0.5;
      break;
    }
    prev_dx = ddx, prev_dy = ddy;
  }
  return true;
}

// Where one point's search starts in `next`: level-0 position and level.
struct SearchStart {
  double x = 0, y = 0;
  int level = 0;
};

// A point's start: its guess (on the guess's level) where one is given and
// finite, else the point itself on the top level.
SearchStart search_start(double px, double py, int max_level, const LkGuess& guess, std::size_t i) noexcept {
  if (i < guess.at.size() && std::isfinite(guess.at[i].x) && std::isfinite(guess.at[i].y))
    return {guess.at[i].x, guess.at[i].y, clampi(guess.top_level, 0, max_level)};
  return {px, py, max_level};
}

// One point, coarse to fine from `start`. `window(level)` gives the previous
// image's window at that level (prepared now, or earlier by LkTemplates). On
// success, status 1 and the mean absolute grey difference of the final
// window against level 0's.
template <class WindowOf>
void track_point(const LkPyramid& next, int win, SearchStart start, const LkParams& params, WindowOf window,
                 cv::Point2f& out, std::uint8_t& status, float& err, std::uint8_t* patch,
                 std::int16_t* jval) noexcept {
  status = 0;
  err = 0;
  bool ok = true;
  double qx = 0, qy = 0;  // estimate in `next` at the current level (point, not window corner)
  WindowValues v0{};
  for (int level = start.level; level >= 0; --level) {
    const double s = 1.0 / static_cast<double>(1 << level);
    if (level == start.level) qx = start.x * s, qy = start.y * s;
    else qx *= 2, qy *= 2;
    WindowValues v{};
    const Window tw = window(level, v);
    if (!tw.usable) {
      if (level == 0) ok = false;
      continue;
    }
    if (level == 0) v0 = v;
    // A window leaving `next` at a coarse level leaves the estimate there;
    // the finer levels go on from it.
    if (!refine(next, level, win, tw, v, params, qx, qy, patch) && level == 0) ok = false;
  }
  out = cv::Point2f(static_cast<float>(qx), static_cast<float>(qy));
  if (!ok || !(out.x >= 0 && out.y >= 0 && out.x < static_cast<float>(next.width()) &&
               out.y < static_cast<float>(next.height())))
    return;
  const double hw = (win - 1) / 2;
  const WindowAt fin = place_window(next, 0, win, qx - hw, qy - hw, false);
  if (!fin.placed) return;
  const int stride = win + 1;
  gather_grey(next, 0, win, fin, patch);
  interpolate_grey(patch, stride, win * stride, fin.wt, jval);
  std::int64_t sad = 0;
  int counted = 0;
  for (int r = 0; r < win; ++r)
    for (int c = 0; c < win; ++c)
      if (!v0.keep || v0.keep[r * stride + c]) {
        sad += std::abs(jval[r * stride + c] - v0.grey[r * stride + c]);
        ++counted;
      }
  err = static_cast<float>(static_cast<double>(sad) / (static_cast<double>(1 << kGreyFracBits) * std::max(1, counted)));
  status = 1;
}

constexpr std::size_t kWinValues = static_cast<std::size_t>(kLkMaxWindowPx) * (kLkMaxWindowPx + 1);

}  // namespace

void lk_track(const LkPyramid& prev, const LkPyramid& next, std::span<const cv::Point2f> in,
              std::span<cv::Point2f> out, std::span<std::uint8_t> status, std::span<float> err,
              const LkParams& params, const LkGuess& guess, const LkSupport& support) noexcept {
  const std::size_t n = std::min({in.size(), out.size(), status.size(), err.size()});
  const int win = params.window_px;
  const int max_level = std::min({params.max_level, prev.levels(), next.levels()});
  const bool usable = track_usable(prev, next, win, max_level);
  std::int16_t grey[kWinValues], gx[kWinValues], gy[kWinValues], jval[kWinValues];
  // The support of level 0 is kept for the final error; coarser levels' in `keep_level`.
  std::uint8_t keep0[kWinValues], keep_level[kWinValues];
  Scratch scratch;
  for (std::size_t i = 0; i < n; ++i) {
    status[i] = 0;
    err[i] = 0;
    out[i] = in[i];
    const double px = in[i].x, py = in[i].y;
    if (!usable || !std::isfinite(px) || !std::isfinite(py)) continue;
    track_point(
        next, win, search_start(px, py, max_level, guess, i), params,
        [&](int level, WindowValues& v) {
          SupportAt at;
          if (i < support.ref_mm.size() && std::isfinite(support.ref_mm[i]))
            at = SupportAt{support.depth, support.ref_mm[i], support.band_mm};
          std::uint8_t* keep = at.active() ? (level == 0 ? keep0 : keep_level) : nullptr;
          v = {grey, gx, gy, keep};
          return prepare_window(prev, level, win, px, py, params, grey, gx, gy, scratch, at, keep);
        },
        out[i], status[i], err[i], scratch.grey, jval);
  }
}

LkTemplates::LkTemplates(std::size_t max_points, std::size_t max_values)
    : points_(max_points),
      values_(max_values),
      tensor_(4 * max_points * (kLevelCap + 1)),
      usable_(max_points * (kLevelCap + 1)) {}

std::size_t LkTemplates::offset(std::size_t i, int level) const noexcept {
  const std::size_t count = static_cast<std::size_t>(params_.window_px) * static_cast<std::size_t>(params_.window_px + 1);
  return (i * static_cast<std::size_t>(max_level_ + 1) + static_cast<std::size_t>(level)) * 3 * count;
}

void LkTemplates::prepare(const LkPyramid& prev, std::span<const cv::Point2f> points, const LkParams& params) noexcept {
  prev_ = &prev;
  params_ = params;
  n_ = std::min(points.size(), points_.size());
  std::copy_n(points.begin(), n_, points_.begin());
  max_level_ = std::min(params.max_level, prev.levels());
  cached_ = 0;
  const int win = params.window_px;
  if (win < 3 || win % 2 == 0 || win > prev.window_px() || max_level_ < 0) return;
  // Points beyond the storage are prepared by each lk_track again: the same
  // values, only not kept.
  const std::size_t count = static_cast<std::size_t>(win) * static_cast<std::size_t>(win + 1);
  cached_ = std::min(n_, values_.size() / (3 * count * static_cast<std::size_t>(max_level_ + 1)));
  Scratch scratch;
  for (std::size_t i = 0; i < cached_; ++i) {
    const double px = points_[i].x, py = points_[i].y;
    for (int level = 0; level <= max_level_; ++level) {
      const std::size_t w = i * (kLevelCap + 1) + static_cast<std::size_t>(level);
      usable_[w] = 0;
      if (!std::isfinite(px) || !std::isfinite(py)) continue;
      std::int16_t* v = values_.data() + offset(i, level);
      const Window tw = prepare_window(prev, level, win, px, py, params, v, v + count, v + 2 * count, scratch);
      tensor_[4 * w] = tw.a11, tensor_[4 * w + 1] = tw.a12, tensor_[4 * w + 2] = tw.a22, tensor_[4 * w + 3] = tw.inv_det;
      usable_[w] = tw.usable ? 1 : 0;
    }
  }
}

void lk_track(const LkTemplates& from, std::size_t first, const LkPyramid& next, std::span<cv::Point2f> out,
              std::span<std::uint8_t> status, std::span<float> err, const LkGuess& guess) noexcept {
  const std::size_t n = std::min({out.size(), status.size(), err.size(), from.n_ > first ? from.n_ - first : 0});
  const LkParams& params = from.params_;
  const int win = params.window_px;
  const int max_level = std::min(from.max_level_, next.levels());
  const bool usable = from.prev_ != nullptr && track_usable(*from.prev_, next, win, max_level);
  const std::size_t count = static_cast<std::size_t>(win) * static_cast<std::size_t>(win + 1);
  std::int16_t grey[kWinValues], gx[kWinValues], gy[kWinValues], jval[kWinValues];
  Scratch scratch;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = first + k;
    status[k] = 0;
    err[k] = 0;
    out[k] = from.points_[i];
    const double px = from.points_[i].x, py = from.points_[i].y;
    if (!usable || !std::isfinite(px) || !std::isfinite(py)) continue;
    track_point(
        next, win, search_start(px, py, max_level, guess, k), params,
        [&](int level, WindowValues& v) {
          if (i < from.cached_) {
            const std::size_t w = i * (kLevelCap + 1) + static_cast<std::size_t>(level);
            const std::int16_t* s = from.values_.data() + from.offset(i, level);
            v = {s, s + count, s + 2 * count};
            return Window{from.tensor_[4 * w], from.tensor_[4 * w + 1], from.tensor_[4 * w + 2], from.tensor_[4 * w + 3],
                          from.usable_[w] != 0};
          }
          v = {grey, gx, gy};
          return prepare_window(*from.prev_, level, win, px, py, params, grey, gx, gy, scratch);
        },
        out[k], status[k], err[k], scratch.grey, jval);
  }
}

CornerSelector::CornerSelector(const LkLimits& limits) : limits_(limits) {
  limits_.max_width = std::max(1, limits.max_width);
  limits_.max_height = std::max(1, limits.max_height);
  const std::size_t px = static_cast<std::size_t>(limits_.max_width) * static_cast<std::size_t>(limits_.max_height);
  der_.assign(2 * px, 0);
  score_.assign(px, 0);
  // No two candidates are 8-neighbours (ties go to the first): at most one per 2x2 block.
  cand_.assign(static_cast<std::size_t>((limits_.max_width + 1) / 2 + 1) *
                   static_cast<std::size_t>((limits_.max_height + 1) / 2 + 1),
               0);
}

int CornerSelector::select(GreyView grey, cv::Rect roi, GreyView mask, int max_count, double quality,
                           double min_distance_px, std::span<cv::Point2f> out) noexcept {
  const int want = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(std::max(0, max_count)), out.size()));
  if (want == 0 || grey.empty() || grey.width > limits_.max_width || grey.height > limits_.max_height) return 0;
  const Box r = Box::of(roi).clipped(grey.width, grey.height);
  if (r.empty()) return 0;
  const bool masked = !mask.empty();
  if (masked && (mask.width != roi.width || mask.height != roi.height)) return 0;
  auto allowed = [&](int x, int y) { return !masked || mask.at(x - roi.x, y - roi.y) != 0; };
  // Work only around the mask: scores on its bounding box + 1 (for the local
  // maximum test), Sobel on + 2, grey read on + 3, all clamped to the roi.
  Box m;
  if (masked) {
    for (int y = r.y0; y <= r.y1; ++y)
      for (int x = r.x0; x <= r.x1; ++x)
        if (allowed(x, y)) m = m.united(Box{x, y, x, y});
    if (m.empty()) return 0;
  } else {
    m = r;
  }
  auto clip_r = [&](Box b) {
    return Box{std::max(b.x0, r.x0), std::max(b.y0, r.y0), std::min(b.x1, r.x1), std::min(b.y1, r.y1)};
  };
  const Box sb = clip_r(m.grown(1)), db = clip_r(m.grown(2));
  const int dw = db.x1 - db.x0 + 1, sw = sb.x1 - sb.x0 + 1;
  for (int y = db.y0; y <= db.y1; ++y) {
    const std::uint8_t* ra = grey.row(std::max(y - 1, r.y0));
    const std::uint8_t* rb = grey.row(y);
    const std::uint8_t* rc = grey.row(std::min(y + 1, r.y1));
    std::int16_t* o = der_.data() + 2 * static_cast<std::size_t>((y - db.y0) * dw);
    for (int x = db.x0; x <= db.x1; ++x) {
      const int xm = std::max(x - 1, r.x0), xp = std::min(x + 1, r.x1);
      const int gx = ra[xp] - ra[xm] + rc[xp] - rc[xm] + 2 * (rb[xp] - rb[xm]);
      const int gy = rc[xm] - ra[xm] + rc[xp] - ra[xp] + 2 * (rc[x] - ra[x]);
      o[2 * (x - db.x0)] = static_cast<std::int16_t>(gx);
      o[2 * (x - db.x0) + 1] = static_cast<std::int16_t>(gy);
    }
  }
  // Minimum eigenvalue of the 3x3 structure tensor. Sums stay below 2^24 and
  // the discriminant below 2^53: exact in double up to the square root.
  auto der_at = [&](int x, int y, int c) {
    x = clampi(x, r.x0, r.x1), y = clampi(y, r.y0, r.y1);
    return static_cast<std::int32_t>(der_[2 * static_cast<std::size_t>((y - db.y0) * dw + (x - db.x0)) + static_cast<std::size_t>(c)]);
  };
  float best = 0;
  for (int y = sb.y0; y <= sb.y1; ++y) {
    float* so = score_.data() + static_cast<std::size_t>((y - sb.y0) * sw);
    for (int x = sb.x0; x <= sb.x1; ++x) {
      std::int32_t a = 0, b = 0, c = 0;
      for (int v = -1; v <= 1; ++v)
        for (int u = -1; u <= 1; ++u) {
          const std::int32_t gx = der_at(x + u, y + v, 0), gy = der_at(x + u, y + v, 1);
          a += gx * gx, b += gx * gy, c += gy * gy;
        }
      const double ad = a, bd = b, cd = c;
      const double e = 0.5 * ((ad + cd) - std::sqrt((ad - cd) * (ad - cd) + 4.0 * bd * bd));
      const float score = static_cast<float>(std::max(0.0, e));
      so[x - sb.x0] = score;
      if (m.contains(x, y, x, y) && allowed(x, y)) best = std::max(best, score);
    }
  }
  if (!(best > 0)) return 0;
  const double thresh = quality * static_cast<double>(best);
  auto score_at = [&](int x, int y) { return score_[static_cast<std::size_t>((y - sb.y0) * sw + (x - sb.x0))]; };
  std::size_t nc = 0;
  const int cx0 = std::max(m.x0, r.x0 + 1), cx1 = std::min(m.x1, r.x1 - 1);
  const int cy0 = std::max(m.y0, r.y0 + 1), cy1 = std::min(m.y1, r.y1 - 1);
  for (int y = cy0; y <= cy1; ++y)
    for (int x = cx0; x <= cx1; ++x) {
      const float s = score_at(x, y);
      if (!(static_cast<double>(s) > thresh) || !allowed(x, y)) continue;
      // A 3x3 maximum; of equal neighbours the first in row order.
      if (!(s > score_at(x - 1, y - 1) && s > score_at(x, y - 1) && s > score_at(x + 1, y - 1) && s > score_at(x - 1, y) &&
            s >= score_at(x + 1, y) && s >= score_at(x - 1, y + 1) && s >= score_at(x, y + 1) && s >= score_at(x + 1, y + 1)))
        continue;
      if (nc >= cand_.size()) break;
      cand_[nc++] = static_cast<std::uint32_t>((y - sb.y0) * sw + (x - sb.x0));
    }
  std::sort(cand_.begin(), cand_.begin() + static_cast<std::ptrdiff_t>(nc), [&](std::uint32_t p, std::uint32_t q) {
    const float sp = score_[p], sq = score_[q];
    return sp > sq || (sp == sq && p < q);
  });
  const double md2 = min_distance_px * min_distance_px;
  int taken = 0;
  for (std::size_t k = 0; k < nc && taken < want; ++k) {
    const int x = static_cast<int>(cand_[k]) % sw + sb.x0, y = static_cast<int>(cand_[k]) / sw + sb.y0;
    bool far = true;
    for (int j = 0; j < taken && far; ++j) {
      const double dx = out[static_cast<std::size_t>(j)].x - x, dy = out[static_cast<std::size_t>(j)].y - y;
      far = dx * dx + dy * dy >= md2;
    }
    if (far) out[static_cast<std::size_t>(taken++)] = cv::Point2f(static_cast<float>(x), static_cast<float>(y));
  }
  return taken;
}

}  // namespace boothscan::core
