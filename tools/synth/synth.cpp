#include "tools/synth/synth.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <numbers>

#include "core/limits.h"
#include "tools/synth/ray_cast.h"
#include "tools/synth/rng.h"
#include "tools/synth/shading.h"

namespace boothscan::synth {

std::string_view booth_name(BoothKind booth) noexcept {
  switch (booth) {
    case BoothKind::Open: return "open";
    case BoothKind::Wall: return "wall";
    case BoothKind::WallFloor: return "wall-floor";
  }
  return "";
}

std::optional<BoothKind> parse_booth(std::string_view name) noexcept {
  for (BoothKind b : {BoothKind::Open, BoothKind::Wall, BoothKind::WallFloor})
    if (booth_name(b) == name) return b;
  return std::nullopt;
}

namespace {

using core::Errc;
using core::fail;

std::string num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}

bool within(double x, double lo, double hi) { return std::isfinite(x) && x >= lo && x <= hi; }

core::Result<void> check(bool ok, const char* what, double value, const char* range) {
  if (ok) return {};
  return fail(Errc::InvalidInput, std::string("synth: ") + what + " = " + num(value) + " is out of range (" + range + ")");
}

Part part_of(const Scene& scene, const Hit& hit) {
  return hit.id < scene.primitives.size() ? scene.primitives[hit.id].part : Part::Background;
}

void labels_from(const Scene& scene, const HitBuffer& hits, core::GreyImage& out) {
  out.allocate(hits.width, hits.height);
  for (int y = 0; y < hits.height; ++y)
    for (int x = 0; x < hits.width; ++x) out.at(x, y) = static_cast<std::uint8_t>(part_of(scene, hits.at(x, y)));
}

void depth_buffer(const HitBuffer& hits, std::vector<float>& z) {
  z.resize(hits.hits.size());
  for (std::size_t i = 0; i < z.size(); ++i) z[i] = hits.hits[i].z_m;
}

BodyPose frame_pose(const SynthParams& params, const Scenario& scenario, int k) {
  const double f = params.frames > 1 ? static_cast<double>(k) / (params.frames - 1) : 1.0;
  BodyPose pose = pose_at(scenario, f);
  if (params.sway) {
    // A slow drift and turn with seeded phases, starting from the scenario's pose.
    const Rng rng(params.seed, 0, Stream::Sway);
    const double p1 = 2 * std::numbers::pi * rng.uniform(0), p2 = 2 * std::numbers::pi * rng.uniform(1);
    pose.root_offset_m.x += params.sway_m * (std::sin(1.5 * std::numbers::pi * f + p1) - std::sin(p1));
    pose.yaw_deg += params.sway_deg * (std::sin(std::numbers::pi * f + p2) - std::sin(p2));
  }
  return pose;
}

}  // namespace

core::Result<void> validate(const SynthParams& p) {
  const core::Limits limits;
  if (p.width > limits.max_width || p.height > limits.max_height)
    return fail(Errc::LimitExceeded, "synth: size " + std::to_string(p.width) + "x" + std::to_string(p.height) +
                                         " exceeds the largest supported " + std::to_string(limits.max_width) + "x" +
                                         std::to_string(limits.max_height) +
                                         " (core.limits.max_width x core.limits.max_height)");
  if (p.width < kMinWidth || p.height < kMinHeight)
    return fail(Errc::InvalidInput, "synth: size " + std::to_string(p.width) + "x" + std::to_string(p.height) +
                                        " is smaller than the smallest supported " + std::to_string(kMinWidth) + "x" +
                                        std::to_string(kMinHeight));
  if (p.frames < 1 || p.frames > kMaxFrames)
    return fail(Errc::InvalidInput, "synth: frames = " + std::to_string(p.frames) + " is out of range (1.." +
                                        std::to_string(kMaxFrames) + ")");
  const SensorParams& s = p.sensor;
  for (auto r : {check(within(p.fps, 1, 240), "fps", p.fps, "1..240"),
                 check(within(p.distance_m, 1.5, 2.5), "distance_m", p.distance_m, "1.5..2.5"),
                 check(within(p.camera_height_m, 0.5, 1.5), "camera_height_m", p.camera_height_m, "0.5..1.5"),
                 check(within(p.vertical_fov_deg, 30, 100), "vertical_fov_deg", p.vertical_fov_deg, "30..100"),
                 check(within(p.wall_gap_m, 0.4, 2.0), "wall_gap_m", p.wall_gap_m, "0.4..2.0"),
                 check(within(p.sway_m, 0, 0.2), "sway_m", p.sway_m, "0..0.2"),
                 check(within(p.sway_deg, 0, 20), "sway_deg", p.sway_deg, "0..20"),
                 check(p.onset_min_pixels >= 1, "onset_min_pixels", p.onset_min_pixels, ">= 1"),
                 check(within(p.body.height_m, 1.2, 2.2), "body.height_m", p.body.height_m, "1.2..2.2"),
                 check(within(p.body.girth, 0.7, 1.5), "body.girth", p.body.girth, "0.7..1.5"),
                 check(within(s.min_range_m, 0.1, 1.4) && within(s.max_range_m, 2.0, 10.0) , "sensor range",
                       s.max_range_m, "min 0.1..1.4, max 2..10 m"),
                 check(within(s.noise_sigma_mm_at_1m, 0, 50), "sensor.noise_sigma_mm_at_1m", s.noise_sigma_mm_at_1m,
                       "0..50"),
                 check(within(s.dropout_fraction, 0, 1), "sensor.dropout_fraction", s.dropout_fraction, "0..1"),
                 check(within(s.edge_jump_mm, 1, 1000), "sensor.edge_jump_mm", s.edge_jump_mm, "1..1000"),
                 check(within(s.edge_loss_probability, 0, 1) && within(s.flying_probability, 0, 1) &&
                           s.edge_loss_probability + s.flying_probability <= 1,
                       "sensor.edge_loss_probability + flying_probability",
                       s.edge_loss_probability + s.flying_probability, "each 0..1, sum <= 1"),
                 check(within(s.bad_pixel_fraction, 0, 0.1), "sensor.bad_pixel_fraction", s.bad_pixel_fraction,
                       "0..0.1"),
                 check(within(s.depth8_step_mm, 1, 100), "sensor.depth8_step_mm", s.depth8_step_mm, "1..100"),
                 check(within(s.color_noise_sigma, 0, 50), "sensor.color_noise_sigma", s.color_noise_sigma, "0..50"),
                 check(within(s.exposure_jitter_amount, 0, 0.5), "sensor.exposure_jitter_amount", s.exposure_jitter_amount, "0..0.5")})
    if (!r) return r;
  return {};
}

core::Intrinsics intrinsics(const SynthParams& p) {
  const double tan_half = std::tan(deg_to_rad(p.vertical_fov_deg) / 2);
  const double span = std::min<double>(p.height, 1.3 * p.width);
  const double f = 0.5 * span / tan_half;
  core::Intrinsics k;
  k.fx = k.fy = f;
  k.cx = (p.width - 1) / 2.0;
  k.cy = (p.height - 1) / 2.0;
  k.width = p.width;
  k.height = p.height;
  return k;
}

core::Result<SynthOutput> render_sequence(const SynthParams& params) {
  if (auto ok = validate(params); !ok) return std::unexpected(ok.error());
  SynthOutput out;
  out.intrinsics = intrinsics(params);
  const core::Intrinsics& k = out.intrinsics;
  const Scenario scenario = make_scenario(params.scenario);
  const Placement placement{params.distance_m, params.camera_height_m};

  Scene scene;
  scene.booth.wall = params.booth != BoothKind::Open;
  scene.booth.wall_z_m = params.distance_m + params.wall_gap_m;
  scene.booth.floor = params.booth == BoothKind::WallFloor;
  scene.booth.floor_y_m = params.camera_height_m;

  HitBuffer hits;
  std::vector<float> z;
  const int capture = params.frames - 1;
  out.truth.capture_frame = capture;
  for (const OccluderSpec& spec : scenario.occluders) {
    OccluderTruth t;
    t.name = spec.name;
    t.parts = spec.parts;
    t.attached_to = spec.attached_to;
    t.hidden_pixels_per_frame.reserve(static_cast<std::size_t>(params.frames));
    out.truth.occluders.push_back(std::move(t));
  }

  // Each frame's pose, noise and exposure are functions of its index alone,
  // so the capture frame rendered alone is the one of the whole sequence.
  const int first = params.capture_frame_only ? capture : 0;
  out.frames.resize(static_cast<std::size_t>(params.frames - first));
  for (int f = first; f < params.frames; ++f) {
    SynthFrame& frame = out.frames[static_cast<std::size_t>(f - first)];
    frame.pose = frame_pose(params, scenario, f);
    scene.primitives = build_body(params.body, frame.pose, placement);
    cast_scene(scene, k, 0, hits);
    depth_buffer(hits, z);

    frame.index = f;
    frame.t_us = std::llround(f * 1e6 / params.fps);
    frame.depth_mm.allocate(k.width, k.height);
    apply_depth_sensor(z.data(), k.width, k.height, params.sensor, params.seed, static_cast<std::uint32_t>(f),
                       frame.depth_mm.view());
    const double exposure = frame_exposure(params.sensor, params.seed, static_cast<std::uint32_t>(f));
    shade_image(scene, k, hits, exposure, frame.color);
    if (f == capture) {
      out.truth.visible_color.allocate(k.width, k.height);
      std::copy_n(frame.color.data(), frame.color.capacity(), out.truth.visible_color.data());
    }
    apply_color_sensor(frame.color.view(), params.sensor, params.seed, static_cast<std::uint32_t>(f));
    if (params.sensor.depth_8bit) {
      core::GreyImage& codes = out.depth8.emplace_back(k.width, k.height);
      for (int y = 0; y < k.height; ++y)
        for (int x = 0; x < k.width; ++x)
          codes.at(x, y) = depth8_code(frame.depth_mm.at(x, y), params.sensor.depth8_step_mm);
    }

    // What each occluder hides: its pixels whose ray, without it, meets the body.
    for (std::size_t o = 0; o < scenario.occluders.size(); ++o) {
      OccluderTruth& t = out.truth.occluders[o];
      const PrimitiveMask mask = mask_of(scene.primitives, t.parts);
      int body = 0, torso = 0;
      for (int y = 0; y < k.height; ++y)
        for (int x = 0; x < k.width; ++x) {
          const Hit& h = hits.at(x, y);
          if (h.id >= scene.primitives.size() || !(mask & (PrimitiveMask{1} << h.id))) continue;
          const Part behind = part_of(scene, cast_pixel(scene, k, x, y, mask));
          if (behind == Part::Background || behind == t.attached_to) continue;
          ++body;
          if (behind == Part::Torso || behind == Part::Pelvis) ++torso;
        }
      t.hidden_pixels_per_frame.push_back(body);
      if (t.onset_frame < 0 && body >= params.onset_min_pixels) t.onset_frame = f;
      if (f == capture) {
        t.hidden_body_pixels = body;
        t.hidden_torso_pixels = torso;
      }
    }

    if (f == capture) {
      SynthTruth& truth = out.truth;
      labels_from(scene, hits, truth.labels);
      truth.visible_depth_mm.allocate(k.width, k.height);
      ideal_depth(z.data(), k.width, k.height, params.sensor, truth.visible_depth_mm.view());
      PrimitiveMask all = 0;
      for (const OccluderTruth& t : truth.occluders) all |= mask_of(scene.primitives, t.parts);
      HitBuffer hidden;
      cast_scene(scene, k, all, hidden);
      depth_buffer(hidden, z);
      truth.hidden_depth_mm.allocate(k.width, k.height);
      ideal_depth(z.data(), k.width, k.height, params.sensor, truth.hidden_depth_mm.view());
      shade_image(scene, k, hidden, exposure, truth.hidden_color);
      labels_from(scene, hidden, truth.hidden_labels);
    }
  }

  if (scene.booth.wall || scene.booth.floor) {
    scene.primitives.clear();
    cast_scene(scene, k, 0, hits);
    depth_buffer(hits, z);
    out.background_mm.allocate(k.width, k.height);
    // Its own frame number: the empty booth was captured at another time.
    apply_depth_sensor(z.data(), k.width, k.height, params.sensor, params.seed, 0xffffffffU,
                       out.background_mm.view());
  }
  return out;
}

}  // namespace boothscan::synth
