// core/recording.h — the recording directory (DESIGN.md §2): what the daemon
// keeps of a capture, what `boothscan reconstruct` reads, what `boothscan
// synth` writes.
//
//   recording.json   {"format": "boothscan-recording", "version": 1,
//                     "depth": {"intrinsics": {...}, "scale_mm": 1.0},
//                     "color": {"intrinsics": {...}},
//                     "registered": true | "depth_to_color": {"R": [9], "t_m": [3]},
//                     "capture_frame": <index>, "background": "depth/background.png" (optional),
//                     "frames": [{"index": 0, "t_us": 0, "depth": "depth/000000.png",
//                                 "color": "color/000000.png"}, ...]}
//   depth/NNNNNN.png  16-bit grey PNG (value * scale_mm = millimetres)
//   color/NNNNNN.png  8-bit RGB PNG or JPEG
//
// Intrinsics objects are {"fx","fy","cx","cy","width","height"} plus optional
// "distortion": [k1,k2,p1,p2,k3]. "registered" may be omitted when
// "depth_to_color" is given (then false); "scale_mm" defaults to 1; a frame's
// "depth"/"color" may be omitted or "" (absent); "t_us" defaults to 0.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/frame.h"

namespace boothscan::core {

inline constexpr int kRecordingVersion = 1;

struct RecordingFrame {
  int index = 0;
  std::int64_t t_us = 0;
  std::string depth;  // path relative to the recording directory; "" = no depth for this frame
  std::string color;  // "" = no colour for this frame
};

struct Recording {
  std::filesystem::path dir;  // where it was read from / is written to
  Intrinsics depth_intrinsics;
  double depth_scale_mm = 1.0;
  Intrinsics color_intrinsics;
  Registration registration;
  int capture_frame = 0;   // an `index` of frames[] that has depth
  std::string background;  // relative path of the empty-booth depth frame, "" = none
  std::vector<RecordingFrame> frames;

  // The frame with this index, or nullptr.
  const RecordingFrame* find(int index) const noexcept;
};

// Parses and validates recording.json in `dir` (format, version, intrinsics,
// registration, unique frame indices, capture_frame present with depth, paths
// relative and inside the directory). Does not read the images.
// Errors: Io (missing/unreadable), InvalidInput naming the full path of
// recording.json and the field: ".../recording.json: unknown format version 2
// (this build reads 1)", ".../recording.json: depth.intrinsics.fx must be a
// positive number (got null)", "...: not valid JSON at byte 17 (...)".
Result<Recording> read_recording(const std::filesystem::path& dir);

// Loads one frame's depth (millimetres: value * scale_mm rounded, clamped to
// 65535, 0 stays 0) / colour / the background. Checks the image size against
// the intrinsics before decoding. Destination rule as in image_io.h. Errors
// name the file by its full path: ".../depth/000012.png: 8-bit PNG where
// 16-bit depth is expected"; a bad index names the directory: ".../rec:
// frame index 40 out of range (frames 0..29)" or "...: no frame with index 4".
// A frame without depth (colour) or a recording without background is
// InvalidInput.
Result<void> load_depth(const Recording& recording, int frame_index, DepthImage& into);
Result<void> load_color(const Recording& recording, int frame_index, ColorImage& into);
Result<void> load_background(const Recording& recording, DepthImage& into);

// Writes a recording. Images go to depth/NNNNNN.png and color/NNNNNN.png
// (PNG, or color/NNNNNN.jpg when ColorFormat::Jpeg), the background to
// depth/background.png; recording.json is written last, to a temporary name
// then renamed, so a directory without it is not a recording. The same calls
// give byte-identical files (JSON keys in a fixed order, doubles printed
// round-trip exact). Depth is given in millimetres and stored divided by
// scale_mm (rounded, clamped). Every image must match its intrinsics' size.
enum class ColorFormat { Png, Jpeg };

class RecordingWriter {
 public:
  // Creates `dir` (and depth/, color/) if needed. The header fields of
  // `header` (intrinsics, scale, registration, capture_frame) are kept; its
  // frames and background are filled by the calls below.
  // Errors: InvalidInput (invalid intrinsics or scale), Io (cannot create).
  static Result<RecordingWriter> create(const std::filesystem::path& dir, const Recording& header,
                                        ColorFormat color_format = ColorFormat::Png);

  // Adds frame `index` (>= 0, not used before) at t_us; either image may be
  // empty (absent).
  Result<void> add_frame(int index, std::int64_t t_us, DepthView depth_mm, ColorView color);
  Result<void> set_background(DepthView depth_mm);
  // Writes recording.json; InvalidInput when capture_frame is not a frame with
  // depth (the result would not read back). The writer is done afterwards:
  // further calls are InvalidInput.
  Result<void> finish();

  const Recording& recording() const noexcept { return recording_; }

 private:
  RecordingWriter() = default;
  Result<void> write_depth(const std::filesystem::path& relative, DepthView depth_mm);

  Recording recording_;
  ColorFormat color_format_ = ColorFormat::Png;
  bool finished_ = false;
  DepthImage scaled_;  // depth divided by scale_mm when it is not 1
};

}  // namespace boothscan::core
