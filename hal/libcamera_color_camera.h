// hal/libcamera_color_camera.h — colour from a CSI camera module through
// libcamera (built only when pkg-config finds libcamera: the Makefile then
// defines BOOTHSCAN_HAVE_LIBCAMERA=1 and compiles libcamera_*.cpp). The header
// names no libcamera type, so the daemon's factory can include it
// unconditionally and construct the class under #if BOOTHSCAN_HAVE_LIBCAMERA.
//
// Uses only API that libcamera 0.0.3 (Debian 12) and Raspberry Pi OS's newer
// builds share: CameraManager, Camera::acquire/configure/
// generateConfiguration(Viewfinder or VideoRecording), FrameBufferAllocator,
// Request with reuse(ReuseBuffers), the requestCompleted and disconnected
// signals, and mmap of the FrameBuffer planes' dma-buf fds.
//
// Threading: libcamera completes requests on its own thread; the handler
// only pushes the request into a fixed ring (mutex, capacity = buffer count)
// and signals an eventfd (semaphore mode), which is fd(). read() on the
// loop's thread converts into the slot and queues the request again.
//
// Pixel formats, in the order tried when none is configured: RGB888 and
// BGR888 (libcamera's DRM names: RGB888 is B,G,R in memory, BGR888 is R,G,B),
// YUYV, NV12 (BT.601 limited range, hal/pixel_formats.h), MJPEG.
//
// open() errors: Device ("libcamera: no camera matches 'imx708'
// (cameras: /base/soc/i2c0mux/i2c@1/imx708@1a)", "...: 1280x720 not offered
// (adjusted to NV12 1280x736); offers: NV12 640x480..4608x2592, ...", the
// parenthesis naming what libcamera's validate() would give), Busy (acquire failed: another
// process holds the camera). read() as hal/camera.h; NoDevice once after the
// camera's disconnected signal or a failed queueRequest; Timeout from
// check_stall(). Timestamps: the frame's sensor timestamp when within 10 s of
// CLOCK_MONOTONIC (libcamera's clock has varied between versions), else the
// read time.
#pragma once

#include <memory>
#include <string>

#include "hal/camera.h"

namespace boothscan::hal {

struct LibcameraColorParams {
  std::string camera_id;       // config: camera.color.libcamera_id; "" = the first camera, else the
                               // camera whose id equals or contains it
  int width = 1280;            // pixels
  int height = 720;
  std::string pixel_format;    // "" = first usable of the list above; else "RGB888", "BGR888", "YUYV", "NV12", "MJPEG"
  bool video_role = false;     // StreamRole::VideoRecording instead of Viewfinder
  int buffer_count = 4;        // requests in flight, 2..16
  int stall_timeout_ms = 2000;
};

class LibcameraColorCamera final : public ColorCamera {
 public:
  explicit LibcameraColorCamera(LibcameraColorParams params);
  ~LibcameraColorCamera() override;

  core::Result<void> open() override;
  core::Result<void> start() override;
  void stop() override;
  void close() override;
  core::Result<void> restart() override;
  int fd() const noexcept override;
  FrameStatus check_stall(std::int64_t now_us) noexcept override;
  CameraStats stats() const noexcept override;
  std::string_view last_error() const noexcept override;
  std::string_view name() const noexcept override;
  FrameStatus read(core::ColorFrame& into) noexcept override;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace boothscan::hal
