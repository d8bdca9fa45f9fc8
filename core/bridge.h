// core/bridge.h — stage 7 "bridge": turns what curtain removal opened on the
// occluded surface into closed hole loops (paper §5.1, Figs. 7-8).
//
// Every boundary cycle of the mesh is classified by its halfedges: original
// (on the boundary before removal, CurtainMarks::was_boundary) or new. Cycles
// with no new halfedge are silhouettes (outer or inner) and are left alone. A
// run of new halfedges whose vertices lie behind an occluder
// (CurtainMarks::behind, occluder trait 0) belongs to the occluded surface:
//  - a cycle made only of such new halfedges is already a closed hole (the arm
//    lies inside the body's silhouette): it is reported as is;
//  - a run that starts and ends on the silhouette (at the two "intermediate
//    points" A and B) is open: two bridge triangles (A, v1, vk) and (A, vk, B)
//    close its mouth, v1 and vk being the run's vertices next to A and B. The
//    hole loop is then v1..vk with the new edge vk->v1; the silhouette runs
//    over the new edge A->B. (The paper's single triangle (p1, p2, p3) of
//    eq. 2 would leave p1 on both loops, a non-manifold vertex; the second
//    triangle keeps every vertex manifold.)
// Runs of new halfedges on the occluding part (occluder trait > 0) are the
// part's own new boundary: left for repair (stage 9).
//
// Output loops follow core/hole_loop.h. Bridge faces get `hole` = 0 (they
// are seen surface: the silhouette's edge). The mesh stays edge-manifold with
// its orientation; no vertex is added.
//
// Fixed memory: scratch and loop storage (max_holes loops of up to
// max_loop_vertices) sized from Limits at construction; run() allocates
// nothing in this code (OpenMesh's add_face reuses its own member buffers).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/curtain.h"
#include "core/error.h"
#include "core/hole_loop.h"
#include "core/limits.h"
#include "core/mesh.h"

namespace boothscan::core {

struct BridgeParams {
  // A run is behind an occluder when at least this fraction of its vertices
  // carry a `behind` mark (the rest are original surface next to them).
  double min_behind_fraction = 0.5;  // config: core.bridge.min_behind_fraction
};

struct BridgeStats {
  int closed_loops = 0;      // hole loops already closed by the removal
  int bridged_loops = 0;     // open runs closed with bridge triangles
  int bridge_faces = 0;
  int loops_too_long = 0;    // loops over core.limits.max_loop_vertices (not in loops())
  int loops_over_limit = 0;  // loops beyond core.limits.max_holes (not in loops())
  int unbridgeable_runs = 0; // open runs too short for a bridge, or add_face refused
  int longest_loop = 0;      // vertices of the longest loop found (reported or not)
};

class BridgeBuilder {
 public:
  explicit BridgeBuilder(const Limits& limits);

  // Finds the hole loops behind occluders in `mesh` after curtain removal,
  // bridging open ones. `marks` are the curtain stage's marks for this mesh.
  // Errors: LimitExceeded when the mesh exceeds the Limits it was built for.
  Result<BridgeStats> run(Mesh& mesh, const CurtainMarks& marks, const BridgeParams& params);

  // Loops found by the last run(); views stay valid until the next run().
  std::span<const BoundaryLoop> loops() const noexcept { return loops_; }

 private:
  bool is_new(const Mesh& mesh, const CurtainMarks& marks, Mesh::HalfedgeHandle h) const;
  void emit(const CurtainMarks& marks, std::span<const Mesh::VertexHandle> loop,
            Mesh::HalfedgeHandle first, bool bridged, BridgeStats& stats);

  std::size_t max_vertices_, max_halfedges_, max_loop_;
  std::size_t max_holes_;
  std::vector<std::uint8_t> visited_;           // per halfedge
  std::vector<Mesh::HalfedgeHandle> cycle_;     // one boundary cycle
  std::vector<Mesh::HalfedgeHandle> runs_;      // (first, last) halfedge of each bridgeable run
  std::vector<Mesh::VertexHandle> storage_;     // loop vertices, max_holes * max_loop
  std::vector<BoundaryLoop> loops_;
  std::vector<std::uint16_t> votes_;            // occluder id histogram (256)
};

}  // namespace boothscan::core
