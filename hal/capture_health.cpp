#include "hal/capture_health.h"

namespace boothscan::hal {

void CaptureHealth::started(std::int64_t now_us) noexcept {
  streaming_ = true;
  have_sequence_ = false;  // drivers restart their count at STREAMON
  last_frame_us_ = now_us;
  stall_reported_ = false;
}

void CaptureHealth::frame_arrived(std::uint32_t sequence, std::int64_t now_us) noexcept {
  if (have_sequence_ && sequence > last_sequence_ + 1 && last_sequence_ != UINT32_MAX)
    stats_.dropped += sequence - last_sequence_ - 1;
  have_sequence_ = true;
  last_sequence_ = sequence;
  last_frame_us_ = now_us;
  stall_reported_ = false;
}

FrameStatus CaptureHealth::check_stall(std::int64_t now_us) noexcept {
  if (!streaming_ || stall_reported_ || now_us - last_frame_us_ < stall_us_) return FrameStatus::Ok;
  stall_reported_ = true;
  ++stats_.stalls;
  return FrameStatus::Timeout;
}

}  // namespace boothscan::hal
