#include "core/scan_json.h"

#include <cmath>
#include <cstdio>
#include <ctime>
#include <nlohmann/json.hpp>
#include <span>

#include "core/image_io.h"
#include "core/stage.h"

#ifndef BOOTHSCAN_VERSION
#define BOOTHSCAN_VERSION "0.0.0"
#endif

namespace boothscan::core {

UtcTime utc_time(std::chrono::system_clock::time_point time) {
  using namespace std::chrono;
  const auto ms = duration_cast<milliseconds>(time.time_since_epoch()).count();
  const std::time_t secs = static_cast<std::time_t>(ms >= 0 ? ms / 1000 : (ms - 999) / 1000);
  UtcTime t;
  t.millis = static_cast<int>(ms - static_cast<long long>(secs) * 1000);
  ::gmtime_r(&secs, &t.tm);
  return t;
}

std::string iso8601_utc(std::chrono::system_clock::time_point time) {
  const UtcTime t = utc_time(time);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", t.tm.tm_year + 1900, t.tm.tm_mon + 1,
                t.tm.tm_mday, t.tm.tm_hour, t.tm.tm_min, t.tm.tm_sec, t.millis);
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

nlohmann::ordered_json occlusion_json(const TextureRecoveryStats& tex) {
  nlohmann::ordered_json o;
  o["recovered"] = tex.recovered;
  if (!tex.recovered) o["note"] = tex.note;
  o["rule"] = source_rule_name(tex.rule_used);
  o["colour_frames"] = tex.colour_frames;
  o["textures"] = tex.materials;
  nlohmann::ordered_json regions = nlohmann::ordered_json::array(), unseen = nlohmann::ordered_json::array();
  for (int i = 0; i < tex.reported_regions(); ++i) {
    const OcclusionRegion& r = tex.region[static_cast<std::size_t>(i)];
    nlohmann::ordered_json e;
    e["region"] = r.region;
    e["occluder"] = r.occluder;
    if (r.source_frame >= 0) e["source_frame"] = r.source_frame;
    else e["source_frame"] = nullptr;
    if (r.onset_frame >= 0) e["onset_frame"] = r.onset_frame;
    else e["onset_frame"] = nullptr;
    e["method"] = source_rule_name(r.method);
    e["frames_used"] = r.frames_used;
    e["faces"] = r.faces;
    e["faces_recovered"] = r.faces_recovered;
    e["faces_unseen"] = r.faces_unseen;
    e["sway_px"] = std::round(r.sway_px * 100.f) / 100.f;
    if (r.parts > 1) {
      nlohmann::ordered_json parts = nlohmann::ordered_json::array();
      for (int p = 0; p < r.parts && p < kMaxHoleParts; ++p) {
        nlohmann::ordered_json q;
        if (r.part_onset_frame[p] >= 0) q["onset_frame"] = r.part_onset_frame[p];
        else q["onset_frame"] = nullptr;
        q["faces"] = r.part_faces[p];
        parts.push_back(std::move(q));
      }
      e["parts"] = std::move(parts);
    }
    regions.push_back(std::move(e));
    if (r.faces_unseen > 0) unseen.push_back(r.region);
  }
  o["regions"] = std::move(regions);
  if (tex.regions > tex.reported_regions()) o["regions_not_listed"] = tex.regions - tex.reported_regions();
  // Regions (some of) whose surface no colour frame showed: coloured from the
  // visible body around them, never from the occluder.
  o["unseen_regions"] = std::move(unseen);
  nlohmann::ordered_json warnings = nlohmann::ordered_json::array();
  for (std::uint32_t bit = 1; bit != 0 && bit <= tex.warnings; bit <<= 1)
    if (tex.warnings & bit) warnings.push_back(track_warning_text(static_cast<TrackWarning>(bit)));
  o["warnings"] = std::move(warnings);
  return o;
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
  const ReconstructStats& s = meta.stats;
  nlohmann::ordered_json counts;
  counts["vertices"] = s.vertices;
  counts["faces"] = s.faces;
  counts["curtain_edges"] = s.curtain_edges;
  counts["holes"] = s.holes;
  counts["holes_filled"] = s.holes_filled;
  counts["holes_partly_filled"] = s.holes_partly_filled;
  counts["holes_left_open"] = s.holes_left_open;
  counts["holes_too_long"] = s.holes_too_long;
  counts["occluders"] = s.occluders;
  counts["samples"] = s.samples;
  counts["triangles"] = s.triangles;
  const TextureRecoveryStats& tex = s.texture;
  // The caller's frame, else the source frame of the first recovered region.
  int occlusion_frame = meta.occlusion_frame;
  for (int i = 0; occlusion_frame < 0 && i < tex.reported_regions(); ++i)
    occlusion_frame = tex.region[static_cast<std::size_t>(i)].faces_recovered > 0
                          ? tex.region[static_cast<std::size_t>(i)].source_frame
                          : -1;
  if (occlusion_frame >= 0)
    counts["occlusion_frame"] = occlusion_frame;
  else
    counts["occlusion_frame"] = nullptr;
  counts["people_found"] = s.people_found;
  j["counts"] = std::move(counts);
  j["floor_removed"] = s.floor_removed;
  j["occlusion"] = occlusion_json(tex);
  if (s.people_found > 1)
    j["note"] = std::to_string(s.people_found) + " people in view; the largest was modelled";
  if (!meta.capture_warnings.empty()) j["capture_warnings"] = meta.capture_warnings;
  return j.dump(2) + "\n";
}

Result<void> write_scan_json(const std::filesystem::path& dir, const ScanMeta& meta) {
  const std::string text = scan_json_text(meta);
  return core::write_file_atomically(dir / "scan.json", std::as_bytes(std::span(text.data(), text.size())));
}

}  // namespace boothscan::core
