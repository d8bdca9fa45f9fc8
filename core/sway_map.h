// core/sway_map.h — how the body moved between the capture frame and an
// earlier colour frame, as a map of capture-frame colour pixels, and its
// least-squares fits from tracked feature pairs (stage 11, core/track).
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <span>

namespace boothscan::core {

// Capture-frame colour pixel -> the same surface point's pixel in another
// frame: a 2-D affine map m, plus parallax dz (pixels per metre) times the
// surface's depth z (metres, depth camera) minus z0. A body that turns moves
// its front more than its sides, which no image-plane map can say. z is
// clamped to [z_lo, z_hi]; dz = 0 where no depth term was fitted.
struct SwayMap {
  float m[6]{1, 0, 0, 0, 1, 0};
  float dz[2]{0, 0};
  float z0 = 0, z_lo = 0, z_hi = 0;
  // At depth z0 (the affine part alone).
  void apply(float x, float y, float& ox, float& oy) const noexcept {
    ox = m[0] * x + m[1] * y + m[2];
    oy = m[3] * x + m[4] * y + m[5];
  }
  void apply(float x, float y, float z_m, float& ox, float& oy) const noexcept {
    apply(x, y, ox, oy);
    const float dzm = (z_m < z_lo ? z_lo : z_m > z_hi ? z_hi : z_m) - z0;
    ox += dz[0] * dzm;
    oy += dz[1] * dzm;
  }
};

// Least-squares fits of dst ~ map(src) over the n pairs with keep[i] != 0.
// False (out unchanged) when too few pairs (3 for a similarity, 4 for an
// affine map) or their spread is degenerate. The result has no depth term.
bool fit_similarity(const cv::Point2f* src, const cv::Point2f* dst, const std::uint8_t* keep, int n, SwayMap& out);
bool fit_affine(const cv::Point2f* src, const cv::Point2f* dst, const std::uint8_t* keep, int n, SwayMap& out);

struct ParallaxFitParams {
  double min_depth_span_m = 0.02;  // the pairs' depths (10th to 90th percentile) must span this
  double max_parallax_px = 4;      // |dz| x that span above this is no turn of a body: rejected
  int min_pairs = 8;
  // The fit must remove this share of the squared residual the given map
  // (`out`, the affine fit of the same pairs) leaves. Measured on synth: 0.2
  // keeps a body that did not turn on its affine map, as exact as before,
  // and takes the turn of a swaying one.
  double min_residual_drop = 0.2;
};

// The affine map plus parallax over the pairs with keep[i] and a finite
// positive depth z[i] (metres): u ~ a x + b y + c + e (z - z0), the same for
// v (two 4x4 normal equations). z0 is the pairs' median depth; the map
// clamps z to their 10th..90th percentile range widened by its own width on
// each side (a hidden belly lies in front of every feature around it; a turn's
// parallax is linear in depth, so a little extrapolation holds). False (out
// unchanged) when params are not met, or when the fit lowers the squared
// residual of the map `out` holds on entry (the affine fit of the same pairs)
// by less than min_residual_drop. `scratch` must hold n floats (false otherwise).
bool fit_parallax(const cv::Point2f* src, const cv::Point2f* dst, const float* z, const std::uint8_t* keep, int n,
                  const ParallaxFitParams& params, std::span<float> scratch, SwayMap& out);

}  // namespace boothscan::core
