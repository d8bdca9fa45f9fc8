// core/bridge.h — stage 7 "bridge": turns what curtain removal opened on the
// occluded surface into closed hole loops (paper §5.1, Figs. 7-8).
//
// After removal, the surface behind an occluder (an arm across the body) is
// bounded by the far-side vertices of the removed curtain edges: the body's
// new boundary around the arm's footprint. A halfedge is on that boundary
// when it is a boundary halfedge now but was not before removal
// (CurtainMarks::was_boundary), neither end is on an occluder (vertex trait
// `occluder` 0) and an end lies behind one (CurtainMarks::behind). Maximal runs
// of such halfedges along next_halfedge() are "chains":
//  - a boundary cycle made only of them is already a closed hole (the arm lies
//    wholly inside the body's silhouette) and is reported as is;
//  - open chains end where the body's new boundary meets the silhouette or
//    the occluder's own rim (the paper's "intermediate points"). The hole
//    behind the occluder is then closed by bridge edges, the paper's bridging
//    triangles' separating side: from the end of a chain to the nearest start
//    of another chain (nearest in pixels lengthened by the depth difference,
//    as eq. 2 asks for little z difference; at most max_bridge_px away,
//    behind any occluder: two crossed forearms hide one region), or back to
//    the loop's own start when that is nearer. A chain that starts at a copy
//    of where the last one ended (a split vertex) is entered past the copy.
//    When the way home is barred (an edge with a face on the hole's side
//    already joins the two ends) the loop leaves out its last chain instead
//    of failing in the fill. The loop's occluder is the one its chains vote for. So the body's boundary above and below
//    an arm that enters from the side becomes one loop across the arm's
//    footprint, and no vertex of the occluder is ever on a hole loop (a loop
//    through the arm's rim would be filled with curtain-like faces).
// The paper picks its bridging triangle by eq. 2 (largest y difference, small
// x and z difference); the nearest chain start is that rule's intent in image
// terms and also covers arms that cross the body at any angle. Bridge edges
// are created by the fill (stage 8) as sides of its faces; an unfilled loop
// leaves no trace in the mesh.
//
// Output loops follow core/hole_loop.h. The mesh is not changed here.
//
// Fixed memory: scratch and loop storage (max_holes loops of up to
// max_loop_vertices) sized from Limits at construction; run() allocates
// nothing.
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
  // Longest bridge edge from one chain to the next, pixels; the edge that
  // closes a loop back to its own start has no limit.
  double max_bridge_px = 48.0;
  // A chain links to the unused chain start nearest by pixel distance times
  // (1 + |depth difference| / bridge_depth_scale_m); 0 = pixel distance
  // alone. Measured: mean hidden completeness over synth noise seeds, open
  // booth (filled faces crossing the occluder, all seeds together):
  //   scale  both-arms 1-16  both-arms 17-28  side-step 1-10  arm-across 1-20
  //   0         74.4 %             -           76.1 % (8)        85.8 %
  //   0.1       82.6 %          80.2 %         84.9 % (0)        85.2 %
  //   0.2       83.6 %          77.4 %         90.2 % (0)        85.6 %
  //   0.3       84.1 %             -           90.2 % (0)        85.6 %
  double bridge_depth_scale_m = 0.1;
  // Loops with fewer vertices are notches, not holes: left to repair.
  int min_loop_vertices = 4;
};

struct BridgeStats {
  int chains = 0;            // open chains of the body's new boundary
  int closed_loops = 0;      // hole loops already closed by the removal
  int bridged_loops = 0;     // loops closed with bridge edges
  int bridge_edges = 0;
  int loops_too_long = 0;    // loops over core.limits.max_loop_vertices (not in loops())
  int loops_over_limit = 0;  // loops beyond core.limits.max_holes (not in loops())
  int notches = 0;           // loops under min_loop_vertices (not in loops())
  int longest_loop = 0;      // vertices of the longest loop found (reported or not)
};

class BridgeBuilder {
 public:
  explicit BridgeBuilder(const Limits& limits);

  // Finds the hole loops behind occluders in `mesh` after curtain removal,
  // closing open ones with bridge edges. `marks` are the curtain stage's
  // marks for this mesh. Errors: LimitExceeded when the mesh exceeds the
  // Limits it was built for; InvalidInput for parameters out of range.
  Result<BridgeStats> run(const Mesh& mesh, const CurtainMarks& marks, const BridgeParams& params);

  // Loops found by the last run(); views stay valid until the next run().
  std::span<const BoundaryLoop> loops() const noexcept { return loops_; }

 private:
  struct Chain {
    Mesh::HalfedgeHandle first, last;
    int edges = 0;
    std::uint8_t occluder = 0;
    std::size_t loop = 0;  // 1 + index of the chain whose loop took it; 0 = free
  };
  bool on_body_boundary(const Mesh& mesh, const CurtainMarks& marks, Mesh::HalfedgeHandle h) const;
  // True when `from` -> `to` can be a side of a loop: a boundary halfedge in
  // that direction, or two distinct points no edge joins (a bridge).
  bool closes_to(const Mesh& mesh, Mesh::VertexHandle from, Mesh::VertexHandle to) const;
  std::uint8_t vote(const Mesh& mesh, const CurtainMarks& marks, Mesh::HalfedgeHandle first, int edges);
  // Links the open chains (sorted, all free) into loops appended to
  // loops_ (see the file comment).
  void link_chains(const Mesh& mesh, const BridgeParams& params, BridgeStats& stats);
  // Appends one vertex to the loop under construction (out_, out_bridge_).
  void push(Mesh::VertexHandle v, bool bridge_after);
  // Appends the next loop from out_ (out_count_ entries) to loops_.
  void emit(std::uint8_t occluder, Mesh::HalfedgeHandle first, bool bridged, const BridgeParams& params,
            BridgeStats& stats);

  std::size_t max_vertices_, max_halfedges_, max_loop_;
  std::size_t max_holes_;
  std::vector<std::uint8_t> visited_;           // per halfedge
  std::vector<Chain> chains_;
  std::vector<Mesh::VertexHandle> out_;         // the loop being built (up to max_loop + 1)
  std::vector<std::uint8_t> out_bridge_;
  std::size_t out_count_ = 0;
  bool out_overflow_ = false;
  std::vector<Mesh::VertexHandle> storage_;     // loop vertices, max_holes * max_loop
  std::vector<std::uint8_t> bridge_storage_;    // bridge flags, max_holes * max_loop
  std::vector<BoundaryLoop> loops_;
  std::vector<std::uint16_t> votes_;            // occluder id histogram (256)
};

}  // namespace boothscan::core
