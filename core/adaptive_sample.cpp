#include "core/adaptive_sample.h"

#include <algorithm>
#include <string>

namespace boothscan::core {

struct AdaptiveSampler::Ctx {
  DepthView depth;
  GreyView mask;
  const SampleParams* p;
  std::span<PixelPoint> out;
  int capacity;
  int count = 0;
  int leaves = 0;
  bool overflow = false;
  std::uint32_t gen;
  cv::Mat* stamp;
};

AdaptiveSampler::AdaptiveSampler(const Limits& limits)
    : max_width_(limits.max_width), max_height_(limits.max_height), max_samples_(limits.max_samples) {
  stamp_.create(max_height_, max_width_, CV_32SC1);
  stamp_.setTo(0);
}

void AdaptiveSampler::visit(Ctx& c, int x0, int y0, int s) const {
  if (c.overflow) return;
  const int w = c.depth.width, h = c.depth.height;
  const int x1 = std::min(x0 + s, w - 1), y1 = std::min(y0 + s, h - 1);
  int inside = 0, total = 0, lo = 65535, hi = 0;
  for (int y = y0; y <= y1; ++y) {
    const std::uint8_t* m = c.mask.row(y);
    const std::uint16_t* d = c.depth.row(y);
    for (int x = x0; x <= x1; ++x) {
      ++total;
      if (!m[x]) continue;
      ++inside;
      if (d[x] == 0) continue;
      lo = std::min(lo, static_cast<int>(d[x]));
      hi = std::max(hi, static_cast<int>(d[x]));
    }
  }
  if (inside == 0) return;
  if (s > c.p->min_block_px) {
    const bool straddles = inside < total;
    const double tol = c.p->depth_tol_mm + c.p->depth_tol_mm_per_m * (hi >= lo ? lo * 1e-3 : 0.0);
    if (straddles || (hi >= lo && hi - lo > tol)) {
      const int half = s / 2;
      visit(c, x0, y0, half);
      if (x0 + half < w) visit(c, x0 + half, y0, half);
      if (y0 + half < h) visit(c, x0, y0 + half, half);
      if (x0 + half < w && y0 + half < h) visit(c, x0 + half, y0 + half, half);
      return;
    }
  }
  ++c.leaves;
  const int cx[4] = {x0, x0 + s, x0, x0 + s}, cy[4] = {y0, y0, y0 + s, y0 + s};
  for (int i = 0; i < 4; ++i) {
    const int x = cx[i], y = cy[i];
    if (x >= w || y >= h || !c.mask.at(x, y) || c.depth.at(x, y) == 0) continue;
    auto& st = c.stamp->at<std::uint32_t>(y, x);
    if (st == c.gen) continue;
    st = c.gen;
    if (c.count >= c.capacity) {
      c.overflow = true;
      return;
    }
    c.out[static_cast<std::size_t>(c.count++)] = PixelPoint{x, y};
  }
}

Result<SampleStats> AdaptiveSampler::run(DepthView depth, GreyView mask, const SampleParams& p,
                                         std::span<PixelPoint> out) {
  if (depth.empty()) return fail(Errc::InvalidInput, "sample: empty depth image");
  if (depth.width > max_width_ || depth.height > max_height_)
    return fail(Errc::LimitExceeded, "sample: depth " + std::to_string(depth.width) + "x" +
                                         std::to_string(depth.height) + " exceeds " +
                                         std::to_string(max_width_) + "x" + std::to_string(max_height_) +
                                         " (core.limits.max_width/max_height)");
  if (mask.width != depth.width || mask.height != depth.height || mask.data == nullptr)
    return fail(Errc::InvalidInput, "sample: mask size differs from depth");
  bool pow2 = p.min_block_px >= 1 && p.max_block_px >= p.min_block_px && p.max_block_px <= 256;
  for (int s = p.max_block_px; pow2 && s > p.min_block_px; s /= 2) pow2 = s % 2 == 0;
  if (!pow2 || p.depth_tol_mm < 0 || p.depth_tol_mm_per_m < 0)
    return fail(Errc::InvalidInput,
                "sample: need max_block_px = min_block_px * 2^k <= 256 and tolerances >= 0 (core.sample)");

  const int w = depth.width, h = depth.height;
  int bx0 = w, by0 = h, bx1 = -1, by1 = -1;
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* m = mask.row(y);
    for (int x = 0; x < w; ++x)
      if (m[x]) {
        bx0 = std::min(bx0, x);
        bx1 = std::max(bx1, x);
        by0 = std::min(by0, y);
        by1 = y;
      }
  }
  SampleStats stats;
  if (bx1 < 0) return stats;

  if (++generation_ == 0) {  // wrapped: old stamps could collide
    stamp_.setTo(0);
    generation_ = 1;
  }
  Ctx c{depth, mask, &p, out, std::min(static_cast<int>(out.size()), max_samples_)};
  c.gen = generation_;
  c.stamp = &stamp_;
  for (int y = by0; y <= by1 && !c.overflow; y += p.max_block_px)
    for (int x = bx0; x <= bx1 && !c.overflow; x += p.max_block_px) visit(c, x, y, p.max_block_px);
  if (c.overflow)
    return fail(Errc::LimitExceeded, "sample: more than " + std::to_string(c.capacity) +
                                         " samples (core.limits.max_samples)");
  stats.samples = c.count;
  stats.leaves = c.leaves;
  return stats;
}

}  // namespace boothscan::core
