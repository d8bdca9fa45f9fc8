// hal/camera_factory.h — the one place that picks camera backends.
//
// config/ maps the config file onto CameraSetup; the daemon and tools call
// make_cameras() and see only DepthCamera/ColorCamera. When both streams are
// replayed they share one ReplaySource (one clock, one recording.json read).
// A fault (tests, hal/fault_camera.h) wraps its stream's camera.
// Nothing is opened here: the caller opens and starts the cameras.
#pragma once

#include <memory>

#include "core/error.h"
#include "hal/camera.h"
#include "hal/fault_camera.h"
#include "hal/libcamera_color_camera.h"
#include "hal/replay_camera.h"
#include "hal/v4l2_camera.h"

namespace boothscan::hal {

enum class DepthBackend { V4L2, Replay };
enum class ColorBackend { V4L2, Libcamera, Replay };

struct CameraSetup {
  DepthBackend depth_backend = DepthBackend::Replay;  // config: camera.depth.backend
  ColorBackend color_backend = ColorBackend::Replay;  // config: camera.color.backend
  V4L2DepthParams v4l2_depth;
  V4L2ColorParams v4l2_color;
  LibcameraColorParams libcamera_color;
  ReplayParams replay;
  FaultParams fault;  // kind None: no fault layer; else the stream it names is wrapped in a FaultCamera
};

struct Cameras {
  std::unique_ptr<DepthCamera> depth;
  std::unique_ptr<ColorCamera> color;
};

// True when this build has the libcamera backend (BOOTHSCAN_HAVE_LIBCAMERA).
bool have_libcamera() noexcept;

// Errors: InvalidInput when a libcamera colour camera is asked of a build
// without it ("camera.color.backend = libcamera, but this build has no
// libcamera (install libcamera-dev and rebuild)").
core::Result<Cameras> make_cameras(const CameraSetup& setup);

}  // namespace boothscan::hal
