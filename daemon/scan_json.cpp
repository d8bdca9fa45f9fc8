#include "daemon/scan_json.h"

#include <cstdio>
#include <ctime>
#include <nlohmann/json.hpp>
#include <span>

#include "core/image_io.h"
#include "core/stage.h"

#ifndef BOOTHSCAN_VERSION
#define BOOTHSCAN_VERSION "0.0.0"
#endif

namespace boothscan::daemon {

std::string iso8601_utc(std::chrono::system_clock::time_point time) {
  using namespace std::chrono;
  const auto ms = duration_cast<milliseconds>(time.time_since_epoch()).count();
  const std::time_t secs = static_cast<std::time_t>(ms >= 0 ? ms / 1000 : (ms - 999) / 1000);
  const int millis = static_cast<int>(ms - static_cast<long long>(secs) * 1000);
  std::tm tm{};
  ::gmtime_r(&secs, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1,
                tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, millis);
  return buf;
}

namespace {

nlohmann::ordered_json stream_json(const CameraStreamInfo& s) {
  nlohmann::ordered_json j;
  j["backend"] = s.backend;
  j["device"] = s.device;
  j["width"] = s.width;
  j["height"] = s.height;
  return j;
}

}  // namespace

std::string scan_json_text(const ScanMeta& meta) {
  // ordered_json: keys in the documented order, so two scans diff cleanly.
  nlohmann::ordered_json j;
  j["format"] = "boothscan-scan";
  j["version"] = kScanJsonVersion;
  j["id"] = meta.id;
  j["time"] = iso8601_utc(meta.time);
  j["software"] = {{"name", "boothscan"}, {"version", BOOTHSCAN_VERSION}};
  j["config_digest"] = meta.config_digest;
  j["camera"] = {{"depth", stream_json(meta.camera.depth)}, {"color", stream_json(meta.camera.color)}};
  nlohmann::ordered_json timings = nlohmann::ordered_json::object();
  for (std::size_t i = 0; i < core::kStageCount; ++i) {
    const auto stage = static_cast<core::Stage>(i);
    timings[core::stage_name(stage)] = meta.stats.timings[stage];
  }
  timings["total"] = meta.stats.timings.total_ms();
  j["timings_ms"] = std::move(timings);
  const core::ReconstructStats& s = meta.stats;
  nlohmann::ordered_json counts;
  counts["vertices"] = s.vertices;
  counts["faces"] = s.faces;
  counts["curtain_edges"] = s.curtain_edges;
  counts["holes"] = s.holes;
  counts["holes_filled"] = s.holes_filled;
  counts["holes_too_long"] = s.holes_too_long;
  counts["occluders"] = s.occluders;
  counts["samples"] = s.samples;
  counts["triangles"] = s.triangles;
  if (meta.occlusion_frame >= 0)
    counts["occlusion_frame"] = meta.occlusion_frame;
  else
    counts["occlusion_frame"] = nullptr;
  j["counts"] = std::move(counts);
  return j.dump(2) + "\n";
}

core::Result<void> write_scan_json(const std::filesystem::path& dir, const ScanMeta& meta) {
  const std::string text = scan_json_text(meta);
  return core::write_file_atomically(dir / "scan.json", std::as_bytes(std::span(text.data(), text.size())));
}

}  // namespace boothscan::daemon
