#include "hal/camera_factory.h"

namespace boothscan::hal {

bool have_libcamera() noexcept {
#if defined(BOOTHSCAN_HAVE_LIBCAMERA) && BOOTHSCAN_HAVE_LIBCAMERA
  return true;
#else
  return false;
#endif
}

core::Result<Cameras> make_cameras(const CameraSetup& setup) {
  Cameras out;
  std::shared_ptr<ReplaySource> replay;
  auto replay_source = [&] {
    if (!replay) replay = std::make_shared<ReplaySource>(setup.replay);
    return replay;
  };
  switch (setup.depth_backend) {
    case DepthBackend::V4L2: out.depth = std::make_unique<V4L2DepthCamera>(setup.v4l2_depth); break;
    case DepthBackend::Replay: out.depth = std::make_unique<ReplayDepthCamera>(replay_source()); break;
  }
  switch (setup.color_backend) {
    case ColorBackend::V4L2: out.color = std::make_unique<V4L2ColorCamera>(setup.v4l2_color); break;
    case ColorBackend::Replay: out.color = std::make_unique<ReplayColorCamera>(replay_source()); break;
    case ColorBackend::Libcamera:
#if defined(BOOTHSCAN_HAVE_LIBCAMERA) && BOOTHSCAN_HAVE_LIBCAMERA
      out.color = std::make_unique<LibcameraColorCamera>(setup.libcamera_color);
      break;
#else
      return core::fail(core::Errc::InvalidInput,
                        "camera.color.backend = libcamera, but this build has no libcamera (install libcamera-dev "
                        "and rebuild)");
#endif
  }
  if (setup.fault.kind != FaultKind::None) {
    if (setup.fault.stream == FaultStream::Depth)
      out.depth = std::make_unique<FaultDepthCamera>(std::move(out.depth), setup.fault);
    else
      out.color = std::make_unique<FaultColorCamera>(std::move(out.color), setup.fault);
  }
  return out;
}

}  // namespace boothscan::hal
