#include "hal/v4l2_camera.h"

#include <utility>

namespace boothscan::hal {
namespace {

std::uint32_t chosen_fourcc(const V4L2DeviceParams& device, std::uint32_t standard) {
  return device.fourcc != 0 ? device.fourcc : standard;
}

// Converts the dequeued buffer into `image`, then returns the buffer to the driver.
template <class Image, class Convert>
FrameStatus fill(V4L2Capture& capture, Image& image, std::int64_t& t_us, std::uint32_t& sequence,
                 Convert&& convert) noexcept {
  CapturedBuffer buffer;
  const FrameStatus got = capture.dequeue(buffer);
  if (got != FrameStatus::Ok) return got;
  FrameStatus status;
  if (!image.reshape(buffer.layout.width, buffer.layout.height)) {
    status = FrameStatus::Unsupported;
  } else {
    status = convert(buffer, image.view());
  }
  const FrameStatus back = capture.requeue(buffer);
  if (back == FrameStatus::NoDevice) return back;
  if (status == FrameStatus::BadFrame) {
    capture.count_bad_frame("truncated or corrupt buffer");
    return status;
  }
  if (status != FrameStatus::Ok) return status;
  t_us = buffer.t_us;
  sequence = buffer.sequence;
  capture.count_frame();
  return FrameStatus::Ok;
}

}  // namespace

V4L2DepthCamera::V4L2DepthCamera(V4L2DepthParams params) : params_(std::move(params)), capture_(params_.device) {}

core::Result<void> V4L2DepthCamera::open() {
  const std::uint32_t fourcc = chosen_fourcc(params_.device, default_fourcc(params_.format));
  if (fourcc == 0)
    return core::fail(core::Errc::InvalidInput, params_.device.device + ": depth format " +
                                                    format_name(params_.format) +
                                                    " has no standard fourcc: set the device's fourcc in the config");
  return capture_.open(fourcc);
}

core::Result<void> V4L2DepthCamera::restart() {
  capture_.stop();
  return capture_.start();
}

FrameStatus V4L2DepthCamera::read(core::DepthFrame& into) noexcept {
  return fill(capture_, into.depth_mm, into.t_us, into.sequence,
              [&](const CapturedBuffer& b, core::DepthMutView out) {
                return convert_depth(params_.format, b.bytes, b.layout, params_.scale, out);
              });
}

V4L2ColorCamera::V4L2ColorCamera(V4L2ColorParams params) : params_(std::move(params)), capture_(params_.device) {}

core::Result<void> V4L2ColorCamera::open() {
  if (params_.format == ColorPixelFormat::Mjpg && !mjpeg_.valid())
    return core::fail(core::Errc::Internal, params_.device.device + ": cannot create the JPEG decompressor");
  return capture_.open(chosen_fourcc(params_.device, default_fourcc(params_.format)));
}

core::Result<void> V4L2ColorCamera::restart() {
  capture_.stop();
  return capture_.start();
}

FrameStatus V4L2ColorCamera::read(core::ColorFrame& into) noexcept {
  return fill(capture_, into.bgr, into.t_us, into.sequence, [&](const CapturedBuffer& b, core::ColorMutView out) {
    if (params_.format == ColorPixelFormat::Mjpg) return mjpeg_.decode(b.bytes, out);
    return convert_color(params_.format, b.bytes, b.layout, out);
  });
}

}  // namespace boothscan::hal
