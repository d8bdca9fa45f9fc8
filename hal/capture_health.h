// hal/capture_health.h — frame counters and stall detection shared by the
// live capture backends (V4L2, libcamera). Pure: times are given.
//
// Dropped frames: a driver numbers the frames it captures; a gap between the
// sequence numbers of two delivered frames counts the frames in between as
// dropped. A sequence that goes backwards (the driver restarted its count)
// counts nothing. started() forgets the previous sequence.
// Stall: check_stall(now_us) returns Timeout once per stall, when streaming
// and no frame has arrived for stall_timeout_ms since the last frame (or
// since started()); the next frame or started() re-arms it.
#pragma once

#include <cstdint>
#include <string>

#include "hal/camera.h"

namespace boothscan::hal {

class CaptureHealth {
 public:
  explicit CaptureHealth(int stall_timeout_ms = 2000) noexcept : stall_us_(std::int64_t{stall_timeout_ms} * 1000) {}

  void started(std::int64_t now_us) noexcept;
  void stopped() noexcept { streaming_ = false; }
  // A buffer arrived (good or bad) with the driver's sequence number.
  void frame_arrived(std::uint32_t sequence, std::int64_t now_us) noexcept;
  void frame_ok() noexcept { ++stats_.frames; }
  void frame_bad() noexcept { ++stats_.bad_frames; }
  FrameStatus check_stall(std::int64_t now_us) noexcept;
  // Milliseconds since the last frame, for the Timeout message.
  std::int64_t silent_ms(std::int64_t now_us) const noexcept { return (now_us - last_frame_us_) / 1000; }

  void reset_stats() noexcept { stats_ = {}; }
  const CameraStats& stats() const noexcept { return stats_; }

 private:
  std::int64_t stall_us_;
  bool streaming_ = false;
  bool have_sequence_ = false;
  std::uint32_t last_sequence_ = 0;
  std::int64_t last_frame_us_ = 0;
  bool stall_reported_ = false;
  CameraStats stats_;
};

}  // namespace boothscan::hal
