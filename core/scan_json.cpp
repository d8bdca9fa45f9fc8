#include "core/scan_json.h"

#include <cmath>
#include <cstdio>
#include <ctime>
#include <nlohmann/json.hpp>

namespace boothscan::core {

std::string iso8601_utc(std::int64_t unix_ms) {
  const std::time_t seconds = static_cast<std::time_t>(unix_ms / 1000);
  std::tm tm{};
  gmtime_r(&seconds, &tm);
  char text[80];
  std::snprintf(text, sizeof text, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1,
                tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(unix_ms % 1000));
  return text;
}

std::string scan_json(const ScanInfo& info, const ReconstructStats& stats) {
  nlohmann::ordered_json j;
  j["format"] = "boothscan-scan";
  j["version"] = 1;
  j["id"] = info.id;
  j["time"] = iso8601_utc(info.time_unix_ms);
  j["software"] = std::string("boothscan ") + BOOTHSCAN_VERSION;
  j["config_digest"] = info.config_digest;
  j["camera"] = info.camera;
  if (!info.source.empty()) j["source"] = info.source;
  j["capture_frame"] = info.capture_frame;
  nlohmann::ordered_json timings;
  for (std::size_t i = 0; i < kStageCount; ++i) {
    const Stage stage = static_cast<Stage>(i);
    // Rounded to microseconds: enough, and keeps the file readable.
    timings[stage_name(stage)] = std::round(stats.timings[stage] * 1000.0) / 1000.0;
  }
  timings["total"] = std::round(stats.timings.total_ms() * 1000.0) / 1000.0;
  j["timings_ms"] = timings;
  j["counts"] = {{"vertices", stats.vertices},
                 {"faces", stats.faces},
                 {"samples", stats.samples},
                 {"contour_points", stats.contour_points},
                 {"curtain_edges", stats.curtain_edges},
                 {"curtain_faces_removed", stats.curtain_faces_removed},
                 {"occluders", stats.occluders},
                 {"holes", stats.holes},
                 {"holes_filled", stats.holes_filled},
                 {"holes_too_long", stats.holes_too_long},
                 {"repair_triangles", stats.repair_triangles}};
  j["people_found"] = stats.people_found;
  if (stats.people_found > 1)
    j["note"] = std::to_string(stats.people_found) + " people in view; the largest was modelled";
  j["floor_removed"] = stats.floor_removed;
  return j.dump(2) + "\n";
}

}  // namespace boothscan::core
