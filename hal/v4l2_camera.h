// hal/v4l2_camera.h — depth and colour cameras on V4L2 (UVC and CSI bridges).
//
// Both wrap one V4L2Capture (hal/v4l2_capture.h: open/start errors, device
// loss, timestamps, dropped-frame counting) and convert each dequeued buffer
// with hal/pixel_formats.h straight into the caller's slot, then give the
// buffer back at once: nothing is copied twice and nothing allocates per
// frame. The slot's image must have a capacity of at least width*height
// (else read() returns Unsupported).
//
// read() results: Ok (slot filled: image, t_us, sequence), Again, BadFrame
// (truncated or corrupt buffer: the slot's pixels are unspecified),
// NoDevice (once; then Unsupported until close()+open()), Unsupported.
// Timeout comes only from check_stall(now_us); restart() is stop()+start().
#pragma once

#include <string_view>

#include "hal/camera.h"
#include "hal/pixel_formats.h"
#include "hal/v4l2_capture.h"

namespace boothscan::hal {

struct V4L2DepthParams {
  V4L2DeviceParams device;
  DepthFormat format = DepthFormat::Z16;  // config: camera.depth.format
  DepthScale scale;                        // config: camera.depth.scale, .offset_mm, .near_mm, .far_mm
};

struct V4L2ColorParams {
  V4L2DeviceParams device;
  ColorPixelFormat format = ColorPixelFormat::Yuyv;  // config: camera.color.format
};

class V4L2DepthCamera final : public DepthCamera {
 public:
  explicit V4L2DepthCamera(V4L2DepthParams params);

  core::Result<void> open() override;
  core::Result<void> start() override { return capture_.start(); }
  void stop() override { capture_.stop(); }
  void close() override { capture_.close(); }
  core::Result<void> restart() override;
  int fd() const noexcept override { return capture_.fd(); }
  FrameStatus check_stall(std::int64_t now_us) noexcept override { return capture_.check_stall(now_us); }
  CameraStats stats() const noexcept override { return capture_.stats(); }
  std::string_view last_error() const noexcept override { return capture_.last_error(); }
  std::string_view name() const noexcept override { return capture_.device(); }

  FrameStatus read(core::DepthFrame& into) noexcept override;

 private:
  V4L2DepthParams params_;
  V4L2Capture capture_;
};

class V4L2ColorCamera final : public ColorCamera {
 public:
  explicit V4L2ColorCamera(V4L2ColorParams params);

  core::Result<void> open() override;
  core::Result<void> start() override { return capture_.start(); }
  void stop() override { capture_.stop(); }
  void close() override { capture_.close(); }
  core::Result<void> restart() override;
  int fd() const noexcept override { return capture_.fd(); }
  FrameStatus check_stall(std::int64_t now_us) noexcept override { return capture_.check_stall(now_us); }
  CameraStats stats() const noexcept override { return capture_.stats(); }
  std::string_view last_error() const noexcept override { return capture_.last_error(); }
  std::string_view name() const noexcept override { return capture_.device(); }

  FrameStatus read(core::ColorFrame& into) noexcept override;

 private:
  V4L2ColorParams params_;
  V4L2Capture capture_;
  MjpegDecoder mjpeg_;  // created once; used only for MJPG
};

}  // namespace boothscan::hal
