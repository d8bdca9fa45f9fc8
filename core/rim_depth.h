// core/rim_depth.h — after the fill (stage 8), before the column prior: the
// seen silhouette vertices on a filled hole's loop take the unfiltered depth
// where the filtered one reads them too near.
//
// A hole's loop runs along the rims the camera saw around the hidden
// surface: the torso's outline where a forearm crosses a flank, the rim of
// the pixels the sensor loses along the forearm's edge. Those are silhouette
// vertices (outer and inner contours), and the 5x5 median reads them 10-40 mm
// too near (core/raw_depth.h): outer ones are corrected at lifting
// (ReconstructParams::outline_raw_depth_mm, the pixel's own depth), inner ones
// are not, and the fill's faces from them then start in front of the surface
// that turns away behind the occluder. Here each such vertex moves along its
// ray to the deepest unfiltered depth within radius_px of its pixel, when
// that is deeper and within max_step_mm.
//
// After the fill, not before: deeper loop vertices before it lengthen the
// loop's edges, the fill's refinement (core/hole_fill) then puts fewer
// vertices inside, and the coarser patch missed much of one hole (synth
// side-step seed 5: hidden completeness 90.1 -> 75.5 %). After it, only the
// faces at the rim move. Silhouette vertices only: a sample vertex (inside
// the contour) has no median bias, and the deepest of its 3x3 pixels is
// the sensor noise's deep tail (mean visible RMS over the 46 recordings
// below: 4.20 -> 4.34 mm with them, 4.20 -> 4.13 mm without).
//
// Measured over 46 open-booth noise-seed recordings (synth arm-across 1-20,
// both-arms 1-16, side-step 1-10), mean hidden completeness arm-across /
// both-arms / side-step, against 92.88 / 88.08 / 88.60 % without the stage:
//   radius 1, 25 mm:  94.21 / 89.09 / 89.35 %  (39 up, 2 down)
//   radius 1, 40 mm:  94.46 / 89.41 / 89.41 %  (40 up, 2 down: both-arms
//                     seed 7 by 0.08, side-step seed 4 by 0.9)
//   radius 1, 60 mm:  94.56 / 89.64 / 89.41 %  (40 up, 3 down)
//   radius 2, 40 mm:  94.65 / 89.60 / 89.35 %  (39 up, 3 down, one by 0.9)
//   own pixel only (radius 0), all loop vertices: 93.68 / 88.59 / 89.01 %
// with mean hidden RMS 4.49 -> 4.31 mm (arm-across) and visible RMS lower
// on all three scenarios at radius 1, 40 mm.
//
// Errors: none; a vertex without a reading keeps its depth. Allocates nothing.
#pragma once

#include <span>

#include "core/frame.h"
#include "core/mesh.h"

namespace boothscan::core {

struct RimDepthParams {
  bool enabled = true;
  // Pixels around the vertex's pixel (its position projected with the
  // depth intrinsics) that are read, 0..3.
  int radius_px = 1;
  // A reading deeper than the vertex by more than this is another surface
  // behind it (the torso behind an upper arm's rim), millimetres.
  double max_step_mm = 40.0;
};

// Moves each vertex of `loop` of kind Silhouette that is not on an occluder
// (Mesh vertex traits) along its ray to the deepest reading of `raw` (the
// capture's unfiltered depth, mm, 0 = none, on the grid of `k`) within
// params.radius_px of its pixel and within params.max_step_mm of its depth,
// where that is deeper. Returns the number of vertices moved; 0 when the
// stage is off, `raw` is empty or `k` is not valid.
int deepen_rim(Mesh& mesh, std::span<const Mesh::VertexHandle> loop, DepthView raw, const Intrinsics& k,
               const RimDepthParams& params);

}  // namespace boothscan::core
