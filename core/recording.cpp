#include "core/recording.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <system_error>

#include "core/image_io.h"

namespace boothscan::core {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kFormat = "boothscan-recording";
constexpr const char* kJsonName = "recording.json";
constexpr const char* kBackgroundPath = "depth/background.png";

// A JSON value as the error message quotes it, shortened so a huge array
// does not swamp the message.
std::string quote(const json& value) {
  std::string text = value.dump();
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  return text;
}

// Validation of one recording.json: every message starts with its full path
// and names the field by its JSON path (depth.intrinsics.fx, frames[3].index).
class JsonChecker {
 public:
  explicit JsonChecker(std::string file) : file_(std::move(file)) {}

  std::unexpected<Error> bad(const std::string& field, const std::string& problem) const {
    return fail(Errc::InvalidInput, file_ + ": " + field + " " + problem);
  }

  Result<const json*> member(const json& object, const char* key, const std::string& field) const {
    auto it = object.find(key);
    if (it == object.end()) return bad(field, "is missing");
    return &*it;
  }

  Result<const json*> object(const json& parent, const char* key, const std::string& field) const {
    auto value = member(parent, key, field);
    if (!value) return value;
    if (!(*value)->is_object()) return bad(field, "must be an object (got " + quote(**value) + ")");
    return value;
  }

  Result<double> finite_number(const json& value, const std::string& field) const {
    // JSON has no NaN or infinity literals, but 1e999 parses to infinity.
    if (!value.is_number() || !std::isfinite(value.get<double>()))
      return bad(field, "must be a finite number (got " + quote(value) + ")");
    return value.get<double>();
  }

  Result<double> positive_number(const json& value, const std::string& field) const {
    if (!value.is_number() || !std::isfinite(value.get<double>()) || value.get<double>() <= 0)
      return bad(field, "must be a positive number (got " + quote(value) + ")");
    return value.get<double>();
  }

  Result<std::int64_t> integer(const json& value, const std::string& field, std::int64_t min,
                               std::int64_t max) const {
    const bool in_range = value.is_number_integer() &&
                          !(value.is_number_unsigned() && value.get<std::uint64_t>() > static_cast<std::uint64_t>(max)) &&
                          value.get<std::int64_t>() >= min && value.get<std::int64_t>() <= max;
    if (!in_range)
      return bad(field, "must be an integer in " + std::to_string(min) + ".." + std::to_string(max) + " (got " +
                            quote(value) + ")");
    return value.get<std::int64_t>();
  }

  template <std::size_t N>
  Result<std::array<double, N>> numbers(const json& value, const std::string& field) const {
    if (!value.is_array() || value.size() != N)
      return bad(field, "must be an array of " + std::to_string(N) + " numbers (got " + quote(value) + ")");
    std::array<double, N> out{};
    for (std::size_t i = 0; i < N; ++i) {
      auto number = finite_number(value[i], field + "[" + std::to_string(i) + "]");
      if (!number) return std::unexpected(number.error());
      out[i] = *number;
    }
    return out;
  }

  Result<Intrinsics> intrinsics(const json& parent, const std::string& field) const {
    auto object_value = object(parent, "intrinsics", field);
    if (!object_value) return std::unexpected(object_value.error());
    const json& k = **object_value;
    Intrinsics out;
    double* focal[] = {&out.fx, &out.fy};
    const char* focal_names[] = {"fx", "fy"};
    for (int i = 0; i < 2; ++i) {
      auto value = member(k, focal_names[i], field + "." + focal_names[i]);
      if (!value) return std::unexpected(value.error());
      auto number = positive_number(**value, field + "." + focal_names[i]);
      if (!number) return std::unexpected(number.error());
      *focal[i] = *number;
    }
    double* centre[] = {&out.cx, &out.cy};
    const char* centre_names[] = {"cx", "cy"};
    for (int i = 0; i < 2; ++i) {
      auto value = member(k, centre_names[i], field + "." + centre_names[i]);
      if (!value) return std::unexpected(value.error());
      auto number = finite_number(**value, field + "." + centre_names[i]);
      if (!number) return std::unexpected(number.error());
      *centre[i] = *number;
    }
    int* size[] = {&out.width, &out.height};
    const char* size_names[] = {"width", "height"};
    for (int i = 0; i < 2; ++i) {
      auto value = member(k, size_names[i], field + "." + size_names[i]);
      if (!value) return std::unexpected(value.error());
      auto number = integer(**value, field + "." + size_names[i], 1, INT_MAX);
      if (!number) return std::unexpected(number.error());
      *size[i] = static_cast<int>(*number);
    }
    if (auto it = k.find("distortion"); it != k.end()) {
      auto distortion = numbers<5>(*it, field + ".distortion");
      if (!distortion) return std::unexpected(distortion.error());
      out.distortion = *distortion;
    }
    return out;
  }

  // A path inside the recording directory: relative, no "..". "" = none.
  Result<std::string> relative_path(const json& value, const std::string& field) const {
    if (!value.is_string()) return bad(field, "must be a string (got " + quote(value) + ")");
    const std::string text = value.get<std::string>();
    const fs::path path(text);
    if (path.is_absolute()) return bad(field, "must be relative to the recording directory (got " + quote(value) + ")");
    for (const auto& part : path)
      if (part == "..") return bad(field, "must stay inside the recording directory (got " + quote(value) + ")");
    return text;
  }

 private:
  std::string file_;
};

Result<Recording> parse_recording(const json& root, const fs::path& dir, const JsonChecker& check) {
  if (!root.is_object()) return check.bad("the top level", "must be an object (got " + quote(root) + ")");
  Recording rec;
  rec.dir = dir;

  auto format = check.member(root, "format", "format");
  if (!format) return std::unexpected(format.error());
  if (!(*format)->is_string() || (*format)->get<std::string>() != kFormat)
    return check.bad("format", "must be \"" + std::string(kFormat) + "\" (got " + quote(**format) + ")");

  auto version = check.member(root, "version", "version");
  if (!version) return std::unexpected(version.error());
  if (!(*version)->is_number_integer())
    return check.bad("version", "must be an integer (got " + quote(**version) + ")");
  if (**version != kRecordingVersion)
    return check.bad("version", "is an unknown format version " + quote(**version) + " (this build reads " +
                                    std::to_string(kRecordingVersion) + ")");

  auto depth = check.object(root, "depth", "depth");
  if (!depth) return std::unexpected(depth.error());
  auto depth_k = check.intrinsics(**depth, "depth.intrinsics");
  if (!depth_k) return std::unexpected(depth_k.error());
  rec.depth_intrinsics = *depth_k;
  if (auto it = (*depth)->find("scale_mm"); it != (*depth)->end()) {
    auto scale = check.positive_number(*it, "depth.scale_mm");
    if (!scale) return std::unexpected(scale.error());
    rec.depth_scale_mm = *scale;
  }

  auto color = check.object(root, "color", "color");
  if (!color) return std::unexpected(color.error());
  auto color_k = check.intrinsics(**color, "color.intrinsics");
  if (!color_k) return std::unexpected(color_k.error());
  rec.color_intrinsics = *color_k;

  const auto registered_it = root.find("registered");
  const auto extrinsic_it = root.find("depth_to_color");
  if (registered_it != root.end() && !registered_it->is_boolean())
    return check.bad("registered", "must be true or false (got " + quote(*registered_it) + ")");
  if (registered_it == root.end() && extrinsic_it == root.end())
    return check.bad("registered", "is missing (and there is no depth_to_color)");
  rec.registration.registered = registered_it != root.end() && registered_it->get<bool>();
  if (!rec.registration.registered) {
    if (extrinsic_it == root.end()) return check.bad("depth_to_color", "is missing but registered is false");
    if (!extrinsic_it->is_object())
      return check.bad("depth_to_color", "must be an object (got " + quote(*extrinsic_it) + ")");
    auto r = check.member(*extrinsic_it, "R", "depth_to_color.R");
    if (!r) return std::unexpected(r.error());
    auto rotation = check.numbers<9>(**r, "depth_to_color.R");
    if (!rotation) return std::unexpected(rotation.error());
    rec.registration.rotation = *rotation;
    auto t = check.member(*extrinsic_it, "t_m", "depth_to_color.t_m");
    if (!t) return std::unexpected(t.error());
    auto translation = check.numbers<3>(**t, "depth_to_color.t_m");
    if (!translation) return std::unexpected(translation.error());
    rec.registration.translation_m = *translation;
  }

  if (auto it = root.find("background"); it != root.end()) {
    auto background = check.relative_path(*it, "background");
    if (!background) return std::unexpected(background.error());
    rec.background = *background;
  }

  auto frames = check.member(root, "frames", "frames");
  if (!frames) return std::unexpected(frames.error());
  if (!(*frames)->is_array() || (*frames)->empty())
    return check.bad("frames", "must be a non-empty array (got " + quote(**frames) + ")");
  rec.frames.reserve((*frames)->size());
  for (std::size_t i = 0; i < (*frames)->size(); ++i) {
    const json& entry = (**frames)[i];
    const std::string field = "frames[" + std::to_string(i) + "]";
    if (!entry.is_object()) return check.bad(field, "must be an object (got " + quote(entry) + ")");
    RecordingFrame frame;
    auto index_value = check.member(entry, "index", field + ".index");
    if (!index_value) return std::unexpected(index_value.error());
    auto index = check.integer(**index_value, field + ".index", 0, INT_MAX);
    if (!index) return std::unexpected(index.error());
    frame.index = static_cast<int>(*index);
    if (const RecordingFrame* earlier = rec.find(frame.index); earlier != nullptr)
      return check.bad(field + ".index",
                       "repeats frame index " + std::to_string(frame.index) + " (also frames[" +
                           std::to_string(earlier - rec.frames.data()) + "])");
    if (auto it = entry.find("t_us"); it != entry.end()) {
      auto t_us = check.integer(*it, field + ".t_us", INT64_MIN, INT64_MAX);
      if (!t_us) return std::unexpected(t_us.error());
      frame.t_us = *t_us;
    }
    if (auto it = entry.find("depth"); it != entry.end()) {
      auto path = check.relative_path(*it, field + ".depth");
      if (!path) return std::unexpected(path.error());
      frame.depth = *path;
    }
    if (auto it = entry.find("color"); it != entry.end()) {
      auto path = check.relative_path(*it, field + ".color");
      if (!path) return std::unexpected(path.error());
      frame.color = *path;
    }
    rec.frames.push_back(std::move(frame));
  }

  auto capture = check.member(root, "capture_frame", "capture_frame");
  if (!capture) return std::unexpected(capture.error());
  auto capture_index = check.integer(**capture, "capture_frame", 0, INT_MAX);
  if (!capture_index) return std::unexpected(capture_index.error());
  rec.capture_frame = static_cast<int>(*capture_index);
  const RecordingFrame* capture_frame = rec.find(rec.capture_frame);
  if (capture_frame == nullptr)
    return check.bad("capture_frame", std::to_string(rec.capture_frame) + " is not the index of any frame");
  if (capture_frame->depth.empty())
    return check.bad("capture_frame", std::to_string(rec.capture_frame) + " names a frame without depth");
  return rec;
}

Result<const RecordingFrame*> frame_of(const Recording& rec, int index) {
  if (const RecordingFrame* frame = rec.find(index); frame != nullptr) return frame;
  const std::string where = rec.dir.string() + ": ";
  if (rec.frames.empty()) return fail(Errc::InvalidInput, where + "no frame with index " + std::to_string(index) + " (no frames)");
  const auto [lo, hi] = std::minmax_element(rec.frames.begin(), rec.frames.end(),
                                            [](const auto& a, const auto& b) { return a.index < b.index; });
  if (index < lo->index || index > hi->index)
    return fail(Errc::InvalidInput, where + "frame index " + std::to_string(index) + " out of range (frames " +
                                        std::to_string(lo->index) + ".." + std::to_string(hi->index) + ")");
  return fail(Errc::InvalidInput, where + "no frame with index " + std::to_string(index));
}

std::uint16_t clamp_depth(double value) {
  if (!(value > 0)) return 0;
  return static_cast<std::uint16_t>(std::min(65535.0, std::round(value)));
}

Result<void> read_depth_file(const Recording& rec, const std::string& relative, DepthImage& into) {
  const ExpectedSize expect{rec.depth_intrinsics.width, rec.depth_intrinsics.height, "the depth intrinsics"};
  if (auto ok = read_png16(rec.dir / relative, into, expect); !ok) return ok;
  if (rec.depth_scale_mm != 1.0) {
    auto view = into.view();
    for (int y = 0; y < view.height; ++y)
      for (std::uint16_t& v : std::span(view.row(y), static_cast<std::size_t>(view.width)))
        v = clamp_depth(v * rec.depth_scale_mm);
  }
  return {};
}

nlohmann::ordered_json intrinsics_json(const Intrinsics& k) {
  nlohmann::ordered_json out = {{"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx}, {"cy", k.cy},
                                {"width", k.width}, {"height", k.height}};
  if (std::any_of(k.distortion.begin(), k.distortion.end(), [](double d) { return d != 0; }))
    out["distortion"] = k.distortion;
  return out;
}

std::string frame_file(const char* folder, int index, const char* extension) {
  char name[48];
  std::snprintf(name, sizeof name, "%s/%06d.%s", folder, index, extension);
  return name;
}

}  // namespace

const RecordingFrame* Recording::find(int index) const noexcept {
  // Frames are usually stored in index order starting at 0: try that first.
  if (index >= 0 && static_cast<std::size_t>(index) < frames.size() && frames[static_cast<std::size_t>(index)].index == index)
    return &frames[static_cast<std::size_t>(index)];
  for (const RecordingFrame& frame : frames)
    if (frame.index == index) return &frame;
  return nullptr;
}

Result<Recording> read_recording(const fs::path& dir) {
  const fs::path file = dir / kJsonName;
  std::ifstream in(file, std::ios::binary);
  if (!in) return fail(Errc::Io, file.string() + ": cannot open (" + std::generic_category().message(errno) + ")");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return fail(Errc::Io, file.string() + ": read failed");
  const JsonChecker check(file.string());
  try {
    const json root = json::parse(text);
    return parse_recording(root, dir, check);
  } catch (const json::parse_error& e) {
    return fail(Errc::InvalidInput, file.string() + ": not valid JSON at byte " + std::to_string(e.byte) + " (" +
                                        e.what() + ")");
  } catch (const std::exception& e) {
    return fail(Errc::InvalidInput, file.string() + ": " + e.what());
  }
}

Result<void> load_depth(const Recording& recording, int frame_index, DepthImage& into) {
  auto frame = frame_of(recording, frame_index);
  if (!frame) return std::unexpected(frame.error());
  if ((*frame)->depth.empty())
    return fail(Errc::InvalidInput, recording.dir.string() + ": frame " + std::to_string(frame_index) + " has no depth");
  return read_depth_file(recording, (*frame)->depth, into);
}

Result<void> load_color(const Recording& recording, int frame_index, ColorImage& into) {
  auto frame = frame_of(recording, frame_index);
  if (!frame) return std::unexpected(frame.error());
  if ((*frame)->color.empty())
    return fail(Errc::InvalidInput,
                recording.dir.string() + ": frame " + std::to_string(frame_index) + " has no colour");
  const Intrinsics& k = recording.color_intrinsics;
  return read_color(recording.dir / (*frame)->color, into, ExpectedSize{k.width, k.height, "the colour intrinsics"});
}

Result<void> load_background(const Recording& recording, DepthImage& into) {
  if (recording.background.empty())
    return fail(Errc::InvalidInput, (recording.dir / kJsonName).string() + ": background is not set");
  return read_depth_file(recording, recording.background, into);
}

// ---------------------------------------------------------------- writer

Result<RecordingWriter> RecordingWriter::create(const fs::path& dir, const Recording& header,
                                                ColorFormat color_format) {
  const std::string where = dir.string() + ": ";
  if (!header.depth_intrinsics.valid()) return fail(Errc::InvalidInput, where + "depth intrinsics are not valid");
  if (!header.color_intrinsics.valid()) return fail(Errc::InvalidInput, where + "colour intrinsics are not valid");
  if (!std::isfinite(header.depth_scale_mm) || header.depth_scale_mm <= 0)
    return fail(Errc::InvalidInput, where + "depth scale_mm must be a positive number");
  const Registration& reg = header.registration;
  if (!std::all_of(reg.rotation.begin(), reg.rotation.end(), [](double v) { return std::isfinite(v); }) ||
      !std::all_of(reg.translation_m.begin(), reg.translation_m.end(), [](double v) { return std::isfinite(v); }))
    return fail(Errc::InvalidInput, where + "depth_to_color must be finite");
  for (const char* sub : {"", "depth", "color"}) {
    std::error_code ec;
    fs::create_directories(dir / sub, ec);
    if (ec) return fail(Errc::Io, (dir / sub).string() + ": cannot create directory (" + ec.message() + ")");
  }
  RecordingWriter writer;
  writer.recording_ = header;
  writer.recording_.dir = dir;
  writer.recording_.frames.clear();
  writer.recording_.background.clear();
  writer.color_format_ = color_format;
  return writer;
}

Result<void> RecordingWriter::write_depth(const fs::path& relative, DepthView depth_mm) {
  const fs::path path = recording_.dir / relative;
  const Intrinsics& k = recording_.depth_intrinsics;
  if (depth_mm.width != k.width || depth_mm.height != k.height)
    return fail(Errc::InvalidInput, path.string() + ": depth image is " + std::to_string(depth_mm.width) + "x" +
                                        std::to_string(depth_mm.height) + " but the depth intrinsics say " +
                                        std::to_string(k.width) + "x" + std::to_string(k.height));
  if (recording_.depth_scale_mm == 1.0) return write_png16(path, depth_mm);
  if (scaled_.capacity() == 0) scaled_.allocate(k.width, k.height);
  auto out = scaled_.view();
  for (int y = 0; y < k.height; ++y)
    for (int x = 0; x < k.width; ++x) out.at(x, y) = clamp_depth(depth_mm.at(x, y) / recording_.depth_scale_mm);
  return write_png16(path, scaled_.view());
}

Result<void> RecordingWriter::add_frame(int index, std::int64_t t_us, DepthView depth_mm, ColorView color) {
  const std::string where = recording_.dir.string() + ": ";
  if (finished_) return fail(Errc::InvalidInput, where + "recording already finished");
  if (index < 0) return fail(Errc::InvalidInput, where + "frame index " + std::to_string(index) + " is negative");
  if (recording_.find(index) != nullptr)
    return fail(Errc::InvalidInput, where + "frame index " + std::to_string(index) + " added twice");
  RecordingFrame frame;
  frame.index = index;
  frame.t_us = t_us;
  if (!depth_mm.empty()) {
    const std::string relative = frame_file("depth", index, "png");
    if (auto ok = write_depth(relative, depth_mm); !ok) return ok;
    frame.depth = relative;
  }
  if (!color.empty()) {
    const Intrinsics& k = recording_.color_intrinsics;
    const bool jpeg = color_format_ == ColorFormat::Jpeg;
    const std::string relative = frame_file("color", index, jpeg ? "jpg" : "png");
    const fs::path path = recording_.dir / relative;
    if (color.width != k.width || color.height != k.height)
      return fail(Errc::InvalidInput, path.string() + ": colour image is " + std::to_string(color.width) + "x" +
                                          std::to_string(color.height) + " but the colour intrinsics say " +
                                          std::to_string(k.width) + "x" + std::to_string(k.height));
    auto ok = jpeg ? write_jpeg_color(path, color) : write_png_color(path, color);
    if (!ok) return ok;
    frame.color = relative;
  }
  recording_.frames.push_back(std::move(frame));
  return {};
}

Result<void> RecordingWriter::set_background(DepthView depth_mm) {
  if (finished_) return fail(Errc::InvalidInput, recording_.dir.string() + ": recording already finished");
  if (auto ok = write_depth(kBackgroundPath, depth_mm); !ok) return ok;
  recording_.background = kBackgroundPath;
  return {};
}

Result<void> RecordingWriter::finish() {
  const fs::path file = recording_.dir / kJsonName;
  if (finished_) return fail(Errc::InvalidInput, file.string() + ": recording already finished");
  const RecordingFrame* capture = recording_.find(recording_.capture_frame);
  if (capture == nullptr || capture->depth.empty())
    return fail(Errc::InvalidInput, file.string() + ": capture_frame " + std::to_string(recording_.capture_frame) +
                                        " is not a frame with depth");
  // ordered_json keeps the documented key order; nlohmann prints doubles in
  // their shortest round-trip form, so the bytes depend only on the values.
  nlohmann::ordered_json root;
  root["format"] = kFormat;
  root["version"] = kRecordingVersion;
  root["depth"] = {{"intrinsics", intrinsics_json(recording_.depth_intrinsics)},
                   {"scale_mm", recording_.depth_scale_mm}};
  root["color"] = {{"intrinsics", intrinsics_json(recording_.color_intrinsics)}};
  root["registered"] = recording_.registration.registered;
  if (!recording_.registration.registered)
    root["depth_to_color"] = {{"R", recording_.registration.rotation}, {"t_m", recording_.registration.translation_m}};
  root["capture_frame"] = recording_.capture_frame;
  if (!recording_.background.empty()) root["background"] = recording_.background;
  nlohmann::ordered_json frames = nlohmann::ordered_json::array();
  for (const RecordingFrame& frame : recording_.frames) {
    nlohmann::ordered_json entry = {{"index", frame.index}, {"t_us", frame.t_us}};
    if (!frame.depth.empty()) entry["depth"] = frame.depth;
    if (!frame.color.empty()) entry["color"] = frame.color;
    frames.push_back(std::move(entry));
  }
  root["frames"] = std::move(frames);
  const std::string text = root.dump(2) + "\n";
  if (auto ok = write_file_atomically(file, std::as_bytes(std::span(text))); !ok) return ok;
  finished_ = true;
  return {};
}

}  // namespace boothscan::core
