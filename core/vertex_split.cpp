#include "core/vertex_split.h"

#include <algorithm>
#include <string>

namespace boothscan::core {

namespace {
// No vertex of a booth mesh comes near this many faces (a quadtree sample has
// about six, a filled hole's corner a few dozen); a larger fan is left alone
// and counted rather than sized for.
constexpr std::size_t kMaxFanFaces = 4096;
}  // namespace

VertexSplitter::VertexSplitter(const Limits& limits) {
  const MeshCapacity c = mesh_capacity(limits);
  max_vertices_ = c.vertices;
  max_faces_ = c.faces;
  fan_.reserve(kMaxFanFaces);
  corners_.reserve(kMaxFanFaces);
}

Result<VertexSplitStats> VertexSplitter::run(Mesh& mesh) {
  if (mesh.n_vertices() > max_vertices_)
    return fail(Errc::LimitExceeded, "vertex split: " + std::to_string(mesh.n_vertices()) +
                                         " vertices, more than core.limits allow (" + std::to_string(max_vertices_) +
                                         ")");
  VertexSplitStats stats;
  // Only the vertices there before: a copy has one fan by construction.
  const std::size_t n = mesh.n_vertices();
  for (std::size_t i = 0; i < n; ++i) {
    const Mesh::VertexHandle v(static_cast<int>(i));
    if (mesh.status(v).deleted() || mesh.is_manifold(v)) continue;
    ++stats.vertices_split;
    // Each fan begins at an outgoing boundary halfedge and turns clockwise
    // (next of the opposite) through its faces until the incoming halfedge
    // of the other side has no face. Fans are moved one at a time until one
    // is left; a moved fan's boundary halfedge leaves v with it.
    bool complete = true;
    for (;;) {
      // The second outgoing boundary halfedge, if there still is one.
      Mesh::HalfedgeHandle start;
      int seen = 0;
      for (auto h : mesh.voh_range(v))
        if (mesh.is_boundary(h) && seen++ == 1) {
          start = h;
          break;
        }
      if (!start.is_valid()) break;  // one fan left: v is manifold now

      fan_.clear();
      corners_.clear();
      bool fits = true;
      for (Mesh::HalfedgeHandle g = start; !mesh.is_boundary(mesh.opposite_halfedge_handle(g));
           g = mesh.next_halfedge_handle(mesh.opposite_halfedge_handle(g))) {
        if (fan_.size() == kMaxFanFaces) {
          fits = false;
          break;
        }
        // A face met twice, or one an earlier move deleted, means the walk is
        // not on one fan any more (found by fuzzing: after a move, a halfedge
        // at a vertex that was still non-manifold named a deleted face, and
        // OpenMesh aborts on deleting it again). Such a vertex is left as it is.
        const Mesh::FaceHandle f = mesh.face_handle(mesh.opposite_halfedge_handle(g));
        if (!f.is_valid() || mesh.status(f).deleted() || std::find(fan_.begin(), fan_.end(), f) != fan_.end()) {
          fits = false;
          break;
        }
        fan_.push_back(f);
      }
      if (!fits || fan_.empty() || mesh.n_vertices() + 1 > max_vertices_ ||
          mesh.n_faces() + fan_.size() > max_faces_) {
        complete = false;
        break;
      }
      const Mesh::VertexHandle copy = mesh.add_vertex(mesh.point(v));
      mesh.data(copy) = mesh.data(v);
      mesh.set_normal(copy, mesh.normal(v));
      for (const Mesh::FaceHandle f : fan_) {
        Corner c;
        int k = 0;
        for (auto fv : mesh.fv_range(f)) c.v[k++] = fv == v ? copy : fv;
        c.hole = mesh.data(f).hole;
        corners_.push_back(c);
      }
      for (const Mesh::FaceHandle f : fan_) mesh.delete_face(f, false);
      for (const Corner& c : corners_) {
        const auto f = mesh.add_face(c.v[0], c.v[1], c.v[2]);
        if (!f.is_valid()) {
          complete = false;
          continue;
        }
        mesh.data(f).hole = c.hole;
      }
      ++stats.copies_added;
      if (!complete) break;
    }
    if (!complete) ++stats.left;
  }
  return stats;
}

}  // namespace boothscan::core
