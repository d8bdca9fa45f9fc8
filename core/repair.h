// core/repair.h — stage 9 "repair": the collapsed area (saw teeth) left on
// the occluding part's new boundary by curtain removal (paper §5.3, Fig. 11).
//
// One pass along each boundary cycle of the occluding part: at a boundary
// vertex v with boundary edges u->v and v->w (all three on one occluder, both
// edges new, i.e. not silhouette), the two edges form a concave notch when
//   - the triangle (u, v, w) lies outside the surface with the mesh's
//     orientation (its image-space signed area is negative, as every
//     front-facing face's), and
//   - the paper's dot product of the edge vectors at v, (u-v).(w-v), is > 0
//     (the notch is narrower than a right angle).
// The triangle (u, v, w) is then added. Exactly one pass over the boundary as
// it was before repair: the new edge u->w is never tested in the same pass
// (repeated passes erode the shape, as the paper warns). Faces added keep
// `hole` = 0.
//
// Fixed memory: scratch from Limits at construction; run() allocates nothing
// in this code.
#pragma once

#include <cstdint>
#include <vector>

#include "core/curtain.h"
#include "core/error.h"
#include "core/limits.h"
#include "core/mesh.h"

namespace boothscan::core {

struct RepairParams {
  // The dot product is taken on image-space (pixel) edge vectors, where the
  // notch of Fig. 11 is drawn; 3D vectors would mix in the depth noise.
  double min_cos = 0.0;  // (u-v).(w-v) / (|u-v||w-v|) must exceed this
};

struct RepairStats {
  int boundary_vertices = 0;  // occluder boundary vertices tested
  int notches_closed = 0;     // triangles added
  int refused = 0;            // notches where add_face refused (edge u-w exists)
};

class CollapsedAreaRepair {
 public:
  explicit CollapsedAreaRepair(const Limits& limits);

  // `marks` are the curtain stage's marks (original boundary edges). Errors:
  // LimitExceeded when the mesh exceeds the Limits it was built for.
  Result<RepairStats> run(Mesh& mesh, const CurtainMarks& marks, const RepairParams& params);

 private:
  std::size_t max_vertices_, max_halfedges_;
  std::vector<std::uint8_t> visited_;          // per halfedge
  std::vector<Mesh::HalfedgeHandle> pending_;  // occluder boundary halfedges, in cycle order
};

}  // namespace boothscan::core
