// core/segment.h — stage 2 "segment" (DESIGN.md §3): the person mask.
//
// With an empty-booth background depth frame, foreground is a valid pixel
// nearer than the background by more than tol(z) = max(bg_tol_min_mm,
// bg_tol_mm_per_m2 * z_m^2) (z the background depth; the quadratic term is a
// time-of-flight / structured-light noise model); a background pixel with no
// data counts as infinitely far. Without one, the dominant floor plane is
// found by RANSAC over 3D points lifted from the lower part of the image
// (deterministic seed, normals constrained to within floor_max_tilt_deg of
// the camera's up axis -y, then a least-squares refit) and every pixel less
// than floor_tol_mm above it is dropped. In both cases depth beyond far_mm is
// dropped, then the 8-connected components are labelled; components of at
// least min_component_px are counted (several people can be reported) and
// the largest one is the mask. Everything else (islands) is removed.
#pragma once

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <vector>

#include "core/error.h"
#include "core/frame.h"
#include "core/limits.h"

namespace boothscan::core {

struct SegmentParams {
  int far_mm = 3000;                 // config: core.segment.far_mm
  double bg_tol_min_mm = 30.0;       // config: core.segment.background_tolerance_mm
  double bg_tol_mm_per_m2 = 10.0;    // the tolerance is at least this times the background's z^2
  int min_component_px = 400;        // a smaller component is no person
  // Floor removal (used only without a background frame).
  bool remove_floor = true;
  double floor_search_fraction = 0.5;  // lower fraction of the rows the fit samples
  int floor_fit_points = 4096;         // at most this many points (grid-subsampled), <= 4096
  int floor_iterations = 200;          // RANSAC hypotheses
  double floor_tol_mm = 25.0;          // inlier distance, and the height kept above the plane
  double floor_max_tilt_deg = 50.0;    // normal vs the camera's up axis (0,-1,0)
  double floor_min_inlier_fraction = 0.15;  // of the fitted points, for a plane to count
  std::uint32_t seed = 0x9e3779b9u;
};

// A plane n.X + d = 0 in the depth camera frame, X in millimetres, n unit and
// oriented toward the camera (d > 0: the camera is on the positive side).
struct Plane {
  double nx = 0, ny = 0, nz = 0, d_mm = 0;
};

struct SegmentStats {
  static constexpr int kMaxReported = 8;
  bool used_background = false;
  bool floor_removed = false;
  Plane floor;                 // valid when floor_removed
  int floor_inliers = 0;       // of the fitted points
  int floor_fit_points = 0;    // points the fit used
  int floor_removed_px = 0;    // pixels dropped as floor
  int components = 0;          // components with area >= min_component_px
  std::array<int, kMaxReported> component_areas_px{};  // largest first
  int kept_area_px = 0;        // area of the mask (largest component), 0 if none
};

// Built once; run() allocates nothing in this code (OpenCV's connected
// components may allocate internally). Not thread-safe.
class Segmenter {
 public:
  explicit Segmenter(const Limits& limits);

  // `depth` filtered depth (mm); `background` may be empty, else same size.
  // `mask` (same size) receives 255 on the person, 0 elsewhere. An empty
  // scene is not an error: kept_area_px is 0 and the mask all zero.
  // `intrinsics` are needed for floor removal (checked only when used).
  // Errors: InvalidInput, LimitExceeded (core.limits.max_width/max_height),
  // Internal (OpenCV exception).
  Result<SegmentStats> run(DepthView depth, DepthView background, const Intrinsics& intrinsics,
                           GreyMutView mask, const SegmentParams& params);

 private:
  struct Point3f {
    float x, y, z;
  };
  bool fit_floor(DepthView depth, const Intrinsics& k, const SegmentParams& p, SegmentStats& stats);

  int max_width_;
  int max_height_;
  cv::Mat candidates_;  // CV_8U 0/255
  cv::Mat labels_;      // CV_32S
  cv::Mat cc_stats_;    // CV_32S, rows = labels (OpenCV sizes it)
  cv::Mat centroids_;   // CV_64F
  std::vector<Point3f> fit_;
  std::vector<std::uint8_t> inlier_;
};

}  // namespace boothscan::core
