#include "hal/camera.h"

namespace boothscan::hal {

const char* frame_status_name(FrameStatus status) noexcept {
  switch (status) {
    case FrameStatus::Ok: return "ok";
    case FrameStatus::Again: return "again";
    case FrameStatus::Timeout: return "timeout";
    case FrameStatus::NoDevice: return "no-device";
    case FrameStatus::BadFrame: return "bad-frame";
    case FrameStatus::Unsupported: return "unsupported";
  }
  return "unknown";
}

}  // namespace boothscan::hal
