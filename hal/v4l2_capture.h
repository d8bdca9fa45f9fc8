// hal/v4l2_capture.h — the V4L2 mmap streaming core shared by
// V4L2DepthCamera and V4L2ColorCamera (plain <linux/videodev2.h> ioctls).
//
// open(): opens the path as given (non-blocking, close-on-exec), checks it is
// a character device answering VIDIOC_QUERYCAP with video capture (single- or
// multi-planar) and streaming, checks VIDIOC_ENUM_FMT offers the fourcc, sets
// it with VIDIOC_S_FMT at the configured size (and VIDIOC_S_PARM when fps >
// 0), requests and mmaps `buffer_count` buffers. Errors:
//   Io           the path cannot be opened ("/dev/video3: cannot open: No such file or directory")
//   Device       not a V4L2 capture/streaming device, the format or size is not
//                offered ("/dev/video3: format 'Z16 ' 640x480 not offered; offers: YUYV 640x480, ..."),
//                or an ioctl failed (named, with errno text)
//   InvalidInput a bad configuration (no fourcc, size or buffer count out of range)
// start(): queues every buffer, VIDIOC_STREAMON. stop(): VIDIOC_STREAMOFF.
//
// Frame path (no allocation, no throw): dequeue() takes one filled buffer
// (VIDIOC_DQBUF) and hands its bytes out until requeue() gives it back
// (VIDIOC_QBUF); one buffer at a time. Every ioctl retries on EINTR.
//   Again     no buffer ready (EAGAIN)
//   BadFrame  the driver flagged the buffer (V4L2_BUF_FLAG_ERROR); it is requeued
//   NoDevice  ENODEV, EIO, EPIPE or POLLERR/POLLHUP: reported once, with
//             last_error() naming the device; afterwards dequeue() returns
//             Unsupported until close() and open()
// Timestamps: the buffer's own when the driver marks them CLOCK_MONOTONIC,
// else the dequeue time on CLOCK_MONOTONIC; microseconds. Dropped frames are
// counted from gaps in the driver's sequence numbers.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "core/error.h"
#include "hal/camera.h"
#include "hal/capture_health.h"
#include "hal/pixel_formats.h"

namespace boothscan::hal {

struct V4L2DeviceParams {
  std::string device;            // config: camera.*.device, e.g. "/dev/v4l/by-id/usb-...-video-index0"
  int width = 640;               // pixels
  int height = 480;
  std::uint32_t fourcc = 0;      // 0 = the configured pixel format's standard fourcc
  int buffer_count = 4;          // mmap buffers, 2..32
  int stall_timeout_ms = 2000;   // no frame for this long -> Timeout
  int fps = 0;                   // 0 = the driver's default rate
};

struct CapturedBuffer {
  std::span<const std::uint8_t> bytes;  // bytesused of the buffer (valid until requeue)
  FrameLayout layout;                   // negotiated width, height, bytesperline
  std::int64_t t_us = 0;                // CLOCK_MONOTONIC
  std::uint32_t sequence = 0;
  int index = -1;                       // driver buffer index
};

class V4L2Capture {
 public:
  explicit V4L2Capture(V4L2DeviceParams params);
  ~V4L2Capture();
  V4L2Capture(const V4L2Capture&) = delete;
  V4L2Capture& operator=(const V4L2Capture&) = delete;

  // `fourcc` is the one to negotiate (params.fourcc if set, else the caller's default).
  core::Result<void> open(std::uint32_t fourcc);
  core::Result<void> start();
  void stop() noexcept;
  void close() noexcept;

  int fd() const noexcept { return fd_; }
  bool streaming() const noexcept { return streaming_; }
  FrameLayout layout() const noexcept { return layout_; }
  std::uint32_t fourcc() const noexcept { return fourcc_; }

  FrameStatus dequeue(CapturedBuffer& out) noexcept;
  // Gives the buffer back to the driver; NoDevice if that fails (the device is gone).
  FrameStatus requeue(const CapturedBuffer& buffer) noexcept;
  FrameStatus check_stall(std::int64_t now_us) noexcept;

  // Records a converter's verdict in the counters / last_error (for BadFrame).
  void count_bad_frame(const char* why) noexcept;
  void count_frame() noexcept { health_.frame_ok(); }

  const CameraStats& stats() const noexcept { return health_.stats(); }
  const std::string& last_error() const noexcept { return last_error_; }
  const std::string& device() const noexcept { return params_.device; }
  const V4L2DeviceParams& params() const noexcept { return params_; }

 private:
  struct Mapping {
    void* data = nullptr;
    std::size_t length = 0;
  };
  FrameStatus lost(const char* what, int err) noexcept;
  core::Result<void> negotiate(std::uint32_t fourcc);
  core::Result<void> map_buffers();
  std::string offered_formats();

  V4L2DeviceParams params_;
  int fd_ = -1;
  std::uint32_t buf_type_ = 0;  // V4L2_BUF_TYPE_VIDEO_CAPTURE or _MPLANE
  bool mplane_ = false;
  bool streaming_ = false;
  bool lost_ = false;
  bool monotonic_timestamps_ = false;
  std::uint32_t fourcc_ = 0;
  FrameLayout layout_;
  std::size_t sizeimage_ = 0;
  Mapping maps_[32];
  int buffer_count_ = 0;
  CaptureHealth health_;
  std::string last_error_;
};

}  // namespace boothscan::hal
