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
  fan_.reserve(kMaxFanFaces);
  copies_.reserve(max_vertices_);
}

Result<VertexSplitStats> VertexSplitter::run(Mesh& mesh) {
  if (mesh.n_vertices() > max_vertices_)
    return fail(Errc::LimitExceeded, "vertex split: " + std::to_string(mesh.n_vertices()) +
                                         " vertices, more than core.limits allow (" + std::to_string(max_vertices_) +
                                         ")");
  VertexSplitStats stats;
  copies_.clear();
  // Only the vertices there before: a copy has one fan by construction.
  const std::size_t n = mesh.n_vertices();
  for (std::size_t i = 0; i < n; ++i) {
    const Mesh::VertexHandle v(static_cast<int>(i));
    if (mesh.status(v).deleted() || mesh.is_manifold(v)) continue;
    ++stats.vertices_split;
    bool complete = true;
    for (;;) {
      // Two outgoing boundary halfedges: `keep` stays with v, the fan that
      // starts at `start` moves to a copy.
      Mesh::HalfedgeHandle keep, start;
      for (auto h : mesh.voh_range(v)) {
        if (!mesh.is_boundary(h)) continue;
        if (!keep.is_valid()) {
          keep = h;
        } else {
          start = h;
          break;
        }
      }
      if (!start.is_valid()) break;  // one fan left: v is manifold now

      // The fan: from the outgoing boundary halfedge `start`, turn clockwise
      // (next of the opposite) through its faces until the incoming halfedge
      // has no face. fan_ holds the fan's outgoing halfedges.
      fan_.clear();
      bool fits = true;
      for (Mesh::HalfedgeHandle g = start;; g = mesh.next_halfedge_handle(mesh.opposite_halfedge_handle(g))) {
        // A halfedge met twice, or a face an earlier step deleted, means the
        // walk is not on one fan (found by fuzzing: a halfedge at a
        // non-manifold vertex naming a deleted face). Left as it is.
        const Mesh::HalfedgeHandle in = mesh.opposite_halfedge_handle(g);
        const Mesh::FaceHandle f = mesh.face_handle(in);
        if (fan_.size() == kMaxFanFaces || std::find(fan_.begin(), fan_.end(), g) != fan_.end() ||
            (f.is_valid() && mesh.status(f).deleted())) {
          fits = false;
          break;
        }
        fan_.push_back(g);
        if (!f.is_valid()) break;  // g's opposite is the fan's incoming boundary halfedge
      }
      // A lone edge (no face on either side) is not a fan.
      if (!fits || fan_.size() < 2 || mesh.n_vertices() + 1 > max_vertices_) {
        complete = false;
        break;
      }
      // Re-point the fan's incoming halfedges at the copy: faces, edges and
      // their handles stay as they are (later stages index marks by them).
      const Mesh::VertexHandle copy = mesh.add_vertex(mesh.point(v));
      mesh.data(copy) = mesh.data(v);
      mesh.set_normal(copy, mesh.normal(v));
      for (const Mesh::HalfedgeHandle g : fan_) mesh.set_vertex_handle(mesh.opposite_halfedge_handle(g), copy);
      // Boundary links: the fan's incoming boundary halfedge now leads
      // straight to its own outgoing one; whatever led into `start` before
      // takes over where the incoming one led.
      const Mesh::HalfedgeHandle in_fan = mesh.opposite_halfedge_handle(fan_.back());
      const Mesh::HalfedgeHandle into_start = mesh.prev_halfedge_handle(start);
      const Mesh::HalfedgeHandle after_in = mesh.next_halfedge_handle(in_fan);
      if (into_start != in_fan) {
        mesh.set_next_halfedge_handle(into_start, after_in);
        mesh.set_next_halfedge_handle(in_fan, start);
      }
      mesh.set_halfedge_handle(copy, start);
      mesh.set_halfedge_handle(v, keep);
      if (copies_.size() < copies_.capacity()) copies_.push_back({v, copy});
      ++stats.copies_added;
    }
    if (!complete) ++stats.left;
  }
  return stats;
}

}  // namespace boothscan::core
