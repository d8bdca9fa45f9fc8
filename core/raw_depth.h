// core/raw_depth.h — reading the capture's unfiltered depth near a mesh
// vertex, where the filtered depth is biased.
//
// The 5x5 median (core/depth_filter) counts the empty pixels beyond an
// outline as the smallest values, so along an outline, and along the rim of
// pixels the sensor loses next to an occluder, it reads the surface 10-40 mm
// nearer than the sensor did, most where a flank falls away from the camera.
// The stages that correct for it (core/loop_outline, core/rim_depth) read the
// unfiltered depth around the vertex instead: the deepest within a pixel,
// since a contour point lies between the last body pixel and the first empty
// one and its own pixel is often empty.
#pragma once

#include "core/frame.h"

namespace boothscan::core {

// The deepest unfiltered depth (metres) among the pixels within radius_px
// (Chebyshev distance, clamped to 0..3) of pixel (u, v) — rounded to the
// nearest pixel — that lie within tol_m of z_ref_m; 0 when none does, or when
// `raw` is empty. `raw` is in millimetres, 0 = no reading. Allocates nothing.
double deepest_raw_depth_m(DepthView raw, double u, double v, double z_ref_m, double tol_m, int radius_px) noexcept;

}  // namespace boothscan::core
