// core/column_prior.h — the last step of stage 8, fill (the Reconstructor
// runs it again after stage 10, smoothing): a filled patch takes its depth,
// column by column, from the surface the camera saw above and below the
// occluder.
//
// The fill's membrane (core/hole_fill) spreads the loop's depths evenly in
// every direction. A standing body does not vary evenly: along its height
// it changes slowly, across it fast, and at a flank the torso falls away
// 5-9 cm over the last 5-10 pixels before its outline. Behind a forearm the
// membrane carries the nearer depth of the belly out to the flank (both-arms,
// seed 1: 15-55 mm in front of the hidden flank), where the surface above
// and below the arm, in the same image column, has it right. So each filled
// vertex looks up and down its pixel's column in the seen depth, past the
// occluder (pixels nearer than the vertex by more than layer_gap_mm) and past
// short runs of pixels the sensor lost, to the first surface on each side;
// it takes the median of median_px pixels there, interpolates the two by
// row distance, and moves along its ray to that depth. Its pixel, and so its
// UVs, stay. A vertex that finds no surface within reach_px on both sides
// keeps the membrane's depth.
//
// Columns, not the occluder's normal direction: the booth's camera is
// upright and its subject stands, so the body's slow direction is the image's
// vertical whatever the arm's angle (an arm that runs down the body leaves
// reach_px of arm above and below, and its vertices keep the membrane).
//
// Input: `seen` is the capture's filtered depth masked to the person (mm,
// 0 = none), on the grid of `intrinsics`. Only vertices of kind Filled move.
// Errors: InvalidInput for parameters out of range or intrinsics not valid.
// Allocates nothing.
#pragma once

#include "core/error.h"
#include "core/frame.h"
#include "core/mesh.h"

namespace boothscan::core {

struct ColumnPriorParams {
  bool enabled = true;
  // How far up and down a column is searched, pixels. A forearm at booth
  // distance is 25-30 px high, so its middle lies 15 px from either edge.
  int reach_px = 40;
  // A seen pixel nearer than the vertex by more than this is the occluder,
  // any other the surface behind it. 40 mm, as core/loop_trim's gap: an arm
  // lies 5-15 cm in front of the body, and the membrane's error at a flank
  // (the vertex too near) only widens the margin.
  double layer_gap_mm = 40.0;
  // Empty pixels in a row passed over (the sensor loses the pixels at an
  // occluder's edge); one more ends the search on that side.
  int max_missing_px = 3;
  // Pixels (1..5), from the first surface pixel outwards, whose median is
  // that side's depth: the first pixel past an edge is often a mixed one.
  int median_px = 3;
};

struct ColumnPriorStats {
  int filled_vertices = 0;  // vertices of kind Filled
  int moved = 0;            // of those, given the column's depth
};

Result<ColumnPriorStats> apply_column_prior(Mesh& mesh, DepthView seen, const Intrinsics& intrinsics,
                                            const ColumnPriorParams& params);

}  // namespace boothscan::core
