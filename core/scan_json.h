// core/scan_json.h — scan.json, the description written into every scan
// directory (DESIGN.md §2):
//
//   {"format": "boothscan-scan", "version": 1,
//    "id": "20261214-223015-042", "time": "2026-12-14T22:30:15.042Z",
//    "software": {"name": "boothscan", "version": BOOTHSCAN_VERSION},
//    "config_digest": "<given by the caller>",
//    "camera": {"depth": {"backend","device","width","height"}, "color": {...}},
//    "timings_ms": {"filter": 1.2, "segment": ..., ..., "write": ..., "total": ...},
//    "counts": {"vertices","faces","curtain_edges","holes","holes_filled",
//               "holes_partly_filled","holes_left_open","holes_too_long",
//               "occluders","samples","triangles","occlusion_frame"},
//    "occlusion": {"recovered": bool, "note": "<why not>" (only when not recovered),
//                  "rule": "visibility", "colour_frames": 30, "textures": 2,
//                  "regions": [{"region": 1, "occluder": 1, "source_frame": 17 | null,
//                               "onset_frame": 18 | null, "method": "visibility",
//                               "frames_used": 3, "faces", "faces_recovered", "faces_unseen",
//                               "sway_px": 1.2,
//                               "parts": [{"onset_frame": 14 | null, "faces": 96}, ...]
//                                 (only when two occluding parts share the region)}, ...],
//                  "unseen_regions": [<region ids with faces no frame saw>],
//                  "warnings": ["only the capture frame: hidden surface not recovered", ...]}}
//
// "capture_warnings": ["depth: frames up to 812 ms late", ...] follows, only
// when the capture overlapped a camera fault (the scan was still written).
//
// "timings_ms" has one key per core::Stage (core::stage_name), in pipeline
// order, plus "total". "occlusion_frame" is the colour-frame index the hidden
// surface was textured from (the caller's ScanMeta::occlusion_frame, else the
// first recovered region's source frame), or null when nothing was recovered.
#pragma once

#include <chrono>
#include <ctime>
#include <filesystem>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/reconstructor.h"

namespace boothscan::core {

inline constexpr int kScanJsonVersion = 1;

struct CameraStreamInfo {
  std::string backend;   // "v4l2", "libcamera", "replay"
  std::string device;    // "/dev/v4l/by-id/...", a replay directory
  int width = 0;
  int height = 0;
};

struct CameraInfo {
  CameraStreamInfo depth;
  CameraStreamInfo color;
};

struct ScanMeta {
  std::string id;
  std::chrono::system_clock::time_point time;   // the trigger time
  std::string config_digest;                    // e.g. a hash of the effective config
  CameraInfo camera;
  ReconstructStats stats;                 // timings and counts of the run
  int occlusion_frame = -1;                     // -1 = none
  // Camera faults the capture's frames overlapped (late, dropped, corrupt
  // frames); written as "capture_warnings": [...] when not empty.
  std::vector<std::string> capture_warnings;
};

// The JSON text (pretty-printed, keys in the order above, newline-terminated).
std::string scan_json_text(const ScanMeta& meta);

// A time as UTC calendar fields and milliseconds, rounded toward the past
// (also before 1970), for the formats below and for scan ids.
struct UtcTime {
  std::tm tm{};
  int millis = 0;  // 0..999
};
UtcTime utc_time(std::chrono::system_clock::time_point time);

// ISO 8601 UTC with milliseconds: "2026-12-14T22:30:15.042Z".
std::string iso8601_utc(std::chrono::system_clock::time_point time);

// Writes <dir>/scan.json atomically (tmp + fsync + rename). Errors: Io.
Result<void> write_scan_json(const std::filesystem::path& dir, const ScanMeta& meta);

}  // namespace boothscan::core
