// tools/synth/synth.h — the synthetic booth recording generator's public API.
//
// render_sequence() renders, in memory, what `boothscan synth` writes: N depth
// + colour frames of a person moving into a self-occluding pose, the
// empty-booth background frame (wall / wall-floor booths), and the ground
// truth of the capture frame (= the last frame): part labels, noise-free
// depth, and the depth and colour of what the occluders hide. Everything is a
// pure function of SynthParams: the same params (seed included) give the same
// bytes.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.h"
#include "core/frame.h"
#include "tools/synth/body_model.h"
#include "tools/synth/scenarios.h"
#include "tools/synth/sensor_model.h"

namespace boothscan::synth {

enum class BoothKind { Open, Wall, WallFloor };
std::string_view booth_name(BoothKind booth) noexcept;  // "open", "wall", "wall-floor"
std::optional<BoothKind> parse_booth(std::string_view name) noexcept;

inline constexpr int kMaxFrames = 120;
inline constexpr int kMinWidth = 32, kMinHeight = 24;

struct SynthParams {
  ScenarioId scenario = ScenarioId::ArmAcross;
  BoothKind booth = BoothKind::Open;
  std::uint64_t seed = 1;
  int frames = 30;       // 1..kMaxFrames; the last is the capture frame
  double fps = 30;       // t_us = round(index * 1e6 / fps)
  int width = 640;       // up to core::Limits max_width x max_height (1280 x 720)
  int height = 480;
  double distance_m = 2.2;         // 1.5..2.5, camera to the body axis
  double camera_height_m = 0.92;   // above the floor, optical axis horizontal
  // Focal length: fy = fx = (H/2) / tan(fov/2), see intrinsics(). 72 deg keeps a
  // person up to ~1.8 m tall whole in view from 1.5 m (and any size from 2.2 m).
  double vertical_fov_deg = 72;
  double wall_gap_m = 1.0;         // back wall this far behind the body axis
  bool sway = false;               // whole body drifts sideways and turns a little
  double sway_m = 0.03;            // amplitude of the drift
  double sway_deg = 3;             // amplitude of the turn
  int onset_min_pixels = 20;       // an occluder "hides the body" from this many pixels on
  // Render the capture frame alone (for tests of the geometry stages, which
  // read nothing else): frames[] then holds that one frame, with index
  // frames - 1 and the same pose, depth and colour as in the whole sequence;
  // the occluders' onset_frame and hidden_pixels_per_frame then cover that
  // frame only. write_synth_output refuses such an output.
  bool capture_frame_only = false;
  BodyShape body;
  SensorParams sensor;
};

// Ranges checked: sizes (LimitExceeded above 1280x720 naming core.limits.max_width /
// max_height; InvalidInput below kMinWidth x kMinHeight), frames, fps, distance,
// body proportions, sensor probabilities, wall gap, fov.
core::Result<void> validate(const SynthParams& params);

// Pinhole intrinsics of both cameras (registered: one grid). Square pixels,
// centre at ((W-1)/2, (H-1)/2); the focal length fits the vertical fov to the
// height, or to 1.3 x the width for portrait-like sizes so the body still fits.
core::Intrinsics intrinsics(const SynthParams& params);

struct SynthFrame {
  int index = 0;
  std::int64_t t_us = 0;
  BodyPose pose;               // the pose rendered (sway included)
  core::DepthImage depth_mm;   // with the sensor effects; millimetres (8-bit steps when depth_8bit)
  core::ColorImage color;      // BGR, with exposure and colour noise
};

struct OccluderTruth {
  std::string name;
  std::vector<Part> parts;
  Part attached_to = Part::Background;  // its own upper arm: pixels of it behind the occluder do not count
  int onset_frame = -1;          // first frame hiding >= onset_min_pixels body pixels, -1 = never
  int hidden_body_pixels = 0;    // capture frame: body pixels it hides
  int hidden_torso_pixels = 0;   // capture frame: torso + pelvis pixels it hides
  std::vector<int> hidden_pixels_per_frame;  // body pixels it hides, per frame
};

// Ground truth of the capture frame. Images are width x height.
struct SynthTruth {
  int capture_frame = 0;
  core::GreyImage labels;           // Part ids, 0 = not the person
  core::DepthImage visible_depth_mm;  // noise-free, range-gated, exact mm
  core::ColorImage visible_color;   // noise-free colour at the capture frame's exposure
  core::DepthImage hidden_depth_mm;   // rendered without every occluder's parts
  core::ColorImage hidden_color;
  core::GreyImage hidden_labels;    // labels of that render
  std::vector<OccluderTruth> occluders;
};

struct SynthOutput {
  core::Intrinsics intrinsics;
  std::vector<SynthFrame> frames;
  core::DepthImage background_mm;  // the empty booth through the same sensor; empty for the open booth
  std::vector<core::GreyImage> depth8;  // depth_8bit only: the camera's 8-bit codes per frame (near = bright)
  SynthTruth truth;
};

// Renders the whole sequence. Errors: those of validate().
core::Result<SynthOutput> render_sequence(const SynthParams& params);

}  // namespace boothscan::synth
