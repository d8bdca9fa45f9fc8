#include "core/depth_filter.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstring>
#include <string>

namespace boothscan::core {

namespace {

// True when a pixel within `reach` (Chebyshev) of (x, y) has no depth.
bool empty_within(const cv::Mat& depth, int x, int y, int reach) {
  const int x0 = std::max(0, x - reach), x1 = std::min(depth.cols - 1, x + reach);
  const int y0 = std::max(0, y - reach), y1 = std::min(depth.rows - 1, y + reach);
  for (int yy = y0; yy <= y1; ++yy) {
    const auto* row = depth.ptr<std::uint16_t>(yy);
    for (int xx = x0; xx <= x1; ++xx)
      if (row[xx] == 0) return true;
  }
  return false;
}

// Zeroes a CV_8U image row by row: Mat::setTo converts its Scalar through a
// heap-allocated Mat, and a warm run must not allocate.
void clear_mask(cv::Mat& mask) {
  for (int y = 0; y < mask.rows; ++y) std::memset(mask.ptr(y), 0, static_cast<std::size_t>(mask.cols));
}

// True when a pixel of the 3x3 around (x, y) in `mask` (CV_8U) equals `mark`.
bool marked_beside(const cv::Mat& mask, int x, int y, std::uint8_t mark) {
  const int x0 = std::max(0, x - 1), x1 = std::min(mask.cols - 1, x + 1);
  for (int yy = std::max(0, y - 1); yy <= std::min(mask.rows - 1, y + 1); ++yy) {
    const auto* row = mask.ptr<std::uint8_t>(yy);
    for (int xx = x0; xx <= x1; ++xx)
      if (row[xx] == mark) return true;
  }
  return false;
}

constexpr int kMaxClosePx = 15;

// Fills `kernel` (top-left k x k) with a disc of diameter k.
void make_disc(cv::Mat& kernel, int k) {
  const double r = k / 2.0;
  for (int y = 0; y < k; ++y) {
    auto* row = kernel.ptr<std::uint8_t>(y);
    for (int x = 0; x < k; ++x) {
      const double dx = x + 0.5 - r, dy = y + 0.5 - r;
      row[x] = (dx * dx + dy * dy <= r * r + 0.25) ? 1 : 0;
    }
  }
}

// First x' in [x, end) with p[x'] != 0 (end if none), eight bytes at a time.
int find_nonzero(const std::uint8_t* p, int x, int end) {
  for (std::uint64_t word; x + 8 <= end; x += 8) {
    std::memcpy(&word, p + x, sizeof word);
    if (word != 0) break;
  }
  while (x < end && p[x] == 0) ++x;
  return x;
}

// First x' in [x, end) with p[x'] == 0 in a 0/255 mask (end if none).
int find_zero(const std::uint8_t* p, int x, int end) {
  for (std::uint64_t word; x + 8 <= end; x += 8) {
    std::memcpy(&word, p + x, sizeof word);
    if (word != ~std::uint64_t{0}) break;
  }
  while (x < end && p[x] != 0) ++x;
  return x;
}

// Marks in `outside` every zero pixel of `valid` 4-connected to the border
// through zero pixels: such pixels belong to the background or to a notch of
// the outline, never to a hole, so the closing must not fill them.
//
// Run by run (the background is most of the image, and a pixel-by-pixel
// flood was the filter's largest cost): a maximal run of zero pixels in a
// row is marked whole when first reached, so a run is always either wholly
// marked or not at all; the stack holds one entry per run, its left end, and
// on popping it the run ends where the zero pixels stop. Every pixel is in
// at most one run: the stack's capacity of w*h never grows.
void mark_outside(const cv::Mat& valid, cv::Mat& outside, std::vector<std::int32_t>& stack) {
  const int w = valid.cols, h = valid.rows;
  clear_mask(outside);
  stack.clear();
  // Marks the unmarked run of zero pixels through (x, y); returns its right end.
  auto push_run = [&](int x, int y, const std::uint8_t* v, std::uint8_t* o) {
    int xl = x;
    while (xl > 0 && v[xl - 1] == 0) --xl;
    const int xr = find_nonzero(v, x + 1, w) - 1;
    std::memset(o + xl, 1, static_cast<std::size_t>(xr - xl + 1));
    stack.push_back(y * w + xl);
    return xr;
  };
  // Pushes every unmarked zero run of row y meeting [xl, xr].
  auto scan_row = [&](int y, int xl, int xr) {
    const auto* v = valid.ptr<std::uint8_t>(y);
    auto* o = outside.ptr<std::uint8_t>(y);
    for (int x = xl; x <= xr;) {
      if (v[x] != 0) {
        x = find_zero(v, x + 1, xr + 1);
        continue;
      }
      const int run_end = o[x] == 0 ? push_run(x, y, v, o) : find_nonzero(v, x + 1, xr + 1) - 1;
      x = run_end + 2;  // run_end + 1 is not zero (or past the range)
    }
  };
  scan_row(0, 0, w - 1);
  if (h > 1) scan_row(h - 1, 0, w - 1);
  for (int y = 1; y + 1 < h; ++y) {
    scan_row(y, 0, 0);
    scan_row(y, w - 1, w - 1);
  }
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    const int y = i / w, xl = i % w;
    const int xr = find_nonzero(valid.ptr<std::uint8_t>(y), xl + 1, w) - 1;
    if (y > 0) scan_row(y - 1, xl, xr);
    if (y + 1 < h) scan_row(y + 1, xl, xr);
  }
}

}  // namespace

DepthFilter::DepthFilter(const Limits& limits)
    : max_width_(limits.max_width), max_height_(limits.max_height) {
  gated_.create(max_height_, max_width_, CV_16UC1);
  median_.create(max_height_, max_width_, CV_16UC1);
  valid_.create(max_height_, max_width_, CV_8UC1);
  closed_.create(max_height_, max_width_, CV_8UC1);
  outside_.create(max_height_, max_width_, CV_8UC1);
  kernel_.create(kMaxClosePx, kMaxClosePx, CV_8UC1);
  stack_.reserve(static_cast<std::size_t>(max_width_) * static_cast<std::size_t>(max_height_));
}

Result<DepthFilterStats> DepthFilter::run(DepthView in, DepthMutView out, const DepthFilterParams& p,
                                          GreyView bad_pixels) {
  if (in.empty()) return fail(Errc::InvalidInput, "filter: empty depth image");
  if (in.width > max_width_ || in.height > max_height_)
    return fail(Errc::LimitExceeded, "filter: depth " + std::to_string(in.width) + "x" +
                                         std::to_string(in.height) + " exceeds " +
                                         std::to_string(max_width_) + "x" + std::to_string(max_height_) +
                                         " (core.limits.max_width/max_height)");
  if (out.width != in.width || out.height != in.height || out.data == nullptr)
    return fail(Errc::InvalidInput, "filter: output size differs from input");
  if (!bad_pixels.empty() && (bad_pixels.width != in.width || bad_pixels.height != in.height))
    return fail(Errc::InvalidInput, "filter: bad-pixel mask size differs from depth");
  if (p.near_mm < 0 || p.far_mm <= p.near_mm || p.far_mm > 65535)
    return fail(Errc::InvalidInput, "filter: need 0 <= near_mm < far_mm <= 65535 (core.filter)");
  if (p.median_px != 1 && p.median_px != 3 && p.median_px != 5)
    return fail(Errc::InvalidInput, "filter: median_px must be 1, 3 or 5");
  if (p.close_px < 1 || p.close_px > kMaxClosePx || p.close_px % 2 == 0)
    return fail(Errc::InvalidInput, "filter: close_px must be odd in 1..15");

  try {
    const int w = in.width, h = in.height;
    const cv::Rect roi(0, 0, w, h);
    cv::Mat gated = gated_(roi), median = median_(roi), valid = valid_(roi), closed = closed_(roi),
            outside = outside_(roi);
    DepthFilterStats stats;

    for (int y = 0; y < h; ++y) {
      const std::uint16_t* src = in.row(y);
      const std::uint8_t* bad = bad_pixels.empty() ? nullptr : bad_pixels.row(y);
      auto* dst = gated.ptr<std::uint16_t>(y);
      // Without branches (the outline makes them unpredictable): d outside
      // [near, far] is one unsigned comparison.
      const auto near = static_cast<unsigned>(p.near_mm), span = static_cast<unsigned>(p.far_mm - p.near_mm);
      int gated_px = 0, bad_px = 0;
      for (int x = 0; x < w; ++x) {
        const unsigned d = src[x];
        const bool out_of_range = d != 0 && d - near > span;
        const bool is_bad = d != 0 && !out_of_range && bad != nullptr && bad[x] != 0;
        gated_px += out_of_range;
        bad_px += is_bad;
        dst[x] = out_of_range || is_bad ? 0 : static_cast<std::uint16_t>(d);
      }
      stats.gated_px += gated_px;
      stats.bad_px += bad_px;
    }

    // Flying pixels: at a depth edge a sensor mixes the two surfaces into
    // values between them, a line of pixels that agree with neither side.
    // The median cannot tell such a line from an edge, and with a wall behind
    // the person the mixed values pass the background test and make the
    // outline look like a curtain. A pixel lying between its neighbours'
    // depths is dropped unless enough of them agree with it.
    //
    // A run of mixed pixels two deep shields its outer pixel: its nearer
    // side is an inner mixed pixel that agrees with it, or a lost pixel with
    // a mixed one past it (wall booth, no-occlusion seed 13: (312, 323) at
    // 2.557 m beside 2.590 and 2.544 m, the shoulder at 2.17 m two pixels
    // away). Once the first pass has dropped the inner ones, a second sees
    // the body past the gap; it drops body-wall mixes only (see
    // flying_wall_gap_mm), so edges between body parts are tested once.
    // `valid` is scratch until the median: the pass (1, 2, ...) that dropped
    // each pixel at a body-wall gap.
    if (p.flying_min_neighbours > 0) clear_mask(valid);
    int wall_drops = 1;  // at body-wall gaps in the pass before: none, and the next has nothing to do
    for (int pass = 0; pass < std::max(p.flying_wall_passes, 1) && p.flying_min_neighbours > 0 && wall_drops > 0;
         ++pass) {
      wall_drops = 0;
      gated.copyTo(median);  // scratch (same size and type, no allocation): the values before rejection
      // A spike matters where a median window that holds it also holds an
      // empty pixel: within 2 x the median's radius of one.
      const int spike_reach = 2 * (p.median_px / 2);
      // Neighbour q of a pixel of depth d: agrees (|q - d| <= tol), is nearer
      // (q < d - tol) or is farther (q > d + tol, or no depth).
      for (int y = 0; y < h; ++y) {
        const auto* row = median.ptr<std::uint16_t>(y);
        const auto* up = y > 0 ? median.ptr<std::uint16_t>(y - 1) : nullptr;
        const auto* down = y + 1 < h ? median.ptr<std::uint16_t>(y + 1) : nullptr;
        auto* dst = gated.ptr<std::uint16_t>(y);
        for (int x = 0; x < w; ++x) {
          const int d = row[x];
          if (d == 0) continue;
          // Only a pixel beside one the pass before dropped at a body-wall gap
          // can answer differently now (`valid` holds those drops).
          if (pass > 0 && !marked_beside(valid, x, y, static_cast<std::uint8_t>(pass))) continue;
          const int tol = std::max(p.flying_tol_mm, d * p.flying_tol_per_mille / 1000);
          int agree = 0, nearer = 0, farther = 0;
          // Where the sensor lost a neighbour, the pixel past it in the same
          // direction may show the nearer surface: the edge between a leg and
          // a wall often has its mixed pixel one lost pixel away from the leg
          // (arm-across with wall and floor, seed 1: (294, 277) at 2.747 m
          // between the leg at 2.15 m and the wall at 3.2 m had one agreeing
          // mixed neighbour and no nearer one, and became a silhouette vertex
          // 0.6 m behind the body). That surface counts as nearer only when
          // the pixel lies well between it and the farthest neighbour seen,
          // at least a quarter of the gap from each: a flank pixel beside a
          // lost row under an arm (2.18 m, the arm 2.04 m two pixels up, the
          // wall 3.19 m) is the body's, not a mix. And only across a gap
          // wider than an arm stands in front of the body (a body against a
          // wall, flying_wall_gap_mm): between forearm and torso, dropping
          // such pixels moved where the hole's loop could reach (side-step
          // seeds 4 and 5 lost the far upper arm's hidden part, 96 -> 67 and
          // 90 -> 55 % completeness).
          int past_near = 0, far_max = 0, near_min = 0;
          auto look = [&](int q, int dx, int dy) {
            if (q == 0) {
              ++farther;
              const int x2 = x + 2 * dx, y2 = y + 2 * dy;
              if (x2 >= 0 && x2 < w && y2 >= 0 && y2 < h) {
                const int q2 = median.at<std::uint16_t>(y2, x2);
                if (q2 != 0 && q2 < d - tol && (past_near == 0 || q2 < past_near)) past_near = q2;
              }
            } else if (q < d - tol) {
              ++nearer;
              if (near_min == 0 || q < near_min) near_min = q;
            } else if (q > d + tol) {
              ++farther;
              far_max = std::max(far_max, q);
            } else {
              ++agree;
            }
          };
          const int x0 = std::max(0, x - 1), x1 = std::min(w - 1, x + 1);
          if (up)
            for (int xx = x0; xx <= x1; ++xx) look(up[xx], xx - x, -1);
          if (down)
            for (int xx = x0; xx <= x1; ++xx) look(down[xx], xx - x, 1);
          if (x > 0) look(row[x - 1], -1, 0);
          if (x + 1 < w) look(row[x + 1], 1, 0);
          const int gap = far_max - past_near;
          if (nearer == 0 && past_near != 0 && far_max != 0 && gap >= p.flying_wall_gap_mm && 4 * (d - past_near) >= gap &&
              4 * (far_max - d) >= gap)
            ++nearer;
          const int nearest = near_min != 0 && (past_near == 0 || near_min < past_near) ? near_min : past_near;
          const bool wall_gap = nearest != 0 && std::max(far_max, d) - nearest >= p.flying_wall_gap_mm;
          if (pass > 0 && !wall_gap) continue;
          // Only a value between two surfaces (neighbours both nearer and
          // farther, "no depth" counting as far) is a mixed pixel; a lone
          // dip on a surface is the median's.
          //
          // A value far from both sides (a neighbour flying_wide_gap_mm
          // nearer and one as much farther) is a mix of two surfaces even
          // when a neighbour or two agree: sensors leave short runs of mixed
          // pixels at a body-wall edge, and the middle one of three agrees
          // with two (wall booth, no-occlusion seed 5: (352, 161) at 2.809 m
          // beside 2.793 and 2.822 m, between the shoulder at 2.17 m and the
          // wall at 3.2 m, a silhouette vertex 0.6 m behind the body).
          int need = p.flying_min_neighbours;
          // Only across a body-wall gap (flying_wall_gap_mm), for the reason
          // above: side-step seed 1's onset moved 7 -> 10 frames when mixed
          // pixels between forearm and torso went too.
          if (near_min != 0 && far_max != 0 && d - near_min >= p.flying_wide_gap_mm &&
              far_max - d >= p.flying_wide_gap_mm && far_max - near_min >= p.flying_wall_gap_mm)
            need = std::max(need, p.flying_wide_min_neighbours);
          const bool flying = agree < need && nearer > 0 && farther > 0;
          // A lone spike in front of every neighbour, near the outline.
          // Inside the body the median replaces it, but an outline pixel's
          // 5x5 window holds up to 12 empty pixels, which sort first, and its
          // median is then the smallest depth left: the spike. arm-across
          // seed 1: a stuck pixel at 1.21 m just outside the body became the
          // depth of the outline pixel next to it, and a silhouette vertex
          // stood 0.96 m in front of the body (a streak across the kiosk
          // preview); seed 13: two stuck pixels one and two pixels inside the
          // outline did the same.
          const bool spike = !flying && agree == 0 && nearer == 0 && empty_within(median, x, y, spike_reach);
          if (!flying && !spike) continue;
          dst[x] = 0;
          ++(flying ? stats.flying_px : stats.spike_px);
          if (wall_gap) {
            valid.ptr<std::uint8_t>(y)[x] = static_cast<std::uint8_t>(pass + 1);
            ++wall_drops;
          }
        }
      }
    }

    if (p.median_px > 1)
      cv::medianBlur(gated, median, p.median_px);
    else
      gated.copyTo(median);

    // The median may turn a 0 into a value at concave corners of the
    // outline; filling is the closing's job, so it is held to the gated set.
    for (int y = 0; y < h; ++y) {
      const auto* g = gated.ptr<std::uint16_t>(y);
      auto* m = median.ptr<std::uint16_t>(y);
      auto* v = valid.ptr<std::uint8_t>(y);
      int dropped = 0;
      for (int x = 0; x < w; ++x) {
        const std::uint16_t mv = g[x] != 0 ? m[x] : 0;
        dropped += g[x] != 0 && mv == 0;
        m[x] = mv;
        v[x] = mv != 0 ? 255 : 0;
      }
      stats.median_dropped_px += dropped;
    }

    const int r = p.close_px / 2;
    if (r > 0) {
      make_disc(kernel_, p.close_px);
      // Isolated: `valid` views a buffer of the largest size, and beyond the
      // view it holds what a larger capture left.
      cv::morphologyEx(valid, closed, cv::MORPH_CLOSE, kernel_(cv::Rect(0, 0, p.close_px, p.close_px)),
                       cv::Point(-1, -1), 1, cv::BORDER_CONSTANT | cv::BORDER_ISOLATED, cv::Scalar(0));
      mark_outside(valid, outside, stack_);
    }

    for (int y = 0; y < h; ++y) {
      const auto* m = median.ptr<std::uint16_t>(y);
      const auto* c = closed.ptr<std::uint8_t>(y);
      const auto* o = outside.ptr<std::uint8_t>(y);
      std::uint16_t* dst = out.row(y);
      std::memcpy(dst, m, static_cast<std::size_t>(w) * sizeof(std::uint16_t));
      if (r == 0) continue;
      // Hole pixels lie in the closing: skip the runs outside it (most of an
      // open booth's image) eight pixels at a time.
      for (int x = find_nonzero(c, 0, w); x < w; x = find_nonzero(c, x + 1, w)) {
        if (m[x] != 0 || o[x] != 0) continue;
        // A hole pixel: take the valid neighbours' mean when they agree.
        int lo = 65535, hi = 0, n = 0;
        long sum = 0;
        for (int yy = std::max(0, y - r); yy <= std::min(h - 1, y + r); ++yy) {
          const auto* mr = median.ptr<std::uint16_t>(yy);
          for (int xx = std::max(0, x - r); xx <= std::min(w - 1, x + r); ++xx) {
            const int d = mr[xx];
            if (d == 0) continue;
            lo = std::min(lo, d);
            hi = std::max(hi, d);
            sum += d;
            ++n;
          }
        }
        if (n > 0 && hi - lo <= p.fill_max_step_mm) {
          dst[x] = static_cast<std::uint16_t>((sum + n / 2) / n);
          ++stats.filled_px;
        } else {
          dst[x] = 0;
        }
      }
    }
    return stats;
  } catch (const cv::Exception& e) {
    return fail(Errc::Internal, std::string("filter: OpenCV: ") + e.what());
  }
}

}  // namespace boothscan::core
