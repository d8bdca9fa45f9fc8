// tests/system/scan_check.h — what a complete scan directory must hold, read
// back with real parsers: scan.json (JSON, its id = the directory name), the
// OBJ (every face index within the vertex, texture and normal counts, its
// mtllib present), the MTL (every map_Kd present) and every PNG decodable.
// Returns "" for a sound scan, else what is wrong (for a test message).
#pragma once

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "core/image_io.h"

namespace boothscan::system_test {

inline std::string check_obj(const std::filesystem::path& obj) {
  std::ifstream in(obj);
  if (!in) return obj.string() + ": cannot open";
  long v = 0, vt = 0, vn = 0, faces = 0;
  std::string line, mtllib;
  for (long no = 1; std::getline(in, line); ++no) {
    std::istringstream s(line);
    std::string tag;
    s >> tag;
    if (tag == "v") ++v;
    else if (tag == "vt") ++vt;
    else if (tag == "vn") ++vn;
    else if (tag == "mtllib") s >> mtllib;
    else if (tag == "f") {
      ++faces;
      int corners = 0;
      for (std::string c; s >> c; ++corners) {
        long idx[3] = {0, 0, 0};
        const long limit[3] = {v, vt, vn};
        std::size_t at = 0;
        for (int k = 0; k < 3 && at <= c.size(); ++k) {
          const std::size_t slash = c.find('/', at);
          const std::string part = c.substr(at, slash == std::string::npos ? std::string::npos : slash - at);
          if (!part.empty()) idx[k] = std::stol(part);
          if (!part.empty() && (idx[k] < 1 || idx[k] > limit[k]))
            return obj.string() + ":" + std::to_string(no) + ": index " + part + " outside 1.." +
                   std::to_string(limit[k]);
          if (slash == std::string::npos) break;
          at = slash + 1;
        }
        if (idx[0] == 0) return obj.string() + ":" + std::to_string(no) + ": a corner without a vertex";
      }
      if (corners < 3) return obj.string() + ":" + std::to_string(no) + ": a face of " + std::to_string(corners) + " corners";
    }
  }
  if (v == 0 || faces == 0) return obj.string() + ": no vertices or no faces";
  if (!mtllib.empty() && !std::filesystem::exists(obj.parent_path() / mtllib))
    return obj.string() + ": mtllib " + mtllib + " missing";
  return {};
}

inline std::string check_scan_dir(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::ifstream j(dir / "scan.json");
  if (!j) return (dir / "scan.json").string() + ": missing";
  const auto meta = nlohmann::json::parse(j, nullptr, false);
  if (meta.is_discarded()) return (dir / "scan.json").string() + ": not JSON";
  if (meta.value("id", "") != dir.filename().string())
    return (dir / "scan.json").string() + ": id " + meta.value("id", "?") + " in directory " + dir.filename().string();
  if (!fs::exists(dir / "model.obj")) return dir.string() + ": no model.obj";
  if (auto e = check_obj(dir / "model.obj"); !e.empty()) return e;
  std::error_code ec;
  for (auto& e : fs::recursive_directory_iterator(dir, ec)) {
    const fs::path p = e.path();
    if (p.extension() == ".mtl") {
      std::ifstream m(p);
      bool has_material = false;
      for (std::string line; std::getline(m, line);) {
        if (line.starts_with("newmtl ")) has_material = true;
        if (line.starts_with("map_Kd ") && !fs::exists(p.parent_path() / line.substr(7)))
          return p.string() + ": " + line + " missing";
      }
      if (!has_material) return p.string() + ": no newmtl";
    } else if (p.extension() == ".png") {
      // read_color decodes every PNG colour type (16-bit grey depth too).
      core::ColorImage color;
      if (auto c = core::read_color(p, color); !c) return p.string() + ": not a readable PNG: " + c.error().message;
    }
  }
  return {};
}

}  // namespace boothscan::system_test
