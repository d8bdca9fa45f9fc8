#include "core/repair.h"

#include <cmath>
#include <string>

namespace boothscan::core {

CollapsedAreaRepair::CollapsedAreaRepair(const Limits& limits) {
  const MeshCapacity cap = mesh_capacity(limits);
  max_vertices_ = cap.vertices;
  max_halfedges_ = 2 * cap.edges;
  visited_.resize(max_halfedges_);
  pending_.reserve(max_halfedges_);
}

Result<RepairStats> CollapsedAreaRepair::run(Mesh& mesh, const CurtainMarks& marks, const RepairParams& params) {
  if (mesh.n_vertices() > max_vertices_ || mesh.n_halfedges() > max_halfedges_)
    return fail(Errc::LimitExceeded, "repair: mesh of " + std::to_string(mesh.n_vertices()) +
                                         " vertices exceeds core.limits.max_samples / core.limits.max_triangles");
  RepairStats stats;
  auto is_new = [&](Mesh::HalfedgeHandle h) {
    const auto e = static_cast<std::size_t>(mesh.edge_handle(h).idx());
    return e >= marks.was_boundary.size() || marks.was_boundary[e] == 0;
  };
  // Snapshot the occluder's boundary first (cycle order), so the faces added
  // below neither extend nor repeat the single pass.
  std::fill_n(visited_.begin(), mesh.n_halfedges(), std::uint8_t{0});
  pending_.clear();
  for (auto h0 : mesh.halfedges()) {
    if (!mesh.is_boundary(h0) || visited_[static_cast<std::size_t>(h0.idx())]) continue;
    auto h = h0;
    std::size_t steps = 0;
    do {
      visited_[static_cast<std::size_t>(h.idx())] = 1;
      const auto v = mesh.from_vertex_handle(h);
      if (mesh.data(v).occluder != 0 && is_new(h)) pending_.push_back(h);
      h = mesh.next_halfedge_handle(h);
    } while (h != h0 && ++steps < max_halfedges_);
  }

  for (auto in : pending_) {
    // `in` = u -> v; it must still be boundary and followed by v -> w.
    if (!mesh.is_boundary(in)) continue;
    const auto out = mesh.next_halfedge_handle(in);
    const auto u = mesh.from_vertex_handle(in), v = mesh.to_vertex_handle(in), w = mesh.to_vertex_handle(out);
    const std::uint8_t id = mesh.data(v).occluder;
    if (id == 0 || mesh.data(u).occluder != id || mesh.data(w).occluder != id || !is_new(out) || u == w) continue;
    ++stats.boundary_vertices;
    const auto pu = mesh.data(u).pixel, pv = mesh.data(v).pixel, pw = mesh.data(w).pixel;
    const double ax = pv[0] - pu[0], ay = pv[1] - pu[1], bx = pw[0] - pv[0], by = pw[1] - pv[1];
    // add_face(u, v, w) on boundary halfedges u->v->w has the mesh's
    // orientation iff its image area is negative (hole_loop.h): otherwise the
    // triangle would fold over the surface (a convex corner, not a notch).
    if (!(ax * by - ay * bx < 0.0)) continue;
    const double cx = pu[0] - pv[0], cy = pu[1] - pv[1], dx = pw[0] - pv[0], dy = pw[1] - pv[1];
    const double norm = std::sqrt((cx * cx + cy * cy) * (dx * dx + dy * dy));
    if (!(norm > 0.0) || !((cx * dx + cy * dy) / norm > params.min_cos)) continue;
    const auto f = mesh.add_face(u, v, w);
    if (!f.is_valid()) {
      ++stats.refused;
      continue;
    }
    ++stats.notches_closed;
  }
  return stats;
}

}  // namespace boothscan::core
