// core/scan_json.h — scan.json, the description written beside every model
// (DESIGN.md §2): id, time, software version, config digest, camera, timings
// per stage (keyed by the stage names of core/stage.h) and counts.
#pragma once

#include <cstdint>
#include <string>

#include "core/reconstructor.h"

namespace boothscan::core {

struct ScanInfo {
  std::string id;
  std::int64_t time_unix_ms = 0;  // when the capture was taken
  std::string config_digest;      // "" = none (offline run without a config)
  std::string camera;             // e.g. "replay:build/demo-recording" or "v4l2:/dev/v4l/by-id/..."
  std::string source;             // what was modelled, e.g. the recording's path
  int capture_frame = 0;
};

// The JSON text (pretty, deterministic key order) of scan.json.
std::string scan_json(const ScanInfo& info, const ReconstructStats& stats);

// ISO 8601 UTC with milliseconds, e.g. "2026-12-14T22:30:15.042Z".
std::string iso8601_utc(std::int64_t unix_ms);

}  // namespace boothscan::core
