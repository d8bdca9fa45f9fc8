// core/vertex_split.h — the last step of stage 9 "repair": every vertex of the
// mesh made manifold by giving each extra fan of faces its own copy.
//
// Why: where the silhouette pinches to a point, where curtain removal leaves
// two patches touching at one vertex, or where a filled hole's loop passes
// through a vertex twice, a vertex carries two or more fans of faces that
// share no edge there (a "bowtie"). The surface then touches itself at a
// point; readers and later processing (normals, smoothing, UV seams) expect
// one fan per vertex. Splitting changes no face and no position: the copy sits
// at the same point with the same pixel, kind and occluder, and the extra
// fan's faces (same corners otherwise, same orientation, same `hole`) are
// re-added around it.
//
// Contract: a vertex is split when OpenMesh's is_manifold() is false for it
// (more than one outgoing boundary halfedge). Its first fan (in OpenMesh's
// rotation order) keeps the vertex; each further fan's faces are deleted
// (status flag; the mesh keeps deleted elements until the capture ends) and
// added again on a new vertex. Afterwards every live vertex is manifold,
// unless the mesh's reserved capacity (core/mesh.h) had no room left, which
// is counted in `left` and never reallocates.
//
// Fixed memory: scratch sized from Limits at construction; run() allocates
// nothing in this code.
#pragma once

#include <cstdint>
#include <vector>

#include "core/error.h"
#include "core/limits.h"
#include "core/mesh.h"

namespace boothscan::core {

struct VertexSplitStats {
  int vertices_split = 0;  // non-manifold vertices found and split
  int copies_added = 0;    // new vertices (one per extra fan)
  int left = 0;            // non-manifold vertices not split: no reserved room, a face refused,
                           // or a fan walk that met a deleted face (see the .cpp)
};

class VertexSplitter {
 public:
  explicit VertexSplitter(const Limits& limits);

  // Errors: LimitExceeded when the mesh has more vertices than the Limits it
  // was built for allow.
  Result<VertexSplitStats> run(Mesh& mesh);

 private:
  struct Corner {
    Mesh::VertexHandle v[3];
    std::uint16_t hole = 0;
  };
  std::size_t max_vertices_, max_faces_;
  std::vector<Mesh::FaceHandle> fan_;  // faces of the fan being moved, in rotation order
  std::vector<Corner> corners_;        // their corners, with the vertex replaced
};

}  // namespace boothscan::core
