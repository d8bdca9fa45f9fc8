#include "tools/synth/writer.h"

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <system_error>

#include "core/image_io.h"
#include "core/recording.h"

namespace boothscan::synth {
namespace {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

ordered_json arm_json(const ArmPose& a) {
  return {{"abduction_deg", a.abduction_deg},
          {"flexion_deg", a.flexion_deg},
          {"rotation_deg", a.rotation_deg},
          {"elbow_deg", a.elbow_deg}};
}

ordered_json pose_json(const BodyPose& p) {
  return {{"root_offset_m", {p.root_offset_m.x, p.root_offset_m.z}},
          {"yaw_deg", p.yaw_deg},
          {"left_arm", arm_json(p.left)},
          {"right_arm", arm_json(p.right)}};
}

ordered_json sensor_json(const SensorParams& s) {
  return {{"min_range_m", s.min_range_m},
          {"max_range_m", s.max_range_m},
          {"depth_noise", s.depth_noise},
          {"noise_sigma_mm_at_1m", s.noise_sigma_mm_at_1m},
          {"noise_model", "sigma_mm = noise_sigma_mm_at_1m * z_m^2"},
          {"dropouts", s.dropouts},
          {"dropout_fraction", s.dropout_fraction},
          {"edge_loss", s.edge_loss},
          {"edge_jump_mm", s.edge_jump_mm},
          {"edge_loss_probability", s.edge_loss_probability},
          {"flying_pixels", s.flying_pixels},
          {"flying_probability", s.flying_probability},
          {"bad_pixels", s.bad_pixels},
          {"bad_pixel_fraction", s.bad_pixel_fraction},
          {"depth_8bit", s.depth_8bit},
          {"depth8_step_mm", s.depth8_step_mm},
          {"color_noise", s.color_noise},
          {"color_noise_sigma", s.color_noise_sigma},
          {"exposure_jitter", s.exposure_jitter},
          {"exposure_jitter_amount", s.exposure_jitter_amount}};
}

ordered_json parts_json(const std::vector<Part>& parts) {
  ordered_json names = ordered_json::array();
  for (Part p : parts) names.push_back(part_name(p));
  return names;
}

core::Result<void> write_text(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) return core::fail(core::Errc::Io, tmp.string() + ": cannot open for writing");
    f << text;
    f.flush();
    if (!f) return core::fail(core::Errc::Io, tmp.string() + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return core::fail(core::Errc::Io, path.string() + ": cannot rename into place (" + ec.message() + ")");
  return {};
}

std::string frame_name(int index) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%06d.png", index);
  return buf;
}

}  // namespace

std::string truth_json(const SynthParams& p, const SynthOutput& out) {
  const core::Intrinsics& k = out.intrinsics;
  ordered_json j;
  j["format"] = "boothscan-synth-truth";
  j["version"] = 1;
  j["generator"] = std::string("boothscan ") + BOOTHSCAN_VERSION;
  j["params"] = {{"scenario", scenario_name(p.scenario)},
                 {"booth", booth_name(p.booth)},
                 {"seed", p.seed},
                 {"frames", p.frames},
                 {"fps", p.fps},
                 {"width", p.width},
                 {"height", p.height},
                 {"distance_m", p.distance_m},
                 {"camera_height_m", p.camera_height_m},
                 {"vertical_fov_deg", p.vertical_fov_deg},
                 {"wall_gap_m", p.wall_gap_m},
                 {"sway", p.sway},
                 {"sway_m", p.sway_m},
                 {"sway_deg", p.sway_deg},
                 {"onset_min_pixels", p.onset_min_pixels},
                 {"body", {{"height_m", p.body.height_m}, {"girth", p.body.girth}}},
                 {"sensor", sensor_json(p.sensor)}};
  j["intrinsics"] = {{"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx}, {"cy", k.cy}, {"width", k.width}, {"height", k.height}};
  j["camera_frame"] = "x right, y down, z forward, metres; the colour camera is registered (same grid)";
  ordered_json booth = {{"kind", booth_name(p.booth)}};
  if (p.booth != BoothKind::Open) booth["wall_z_m"] = p.distance_m + p.wall_gap_m;
  if (p.booth == BoothKind::WallFloor) booth["floor_y_m"] = p.camera_height_m;
  j["booth"] = booth;
  j["capture_frame"] = out.truth.capture_frame;

  ordered_json labels = ordered_json::array();
  for (int i = 0; i < kPartCount; ++i) labels.push_back({{"id", i}, {"name", part_name(static_cast<Part>(i))}});
  j["labels"] = labels;

  ordered_json occluders = ordered_json::array();
  for (const OccluderTruth& o : out.truth.occluders) {
    ordered_json ids = ordered_json::array();
    for (Part part : o.parts) ids.push_back(static_cast<int>(part));
    occluders.push_back({{"name", o.name},
                         {"parts", parts_json(o.parts)},
                         {"part_ids", ids},
                         {"attached_to", part_name(o.attached_to)},
                         {"onset_frame", o.onset_frame},
                         {"hidden_body_pixels", o.hidden_body_pixels},
                         {"hidden_torso_pixels", o.hidden_torso_pixels},
                         {"hidden_pixels_per_frame", o.hidden_pixels_per_frame}});
  }
  j["occluders"] = occluders;
  j["occlusion_onset_rule"] =
      "first frame where the occluder's parts cover at least onset_min_pixels pixels whose ray, without them, "
      "meets the body (its own upper arm excluded); -1 = never";

  ordered_json enc;
  if (p.sensor.depth_8bit) {
    enc = {{"kind", "8bit"},
           {"step_mm", p.sensor.depth8_step_mm},
           {"recording_scale_mm", p.sensor.depth8_step_mm},
           {"recording", "depth/NNNNNN.png holds v = mm / step_mm (1..255, 0 = no data); mm = v * scale_mm"},
           {"camera_code", "truth/depth8/NNNNNN.png holds g = 256 - mm / step_mm (near = bright, 0 = no data); "
                           "mm = (256 - g) * step_mm"},
           {"range_mm", {p.sensor.depth8_step_mm, 255 * p.sensor.depth8_step_mm}}};
  } else {
    enc = {{"kind", "16bit_mm"}, {"recording_scale_mm", 1.0}};
  }
  j["depth_encoding"] = enc;

  ordered_json files = {{"labels", "truth/labels.png"},
                        {"visible_depth", "truth/visible_depth.png"},
                        {"visible_color", "truth/visible_color.png"},
                        {"hidden_depth", "truth/hidden_depth.png"},
                        {"hidden_color", "truth/hidden_color.png"},
                        {"hidden_labels", "truth/hidden_labels.png"}};
  if (p.sensor.depth_8bit) files["depth8"] = "truth/depth8/NNNNNN.png";
  j["files"] = files;

  ordered_json frames = ordered_json::array();
  for (const SynthFrame& f : out.frames) frames.push_back({{"index", f.index}, {"t_us", f.t_us}, {"pose", pose_json(f.pose)}});
  j["frames"] = frames;
  return j.dump(2) + "\n";
}

core::Result<void> write_synth_output(const SynthParams& params, const SynthOutput& out, const fs::path& dir) {
  if (params.capture_frame_only)
    return core::fail(core::Errc::InvalidInput,
                      dir.string() + ": a capture-frame-only render is not a whole recording (capture_frame_only)");
  core::Recording header;
  header.depth_intrinsics = out.intrinsics;
  header.color_intrinsics = out.intrinsics;
  header.depth_scale_mm = params.sensor.depth_8bit ? params.sensor.depth8_step_mm : 1.0;
  header.registration.registered = true;
  header.capture_frame = out.truth.capture_frame;
  auto writer = core::RecordingWriter::create(dir, header);
  if (!writer) return std::unexpected(writer.error());
  for (const SynthFrame& f : out.frames)
    if (auto r = writer->add_frame(f.index, f.t_us, f.depth_mm.view(), f.color.view()); !r) return r;
  if (!out.background_mm.empty())
    if (auto r = writer->set_background(out.background_mm.view()); !r) return r;

  const fs::path truth = dir / "truth";
  std::error_code ec;
  fs::create_directories(truth, ec);
  if (ec) return core::fail(core::Errc::Io, truth.string() + ": cannot create directory (" + ec.message() + ")");
  const SynthTruth& t = out.truth;
  for (auto r : {core::write_png8(truth / "labels.png", t.labels.view()),
                 core::write_png16(truth / "visible_depth.png", t.visible_depth_mm.view()),
                 core::write_png_color(truth / "visible_color.png", t.visible_color.view()),
                 core::write_png16(truth / "hidden_depth.png", t.hidden_depth_mm.view()),
                 core::write_png_color(truth / "hidden_color.png", t.hidden_color.view()),
                 core::write_png8(truth / "hidden_labels.png", t.hidden_labels.view())})
    if (!r) return r;
  if (!out.depth8.empty()) {
    fs::create_directories(truth / "depth8", ec);
    if (ec) return core::fail(core::Errc::Io, (truth / "depth8").string() + ": cannot create directory");
    for (std::size_t i = 0; i < out.depth8.size(); ++i)
      if (auto r = core::write_png8(truth / "depth8" / frame_name(out.frames[i].index), out.depth8[i].view()); !r)
        return r;
  }
  if (auto r = write_text(truth / "truth.json", truth_json(params, out)); !r) return r;
  // recording.json last: a directory without it is not a recording.
  return writer->finish();
}

core::Result<void> write_synth_recording(const SynthParams& params, const fs::path& dir) {
  auto out = render_sequence(params);
  if (!out) return std::unexpected(out.error());
  return write_synth_output(params, *out, dir);
}

}  // namespace boothscan::synth
