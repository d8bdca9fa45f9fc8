// tools/synth/sensor_model.h — what a consumer depth camera (and its colour
// camera) does to a perfect render. Each effect is switchable; the defaults
// resemble a structured-light / ToF camera of the Kinect class.
//
// Depth, in this order: range gate; at depth discontinuities (4-neighbour jump
// larger than edge_jump_mm or 4 % of the depth, or valid next to no data) a
// pixel is lost with edge_loss_probability or becomes a flying pixel (a random
// mix of its depth and the neighbour's across the jump) with
// flying_probability; Gaussian noise with sigma = noise_sigma_mm_at_1m * z_m^2;
// random dropouts; a fixed pattern of bad pixels (the same in every frame of a
// seed: half dead = 0, half stuck at one value); rounding to whole millimetres;
// optionally the 8-bit quantisation of depth8_step_mm steps.
// Every draw comes from rng.h keyed by (seed, frame, effect, pixel).
#pragma once

#include <cstdint>

#include "core/frame.h"

namespace boothscan::synth {

struct SensorParams {
  double min_range_m = 0.4;  // nearer = no data
  double max_range_m = 4.5;  // farther = no data (the open booth's nothing)

  bool depth_noise = true;
  double noise_sigma_mm_at_1m = 1.5;  // sigma grows with z^2

  bool dropouts = true;
  double dropout_fraction = 0.002;  // of valid pixels, independently per frame

  bool edge_loss = true;
  double edge_jump_mm = 40;  // a jump at least this large (and >= 4 % of z) is a discontinuity
  double edge_loss_probability = 0.35;

  bool flying_pixels = true;
  double flying_probability = 0.25;

  bool bad_pixels = true;
  double bad_pixel_fraction = 0.0005;

  // 8-bit depth like the paper's camera: z is rounded to steps of
  // depth8_step_mm; the 8-bit code of the camera is g = 256 - round(z/step)
  // (near = bright, 0 = no data), so depth beyond 255 steps is lost.
  bool depth_8bit = false;
  double depth8_step_mm = 16;

  bool color_noise = true;
  double color_noise_sigma = 2.0;  // 8-bit levels, per channel

  bool exposure_jitter = false;
  double exposure_jitter_amount = 0.05;  // relative gain change, uniform in +-this, per frame

  // Everything off (perfect depth rounded to mm, perfect colour).
  static SensorParams ideal();
};

// Applies the depth effects to `clean_z_m` (metres, +inf = no surface; row-major
// width*height) and writes millimetres (0 = no data) into `out`, which must
// already be width x height.
void apply_depth_sensor(const float* clean_z_m, int width, int height, const SensorParams& params,
                        std::uint64_t seed, std::uint32_t frame, core::DepthMutView out);

// Exact-mm depth without any effect but the range gate (the truth images).
void ideal_depth(const float* clean_z_m, int width, int height, const SensorParams& params,
                 core::DepthMutView out);

// The 8-bit camera code of a depth in mm (a multiple of the step, or 0): g = 256 - mm/step.
std::uint8_t depth8_code(std::uint16_t depth_mm, double step_mm) noexcept;

// Adds colour noise in place.
void apply_color_sensor(core::ColorMutView image, const SensorParams& params, std::uint64_t seed,
                        std::uint32_t frame);

// The exposure gain of a frame (1 unless exposure_jitter).
double frame_exposure(const SensorParams& params, std::uint64_t seed, std::uint32_t frame);

}  // namespace boothscan::synth
