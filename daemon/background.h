// daemon/background.h — the empty-booth depth image (`calibrate`): the mean
// of about one second of depth frames, saved as a 16-bit PNG in
// storage.state_dir/background.png, loaded at start and handed to every
// later scan (core::CaptureView::background_mm), where segmentation keeps
// only what is nearer than it.
//
// Memory: the image and the accumulators are allocated once (constructor,
// at the depth camera's size); accumulating allocates nothing.
// Loop thread only, except view(), which the worker reads during a scan
// (the loop never changes the image while a scan runs: calibrate is refused
// as busy then).
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "core/error.h"
#include "core/frame.h"

namespace boothscan::daemon {

class Background {
 public:
  Background(int width, int height);

  // storage.state_dir/background.png.
  static std::filesystem::path file_in(const std::filesystem::path& state_dir);

  // Loads a saved background. A missing file is not an error (returns false,
  // no background). Errors: Io, InvalidInput (wrong size or not 16-bit).
  core::Result<bool> load(const std::filesystem::path& file);

  // Starts averaging `frames` depth frames (>= 1).
  void begin(int frames);
  bool collecting() const noexcept { return want_ > 0; }
  // Adds one frame (ignored unless collecting, or if its size differs).
  // True when the last wanted frame came: call finish().
  bool add(core::DepthView depth_mm) noexcept;
  // Makes the mean the background (a pixel never seen is 0 = no data) and
  // saves it atomically. The new background is kept even when saving fails.
  // Errors: Io from the PNG writer, InvalidInput when no frame had any depth.
  core::Result<void> finish(const std::filesystem::path& file, std::int64_t now_wall_s);
  void cancel() noexcept { want_ = 0; }

  bool is_set() const noexcept { return set_; }
  // Wall-clock time (seconds since the epoch) it was recorded (file mtime when loaded).
  std::int64_t recorded_wall_s() const noexcept { return recorded_wall_s_; }
  int frames_used() const noexcept { return frames_used_; }
  // Empty view when not set.
  core::DepthView view() const noexcept;

 private:
  core::DepthImage image_;
  std::vector<std::uint32_t> sum_;
  std::vector<std::uint16_t> count_;
  int want_ = 0, got_ = 0;
  bool set_ = false;
  std::int64_t recorded_wall_s_ = 0;
  int frames_used_ = 0;
};

}  // namespace boothscan::daemon
