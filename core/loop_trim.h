// core/loop_trim.h — between bridge (stage 7) and fill (stage 8): leaves out
// of a hole loop the vertices that lie on the occluder rather than on the
// body behind it.
//
// The curtain stage marks the near end of every curtain edge as occluder, and
// the bridge keeps marked vertices off its loops. Sensor noise still lets a
// few occluder vertices through unmarked: the rim of a hand whose step into
// the body the step test read as a ramp, or the chest showing through a 2-3 px
// gap between two forearms, which the 5x5 median fills with arm depth
// (measured: seeds 66 and 176 of both-arms, 119 and 164 of side-step). A fill
// through such a vertex joins arm depth to the body behind it, and its faces
// cross the occluder's surface. A loop vertex nearer than the median depth of
// its `window` loop neighbours on each side by more than near_gap_mm is such
// a vertex: the trimmed loop goes past it (and any run of them) with a bridge
// edge, which the fill creates, and the small notch between them stays open.
// A run is kept where its two ends are already joined by an edge (the fill
// could not add the bridge), are copies of one vertex (the same point), or
// the loop would keep fewer than 3 vertices. Then, on the loop that is left,
// a vertex nearer than both its neighbours by more than near_gap_mm is left
// out the same way (a spike of another layer: two sides of 4-cm steps within
// a loop edge's length either way, which no smooth body surface makes).
//
// Fixed memory: scratch sized from Limits::max_loop_vertices at construction;
// trim() allocates nothing.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/hole_loop.h"
#include "core/limits.h"
#include "core/mesh.h"

namespace boothscan::core {

struct LoopTrimParams {
  // 40 mm: above the curtain stage's smallest step (30 mm) and below the
  // 5-15 cm an arm lies in front of the body. Measured (README, geometry):
  // every one of 200 random seeds valid, 4 before; completeness over noise
  // seeds up on arm-across, level on both-arms and side-step. 0 = off.
  double near_gap_mm = 40.0;
  // Loop neighbours on each side whose median depth a vertex is compared
  // with, 1..8 (fewer on a loop shorter than 2 x window + 1). 4 left a run of
  // six near vertices (both-arms seed 66) in: their median was arm depth.
  int window = 8;
};

struct LoopTrimStats {
  int vertices_left_out = 0;  // loop vertices the trimmed loop goes past
  int runs_kept = 0;          // runs of near vertices kept (ends already joined, or too short a loop)
};

class LoopTrimmer {
 public:
  explicit LoopTrimmer(const Limits& limits);

  // The trimmed loop of `loop` (valid until the next trim()); `loop` itself
  // when nothing is left out. Vertices' depth is the mesh point's z (metres).
  BoundaryLoop trim(const Mesh& mesh, const BoundaryLoop& loop, const LoopTrimParams& params, LoopTrimStats& stats);

 private:
  // Leaves the spikes out of vertices_[0, out) (out updated); returns how many.
  std::size_t leave_out_spikes(const Mesh& mesh, std::size_t& out, double gap_m);

  std::vector<Mesh::VertexHandle> vertices_;
  std::vector<std::uint8_t> bridge_after_, near_;
};

}  // namespace boothscan::core
