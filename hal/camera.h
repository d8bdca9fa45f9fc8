// hal/camera.h — the camera interfaces the daemon's poll loop drives.
//
// Life cycle: open() (device, format, buffers) -> start() -> read() whenever
// fd() is readable -> stop() -> close(). open()/start() report failures as
// core::Result (Errc::Io for a path that cannot be opened, Errc::Device for a
// device that refuses, Errc::InvalidInput for a bad configuration); the frame
// path (read, check_stall) returns a FrameStatus and never throws or
// allocates.
//
// Ownership: the caller owns the frame slot. Its image must be preallocated
// (Image::allocate) with a capacity of at least width*height of the camera's
// configured size; read() reshapes it within that capacity. A slot that is too
// small gets FrameStatus::Unsupported and is left unchanged.
//
// Threading: one thread (the loop) per camera object; nothing is shared.
#pragma once

#include <cstdint>
#include <string_view>

#include "core/error.h"
#include "core/frame.h"

namespace boothscan::hal {

enum class FrameStatus {
  Ok,           // a frame was written into the slot
  Again,        // nothing ready yet (the fd woke spuriously or a frame was skipped); poll again
  Timeout,      // no frame within the configured stall time: call restart()
  NoDevice,     // the device is gone (unplugged, ENODEV, POLLERR): close() and open() again later
  BadFrame,     // a frame arrived but was truncated or corrupt; the slot is unspecified; poll again
  Unsupported,  // the slot cannot hold this camera's frames, or the call is not valid in this state
};

// Short lower-case name, stable for logs: "ok", "again", "timeout", "no-device", ...
const char* frame_status_name(FrameStatus status) noexcept;

// Counters since open(); never reset by restart().
struct CameraStats {
  std::uint64_t frames = 0;      // frames delivered with FrameStatus::Ok
  std::uint64_t dropped = 0;     // frames lost, from gaps in the driver's sequence numbers
  std::uint64_t bad_frames = 0;  // FrameStatus::BadFrame results
  std::uint64_t stalls = 0;      // FrameStatus::Timeout results
};

// What every capture backend shares.
class Camera {
 public:
  virtual ~Camera() = default;

  virtual core::Result<void> open() = 0;
  virtual core::Result<void> start() = 0;
  // Stops streaming; buffers stay allocated, start() may follow. Idempotent.
  virtual void stop() = 0;
  // Releases everything open() took. Idempotent; open() may follow.
  virtual void close() = 0;
  // Stop, then start again (after Timeout). Counters are kept.
  virtual core::Result<void> restart() = 0;

  // A pollable fd (readable when read() has something to say), or -1 when not open.
  virtual int fd() const noexcept = 0;
  // Timeout (once per stall, counted) when streaming and no frame has arrived
  // for the configured stall time before now_us (CLOCK_MONOTONIC,
  // microseconds); Ok otherwise. Streaming start counts as a frame.
  virtual FrameStatus check_stall(std::int64_t now_us) noexcept = 0;

  virtual CameraStats stats() const noexcept = 0;
  // Human-readable reason of the last NoDevice/BadFrame/Timeout ("" if none),
  // naming the device: "/dev/video0: device lost (ENODEV)".
  virtual std::string_view last_error() const noexcept = 0;
  // The configured source, e.g. "/dev/v4l/by-id/usb-...-video-index0" or a recording directory.
  virtual std::string_view name() const noexcept = 0;
};

// Depth in uint16 millimetres (0 = no data); t_us on CLOCK_MONOTONIC.
class DepthCamera : public Camera {
 public:
  virtual FrameStatus read(core::DepthFrame& into) noexcept = 0;
};

// Colour as 8-bit BGR; t_us on CLOCK_MONOTONIC.
class ColorCamera : public Camera {
 public:
  virtual FrameStatus read(core::ColorFrame& into) noexcept = 0;
};

}  // namespace boothscan::hal
