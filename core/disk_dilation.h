// core/disk_dilation.h — binary dilation by a disk-like structuring element,
// in fixed memory, blind to whatever lies around the image it is given.
//
// Why not cv::dilate: for a non-rectangular element OpenCV visits every
// element pixel for every image pixel (sway compensation's 49 x 49 ring took
// about 2 ms per hole); here each image row keeps the distance to its
// nearest set pixel, and a pixel is set when some row within the element's
// reach has one within that row's half-width: one comparison per element
// row. And cv::dilate on a view of a larger buffer reads the buffer beyond
// the view's edge (unless told BORDER_ISOLATED), so a result could depend on
// what an earlier hole, or an earlier capture, left there.
#pragma once

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "core/error.h"

namespace boothscan::core {

class DiskDilation {
 public:
  // Scratch for images up to max_width x max_height (allocated here).
  DiskDilation(int max_width, int max_height);

  // dst = 255 where `element`, anchored at its centre, covers a non-zero
  // pixel of `src`, else 0. Pixels outside src count as zero. For src of 0
  // and 255 only, this equals cv::dilate(src, dst, element, {-1, -1}, 1,
  // cv::BORDER_CONSTANT | cv::BORDER_ISOLATED).
  // Preconditions: src and dst CV_8U, the same size, not the same pixels.
  // Errors: InvalidInput (types, sizes, an even-sized element, or a row of
  // the element that is not one run centred on its middle column, as rows
  // of MORPH_ELLIPSE, MORPH_RECT and MORPH_CROSS elements are),
  // LimitExceeded (src beyond the maximum). Allocates nothing.
  Result<void> run(const cv::Mat& src, cv::Mat& dst, const cv::Mat& element);

 private:
  int max_width_, max_height_;
  std::vector<std::uint16_t> dist_;  // per pixel: distance to the nearest set pixel of its row (saturated)
  std::vector<int> half_;            // per element row: half-width of its run, -1 for an empty row
};

}  // namespace boothscan::core
