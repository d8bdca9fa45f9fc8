// hal/fault_camera.h — camera faults on demand: a decorator over any
// DepthCamera or ColorCamera that makes one stream misbehave the way a USB
// camera does in a booth, so the daemon's handling of each fault can be
// tested on a replayed recording (config: [replay.fault]).
//
// The fault strikes once, after `after_frames` frames were delivered (Ok)
// since the counting began: at the first open(), or, with start_file set,
// once that file exists (checked with one stat() per read() until then, so a
// test can place the fault at the moment it wants). Kinds:
//   stop      no frame for duration_ms: the inner camera is still read (its
//             fd drained) but its frames are dropped (counted as dropped);
//             check_stall() says Timeout once per stall_timeout_ms of silence,
//             re-armed by restart(); a restart does not end the fault.
//   late      the inner camera is not read for delay_ms: the frames queued
//             meanwhile then arrive in a burst, each with its own (earlier)
//             t_us, as after a USB hiccup.
//   truncate  the next `frames` frames arrive short: the frame is packed as
//             the V4L2 buffer it would be (Z16 depth, BGR3 colour), bytesused
//             cut to keep_percent of the size the format needs, and handed to
//             the hal's converter (hal/pixel_formats.h), which must refuse it:
//             read() returns BadFrame and last_error() says "truncated".
//             A partial image never leaves as Ok.
//   reorder   the next `frames` frames carry a t_us one frame period before
//             the previously delivered frame's (out-of-order timestamps).
//   vanish    read() says NoDevice (then Unsupported until close()), and
//             open() fails with Errc::Device for duration_ms (0 = for good),
//             as an unplugged camera.
// After the fault the camera is itself again (a fault never repeats).
//
// fd(): an epoll fd holding the inner camera's fd and a timerfd, so `late`
// can stop the inner camera from waking the caller without it spinning on a
// readable fd. Pollable like any camera fd (level-triggered, readable when
// read() has something to say).
//
// Memory: truncate uses one byte buffer grown at the first truncated frame
// (this layer is for tests; no other allocation on the frame path).
// Threading: as hal/camera.h.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "hal/camera.h"

namespace boothscan::hal {

enum class FaultKind { None, Stop, Late, Truncate, Reorder, Vanish };
enum class FaultStream { Depth, Color };

// "none", "stop", "late", "truncate", "reorder", "vanish"; "depth", "color".
const char* fault_kind_name(FaultKind kind) noexcept;
const char* fault_stream_name(FaultStream stream) noexcept;

struct FaultParams {
  FaultKind kind = FaultKind::None;       // config: replay.fault.kind
  FaultStream stream = FaultStream::Depth;  // config: replay.fault.stream
  std::filesystem::path start_file;       // config: replay.fault.start_file ("" = count from open)
  int after_frames = 30;                  // config: replay.fault.after_frames, frames delivered first
  int frames = 1;                         // config: replay.fault.frames (truncate, reorder)
  int duration_ms = 3000;                 // config: replay.fault.duration_ms (stop, vanish; 0 = for good)
  int delay_ms = 500;                     // config: replay.fault.delay_ms (late)
  int keep_percent = 50;                  // config: replay.fault.keep_percent (truncate), 0..99
  int stall_timeout_ms = 2000;            // config: camera.<stream>.timeout_ms
};

// The part of the decorator that does not depend on the frame type.
class FaultState {
 public:
  explicit FaultState(FaultParams params) : params_(std::move(params)) {}
  ~FaultState();
  FaultState(const FaultState&) = delete;
  FaultState& operator=(const FaultState&) = delete;

  const FaultParams& params() const noexcept { return params_; }
  // Creates the epoll fd and timer (once). Errors: Internal.
  core::Result<void> create_fds(std::string_view name);
  void watch(int inner_fd) noexcept;  // (re)register the inner fd; -1 = none
  void unwatch() noexcept;
  int fd() const noexcept { return epoll_fd_; }

  enum class Phase { Waiting, Counting, Active, Over };
  Phase phase() const noexcept { return phase_; }

  // Called at the top of read(): drains the timer, updates the phase; true
  // when the inner camera must not be read now (late: still holding).
  bool hold(std::int64_t now_us) noexcept;
  // A frame was delivered (Ok).
  void delivered(std::int64_t now_us) noexcept;
  // Consumes one affected frame of truncate/reorder; false when the fault is not striking.
  bool take_affected() noexcept;
  bool stopping(std::int64_t now_us) noexcept;  // stop: frames are dropped now
  bool vanishing() noexcept;                    // vanish: strikes now (once)
  bool gone(std::int64_t now_us) const noexcept;  // vanish: open() must fail
  void started(std::int64_t now_us) noexcept { last_delivered_us_ = now_us; stall_reported_ = false; }
  FrameStatus check_stall(std::int64_t now_us) noexcept;
  std::int64_t silent_ms(std::int64_t now_us) const noexcept { return (now_us - last_delivered_us_) / 1000; }

  CameraStats stats;
  std::string last_error;
  std::int64_t last_t_us = 0;  // t_us of the last delivered frame
  std::int64_t period_us = 33'333;
  std::vector<std::uint8_t> bytes;  // truncate scratch
  bool dead = false;               // vanished: Unsupported until close()

 private:
  void strike(std::int64_t now_us) noexcept;
  void arm_timer(std::int64_t at_us) noexcept;
  FaultParams params_;
  Phase phase_ = Phase::Counting;
  int epoll_fd_ = -1, timer_fd_ = -1, watched_ = -1;
  std::int64_t delivered_ = 0;  // frames delivered since counting began
  std::int64_t active_until_us_ = 0;
  int affected_left_ = 0;
  std::int64_t last_delivered_us_ = 0;
  bool stall_reported_ = false;
  bool vanish_pending_ = false;
};

// Decorates `Base` (DepthCamera or ColorCamera); `Frame` is its frame type.
template <class Base, class Frame>
class FaultCamera final : public Base {
 public:
  FaultCamera(std::unique_ptr<Base> inner, FaultParams params);

  core::Result<void> open() override;
  core::Result<void> start() override;
  void stop() override { inner_->stop(); }
  void close() override;
  core::Result<void> restart() override;
  int fd() const noexcept override { return state_.fd(); }
  FrameStatus check_stall(std::int64_t now_us) noexcept override;
  CameraStats stats() const noexcept override;
  std::string_view last_error() const noexcept override;
  std::string_view name() const noexcept override { return inner_->name(); }
  FrameStatus read(Frame& into) noexcept override;

  const FaultState& state() const noexcept { return state_; }

 private:
  FrameStatus truncate(Frame& into) noexcept;
  std::unique_ptr<Base> inner_;
  FaultState state_;
  bool own_error_ = false;  // last_error() is ours, not the inner camera's
};

using FaultDepthCamera = FaultCamera<DepthCamera, core::DepthFrame>;
using FaultColorCamera = FaultCamera<ColorCamera, core::ColorFrame>;

extern template class FaultCamera<DepthCamera, core::DepthFrame>;
extern template class FaultCamera<ColorCamera, core::ColorFrame>;

}  // namespace boothscan::hal
