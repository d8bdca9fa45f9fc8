// core/silhouette.h — stage 4 "silhouette" (DESIGN.md §3, paper §4.2, §5.1):
// the constraint polygons for the triangulation.
//
// Outer and inner contours of the mask (cv::findContours, RETR_CCOMP,
// CHAIN_APPROX_NONE: the chain of boundary pixels, 8-connected foreground)
// are smoothed along the closed chain with a Gaussian of smooth_sigma_px,
// resampled at a uniform arc-length spacing close to step_px, and rounded
// to integer pixels (the triangulation's predicates are exact on integers).
// Consecutive duplicates are dropped. The result is checked with exact
// integer predicates: no two segments of any contours cross or touch except
// consecutive ones at their shared vertex, and no segment folds back on its
// predecessor. A self-conflict is repaired by removing a vertex; a conflict
// between two contours drops the smaller one; a contour left with fewer
// than 3 points or zero area is dropped.
//
// Orientation: with x right and y down, outer contours have positive
// shoelace area (sum x_i*y_{i+1} - x_{i+1}*y_i > 0), inner ones negative.
#pragma once

#include <opencv2/core.hpp>

#include <span>
#include <vector>

#include "core/adaptive_sample.h"
#include "core/error.h"
#include "core/frame.h"
#include "core/limits.h"

namespace boothscan::core {

struct ContourRange {
  int begin = 0;  // index of the first point in SilhouettePolygons::points
  int count = 0;  // >= 3; the contour closes from the last point to the first
  bool outer = true;
};

// A read-only view of the polygons; valid until the producer's next run().
struct SilhouettePolygons {
  std::span<const PixelPoint> points;
  std::span<const ContourRange> contours;
};

struct SilhouetteParams {
  double smooth_sigma_px = 1.0;  // 0 (off) .. 4
  double step_px = 4.0;          // config: core.silhouette.resample_px, 1 .. 16
};

struct SilhouetteStats {
  int outer = 0;              // outer contours kept
  int inner = 0;              // inner contours (holes) kept
  int points = 0;             // points over all kept contours
  int dropped_contours = 0;   // degenerate or in conflict with another contour
  int removed_vertices = 0;   // removed to keep a contour simple
};

// Built once; run() allocates nothing in this code (cv::findContours
// allocates its chain internally). Not thread-safe.
class SilhouetteExtractor {
 public:
  explicit SilhouetteExtractor(const Limits& limits);

  // `mask`: non-zero = inside. Errors: InvalidInput (empty mask, params),
  // LimitExceeded (mask over core.limits.max_width/max_height; more points
  // than core.limits.max_contour_points), Internal (OpenCV exception).
  Result<SilhouetteStats> run(GreyView mask, const SilhouetteParams& params);
  SilhouettePolygons polygons() const noexcept { return {points_, ranges_}; }

 private:
  bool append_contour(const std::vector<cv::Point>& chain, bool outer, const SilhouetteParams& p);
  int repair();  // returns vertices removed; drops contours as described

  int max_width_;
  int max_height_;
  int max_points_;
  std::vector<std::vector<cv::Point>> chains_;
  std::vector<cv::Vec4i> hierarchy_;
  std::vector<float> sx_, sy_;  // smoothed chain
  std::vector<PixelPoint> points_;
  std::vector<ContourRange> ranges_;
  struct Seg {
    int xmin, xmax, contour, index;
  };
  std::vector<Seg> segs_;
  int dropped_ = 0;
  bool overflow_ = false;
};

struct SampleFilterParams {
  double min_distance_px = 1.0;  // > 0
};

// Keeps the samples strictly inside the polygon region (inside an outer
// contour and not inside a hole, by the even-odd rule) and at least
// min_distance_px from every constraint segment, as the constrained
// triangulation requires. Built once; run() allocates nothing.
class SampleFilter {
 public:
  explicit SampleFilter(const Limits& limits);

  // Compacts `samples` in place (order kept); returns how many remain.
  // Errors: InvalidInput (params), LimitExceeded (core.limits.max_contour_points:
  // polygons too long for the row index).
  Result<int> run(const SilhouettePolygons& polygons, std::span<PixelPoint> samples,
                  const SampleFilterParams& params = {});

 private:
  static constexpr int kBand = 8;  // rows per band of the segment index
  int max_height_;
  std::vector<int> band_start_;
  std::vector<int> band_items_;  // segment = index of its first point in polygons.points
};

}  // namespace boothscan::core
