// core/depth_filter.h — stage 1 "filter" (DESIGN.md §3, paper §3): range gate,
// static bad-pixel mask, 5x5 median, and a morphological closing that
// restores dropped pixels inside the body without growing the silhouette.
//
// Contract of the fill: a pixel that is 0 after gate + median becomes
// non-zero only if (a) it lies in the binary closing of the valid set,
// (b) it is not connected (4-neighbourhood, through zero pixels) to the image
// border, i.e. it is in a hole, not in a notch of the outline, and (c) the
// valid pixels of its (2r+1)^2 window agree within fill_max_step_mm (so a
// shadow gap between the person and the wall is not bridged). Its value is
// the mean of those valid pixels. Hence the non-zero set after the filter is
// a subset of the closing of the valid set after the median, which itself is
// a subset of the gated input's valid set (the median never adds pixels).
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

#include "core/error.h"
#include "core/frame.h"
#include "core/limits.h"

namespace boothscan::core {

struct DepthFilterParams {
  int near_mm = 300;            // config: core.filter.near_mm; depth < near -> 0
  int far_mm = 4000;            // config: core.filter.far_mm; depth > far -> 0
  int median_px = 5;            // 1 (off), 3 or 5: cv::medianBlur aperture on CV_16U
  int close_px = 5;             // odd, 1 (off) .. 15: closing disc diameter
  int fill_max_step_mm = 60;    // window depth spread above which a hole pixel stays 0
  // Flying-pixel rejection before the median: a pixel with fewer than
  // flying_min_neighbours of its 8 neighbours within tol = max(flying_tol_mm,
  // depth * flying_tol_per_mille / 1000) of its depth, and with neighbours
  // both nearer and farther than that (no depth counts as farther; see
  // flying_wall_gap_mm for what lies past a lost neighbour), is set to 0; so
  // is a lone spike near the outline: none of its 8 neighbours within tol or
  // nearer, and an empty pixel within twice the median's radius, where an
  // outline pixel's median would take its value (flying_min_neighbours 0 =
  // both off).
  int flying_min_neighbours = 2;
  int flying_tol_mm = 30;
  int flying_tol_per_mille = 15;
  // Between a body and a wall (its nearest and farthest neighbours at least
  // flying_wall_gap_mm apart; an arm stands nearer the body than that): a
  // pixel with a neighbour at least flying_wide_gap_mm nearer and one at
  // least as much farther needs flying_wide_min_neighbours agreeing ones, and
  // a nearer pixel past a lost neighbour counts as nearer when the pixel lies
  // at least a quarter of the way from it to the farthest neighbour.
  int flying_wide_gap_mm = 100;
  int flying_wide_min_neighbours = 3;
  int flying_wall_gap_mm = 300;
  // Passes of the rejection; after the first, only over body-wall gaps (a
  // run of mixed pixels two deep shields its outer one the first time).
  int flying_wall_passes = 2;
};

struct DepthFilterStats {
  int gated_px = 0;           // set to 0 by the range gate
  int bad_px = 0;             // set to 0 by the bad-pixel mask
  int flying_px = 0;          // set to 0 as flying (mixed) pixels
  int spike_px = 0;           // set to 0 as lone spikes near the outline (no neighbour agrees or is nearer)
  int median_dropped_px = 0;  // valid after gating, 0 after the median (salt, thin spurs)
  int filled_px = 0;          // restored by the closing
};

// Built once; run() allocates nothing in this code (scratch is sized from
// Limits at construction; OpenCV's morphology may allocate internally).
// Not thread-safe: one instance per worker.
class DepthFilter {
 public:
  explicit DepthFilter(const Limits& limits);

  // Filters `in` into `out` (same size; may alias `in`). `bad_pixels`, when
  // not empty, has the size of `in`; non-zero marks a pixel to drop.
  // Errors: InvalidInput (empty or mismatched images, bad params),
  // LimitExceeded (image larger than core.limits.max_width/max_height),
  // Internal (an OpenCV exception).
  Result<DepthFilterStats> run(DepthView in, DepthMutView out, const DepthFilterParams& params,
                               GreyView bad_pixels = {});

 private:
  int max_width_;
  int max_height_;
  cv::Mat gated_;    // CV_16U
  cv::Mat median_;   // CV_16U
  cv::Mat valid_;    // CV_8U 0/255
  cv::Mat closed_;   // CV_8U 0/255
  cv::Mat outside_;  // CV_8U: 1 = zero pixel connected to the border
  cv::Mat kernel_;   // CV_8U, 15x15, the disc lives in its top-left corner
  std::vector<std::int32_t> stack_;  // flood-fill stack, capacity width*height
};

}  // namespace boothscan::core
