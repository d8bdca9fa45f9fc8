// core/vertex_split.h — the last step of stage 9 "repair": every vertex of the
// mesh made manifold by giving each extra fan of faces its own copy.
//
// Why: where the silhouette pinches to a point, where curtain removal leaves
// two patches touching at one vertex, or where a filled hole's loop passes
// through a vertex twice, a vertex carries two or more fans of faces that
// share no edge there (a "bowtie"). The surface then touches itself at a
// point; readers and later processing (normals, smoothing, UV seams) expect
// one fan per vertex, and OpenMesh refuses most faces added at such a vertex
// (a hole fill). The Reconstructor runs it after curtain removal (so bridge
// and fill see one boundary gap per vertex) and again after repair.
//
// Contract: a vertex is split when OpenMesh's is_manifold() is false for it
// (more than one outgoing boundary halfedge). Its first fan (in OpenMesh's
// rotation order) keeps the vertex; each further fan moves to a new vertex at
// the same point with the same pixel, kind and occluder, by re-pointing the
// fan's halfedges at it. No face, edge or halfedge is added or deleted, so
// every face keeps its handle, corners (but the moved vertex), orientation
// and `hole`, and per-edge marks of earlier stages stay valid. copies() lists
// (original, copy) pairs so per-vertex marks can follow. Afterwards every
// live vertex is manifold, unless the mesh's reserved capacity (core/mesh.h)
// had no room left, which is counted in `left` and never reallocates.
//
// Fixed memory: scratch sized from Limits at construction; run() allocates
// nothing in this code.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/error.h"
#include "core/limits.h"
#include "core/mesh.h"

namespace boothscan::core {

struct VertexSplitStats {
  int vertices_split = 0;  // non-manifold vertices found and split
  int copies_added = 0;    // new vertices (one per extra fan)
  int left = 0;            // non-manifold vertices not split: no reserved room, a lone edge,
                           // or a fan walk that met a deleted face (see the .cpp)
};

class VertexSplitter {
 public:
  explicit VertexSplitter(const Limits& limits);

  // Errors: LimitExceeded when the mesh has more vertices than the Limits it
  // was built for allow.
  Result<VertexSplitStats> run(Mesh& mesh);

  // The copies the last run() made: (vertex split, its new copy).
  struct Copy {
    Mesh::VertexHandle original, copy;
  };
  std::span<const Copy> copies() const noexcept { return copies_; }

 private:
  std::size_t max_vertices_;
  std::vector<Mesh::HalfedgeHandle> fan_;  // outgoing halfedges of the fan being moved, in rotation order
  std::vector<Copy> copies_;
};

}  // namespace boothscan::core
