// core/loop_outline.h — between loop trim and fill (stage 8): a bridge edge
// that crosses the body's outline behind an occluder follows the outline the
// camera saw on either side instead of cutting straight across.
//
// An arm across the body leaves the torso's flank hidden where it crosses
// it. The bridge stage closes the hole there with one straight edge from the
// last outline vertex above the arm to the first one below. But the sensor
// loses pixels next to an occluder's edge, and the median filter more, so
// those two vertices lie inside the flank; a few pixels farther from the arm
// the outline is where the flank is (synth arm-across seed 1: the edge runs
// from (297, 192) to (302, 207), the outline 4 px below it is at column 298,
// the hidden flank reaches columns 295-296), and the strip between the edge
// and the hidden flank was never filled.
// Here such an edge gets new loop vertices between its ends, offset outwards
// (away from the hole) by as much as the outline beyond each end stands out
// of the edge's line, linearly from one end to the other. The new vertices are
// kind Filled: the fill joins them with bridge edges, and the column prior
// (core/column_prior) later gives them the depth of the surface above and
// below, as it does every filled vertex.
//
// A bridge edge is bent only when, at both ends, the mesh boundary goes on
// away from the hole (the outline) through non-occluder vertices whose depth
// is within max_depth_step_mm of the end's and that lie beyond the end along
// the bridge: it joins one outline on both sides of the occluder, not an
// occluder's rim, nor two parts' outlines across the gap between them.
// A new vertex takes its depth from the two ends, interpolated: at each end
// the deepest of the end and the outline vertices read there, in the mesh
// and in the unfiltered depth around them (the column prior then corrects
// those with surface above and below in their column).
// A bent loop the fill refuses is filled straight (the Reconstructor
// deletes the new vertices).
//
// Measured (synth, open booth, seed 1): arm-across hidden completeness
// 90.2 -> 95.1 %, both-arms 87.4 -> 89.9 %; over 46 noise-seed recordings
// (see max_depth_step_mm and raw_radius_px) 18 up, none down.
//
// Fixed memory: loop storage sized from Limits::max_loop_vertices at
// construction; the mesh gains at most kMaxOutlineVerticesPerLoop vertices per
// loop, counted in mesh_capacity(). bend() allocates nothing.
#pragma once

#include <cstdint>
#include <vector>

#include "core/frame.h"
#include "core/hole_loop.h"
#include "core/limits.h"
#include "core/mesh.h"

namespace boothscan::core {

// Most vertices one loop gains from bent bridges.
inline constexpr int kMaxOutlineVerticesPerLoop = 32;

struct LoopOutlineParams {
  bool enabled = true;
  // Outline vertices read beyond each end of a bridge edge (1..8).
  int context_vertices = 3;
  // An outline vertex deeper or nearer than the bridge end by more than this
  // ends the outline there (another part). A flank's outline falls away
  // 10-35 mm from one vertex to the next; measured over the 46 open-booth
  // noise-seed recordings (arm-across 1-20, both-arms 1-16, side-step 1-10),
  // mean hidden completeness against 91.70 / 87.17 / 87.86 % unbent:
  //   30 mm: 91.84 / 87.70 / 88.54 %  (10 up, 1 down)
  //   50 mm: 92.28 / 88.04 / 88.54 %  (16 up, 2 down by 0.15 at most)
  //   80 mm: 92.39 / 88.42 / 88.54 %  (19 up, 3 down by 0.3 at most; hidden
  //          RMS over arm-across 4.17 -> 4.71 mm, against 4.49 at 50)
  double max_depth_step_mm = 50.0;
  // Bridges shorter than this stay straight, pixels.
  double min_bridge_px = 6.0;
  // Spacing of the new vertices along the edge, pixels.
  double spacing_px = 4.0;
  // Largest offset from the edge's line, pixels; smaller offsets than
  // min_offset_px leave the edge straight.
  double max_offset_px = 8.0;
  double min_offset_px = 1.0;
  // The depths read at each end are also read from the unfiltered depth
  // image, the deepest pixel within this many pixels of each vertex (and
  // within max_depth_step_mm of it; at most 3); -1 = the mesh's depth only. Measured
  // over the 46 noise-seed recordings, mean hidden completeness
  // arm-across / both-arms / side-step:
  //   -1: 92.28 / 88.04 / 88.54 %
  //    0: 92.47 / 88.04 / 88.54 %  (8 up, 1 down by 0.08, against -1)
  //    1: 92.88 / 88.08 / 88.60 %  (16 up, 1 down: both-arms seed 5 by 0.7,
  //       its hidden RMS 5.3 -> 8.6 mm; without the ends' own raw depth
  //       92.69 % on arm-across, the rest the same)
  // (max_depth_step_mm's figures are with -1.)
  int raw_radius_px = 1;
};

struct LoopOutlineStats {
  int bridges_bent = 0;
  int vertices_added = 0;
};

class LoopOutliner {
 public:
  explicit LoopOutliner(const Limits& limits);

  // The loop with its outline-crossing bridge edges bent (valid until the
  // next bend()); `loop` itself when none is. Adds the new vertices to `mesh`
  // (positions in metres on the rays of `k`'s pixels). `raw` is the capture's
  // unfiltered depth (mm, 0 = none) on the grid of `k`; empty = not read.
  BoundaryLoop bend(Mesh& mesh, const BoundaryLoop& loop, const Intrinsics& k, const LoopOutlineParams& params,
                    LoopOutlineStats& stats, DepthView raw = {});

 private:
  std::vector<Mesh::VertexHandle> vertices_;
  std::vector<std::uint8_t> bridge_after_;
};

}  // namespace boothscan::core
