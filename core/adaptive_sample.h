// core/adaptive_sample.h — stage 3 "sample" (DESIGN.md §3, paper §4.1): adaptive
// sampling by depth variation after Kim et al. 2006.
//
// The mask's bounding box is tiled with max_block_px squares, each the root
// of a quadtree. A block (its pixels x0..x0+s, y0..y0+s inclusive, so the
// far corners are its own) splits while s > min_block_px and either it
// straddles the silhouette (some but not all of its in-image pixels are in
// the mask) or the depth spread (max - min over its masked, valid pixels)
// exceeds tol = depth_tol_mm + depth_tol_mm_per_m * z_min_m. Each leaf's
// four corners that are in the mask with valid depth are samples. Corners
// shared by neighbouring leaves are emitted once.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <span>

#include "core/error.h"
#include "core/frame.h"
#include "core/limits.h"

namespace boothscan::core {

struct SampleParams {
  int min_block_px = 4;             // config: core.sample.min_block_px, >= 1
  int max_block_px = 32;            // config: core.sample.max_block_px, min * 2^k, <= 256
  double depth_tol_mm = 15.0;       // config: core.sample.depth_tolerance_mm
  double depth_tol_mm_per_m = 0.0;  // added per metre of depth (noise grows with z)
};

struct SampleStats {
  int samples = 0;  // points written
  int leaves = 0;   // quadtree leaves holding at least one mask pixel
};

// Built once; run() allocates nothing. Not thread-safe.
class AdaptiveSampler {
 public:
  explicit AdaptiveSampler(const Limits& limits);

  // Samples `depth` (mm) within `mask` (same size, non-zero = inside) into
  // `out`, in quadtree order, unique. Capacity is min(out.size(),
  // core.limits.max_samples). Errors: InvalidInput (sizes, params),
  // LimitExceeded (image over core.limits.max_width/max_height, or more
  // samples than the capacity: names core.limits.max_samples).
  Result<SampleStats> run(DepthView depth, GreyView mask, const SampleParams& params,
                          std::span<PixelPoint> out);

 private:
  struct Ctx;
  void visit(Ctx& c, int x0, int y0, int s) const;

  int max_width_;
  int max_height_;
  int max_samples_;
  cv::Mat stamp_;  // CV_32S: generation that last emitted the pixel
  std::uint32_t generation_ = 0;
};

}  // namespace boothscan::core
