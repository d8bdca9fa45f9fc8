// hal/v4l2_probe.h — what a V4L2 device says about itself, for an installer
// (boothscan hal-probe) rather than for streaming.
//
// probe_v4l2() opens the node (non-blocking, close-on-exec), asks
// VIDIOC_QUERYCAP, and lists every capture format (VIDIOC_ENUM_FMT on the
// single- or multi-planar capture queue) with its frame sizes
// (VIDIOC_ENUM_FRAMESIZES: discrete sizes, or one stepwise/continuous
// range), then closes it. It does not set a format or touch buffers, so it
// may run while another program streams from the device.
//
// Errors: Io (the path cannot be opened: "/dev/video3: cannot open: No such
// file or directory"), Device (not a character device, or QUERYCAP fails).
// Lists are bounded (64 formats, 64 sizes a format).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/error.h"

namespace boothscan::hal {

struct V4L2FrameSize {
  // Discrete: min == max. Stepwise/continuous: the range and its steps.
  std::uint32_t min_width = 0, min_height = 0;
  std::uint32_t max_width = 0, max_height = 0;
  std::uint32_t step_width = 1, step_height = 1;
  bool discrete = true;
  bool contains(std::uint32_t width, std::uint32_t height) const noexcept;
};

struct V4L2FormatInfo {
  std::uint32_t fourcc = 0;
  std::string description;          // the driver's, e.g. "16-bit Greyscale"
  std::vector<V4L2FrameSize> sizes; // empty when the driver does not enumerate sizes
};

struct V4L2DeviceInfo {
  std::string path;
  std::string driver, card, bus_info;  // VIDIOC_QUERYCAP
  std::uint32_t version = 0;           // KERNEL_VERSION-style driver version
  bool capture = false;                // single-planar video capture
  bool capture_mplane = false;         // multi-planar video capture
  bool streaming = false;              // V4L2_CAP_STREAMING
  std::vector<V4L2FormatInfo> formats;
};

core::Result<V4L2DeviceInfo> probe_v4l2(const std::string& path);

// Whether `info` offers fourcc at width x height. A format whose sizes are not
// enumerated counts as offering every size (S_FMT decides at open()).
bool v4l2_offers(const V4L2DeviceInfo& info, std::uint32_t fourcc, int width, int height) noexcept;

// "640x480", or "48x32..1920x1080 step 2x2" for a range.
std::string frame_size_text(const V4L2FrameSize& size);

}  // namespace boothscan::hal
