#include "core/loop_outline.h"

#include <algorithm>
#include <cmath>

#include "core/raw_depth.h"

namespace boothscan::core {

namespace {

using Vec2 = OpenMesh::Vec2d;  // pixels (u right, v down); | is the dot product

Vec2 pixel_of(const Mesh& mesh, Mesh::VertexHandle v) {
  const auto p = mesh.data(v).pixel;
  return {p[0], p[1]};
}

// The outline beyond one end of a bridge, as read for bending it.
struct OutlineSide {
  bool found = false;  // a vertex counted
  double offset_px = 0;  // how far the counted vertices stand out along the outward normal (>= 0)
  double depth_m = 0;  // the deepest of the end and the counted vertices, mesh and unfiltered depth
};

// Reads the first context_vertices vertices along the boundary from `h`,
// away from the hole: forward (next halfedges, their to-vertices) beyond a
// bridge's start, backward (previous halfedges, their from-vertices) before
// its end. Only vertices that lie beyond `end` in the direction `away`
// (along the bridge, away from its other end) count: where the boundary runs
// back beside the bridge it is another part's outline across a gap (a
// torso's flank and the upper arm beside it, both ending under the
// forearm), not the same outline going on. The depth is the deepest because
// an outline's surface turns away from the camera, and an upper arm's rim
// beside a flank is nearer.
OutlineSide read_outline(const Mesh& mesh, Mesh::HalfedgeHandle h, bool forward, Mesh::VertexHandle end,
                         Vec2 outward, Vec2 away, const LoopOutlineParams& params, DepthView raw) {
  const Vec2 e = pixel_of(mesh, end);
  const double z_end = mesh.point(end)[2], tol_m = params.max_depth_step_mm * 1e-3;
  const bool read_raw = params.raw_radius_px >= 0;
  OutlineSide side;
  side.depth_m = z_end;
  if (read_raw)
    side.depth_m = std::max(side.depth_m, deepest_raw_depth_m(raw, e[0], e[1], z_end, tol_m, params.raw_radius_px));
  for (int i = 0; i < params.context_vertices && h.is_valid(); ++i) {
    const auto v = forward ? mesh.to_vertex_handle(h) : mesh.from_vertex_handle(h);
    const double z = mesh.point(v)[2];
    if (v == end || mesh.data(v).occluder != 0 || std::abs(z - z_end) > tol_m) break;
    const Vec2 p = pixel_of(mesh, v);
    if (((p - e) | away) > 0) {
      side.found = true;
      side.offset_px = std::max(side.offset_px, (p - e) | outward);
      side.depth_m = std::max(side.depth_m, z);
      if (read_raw)
        side.depth_m = std::max(side.depth_m, deepest_raw_depth_m(raw, p[0], p[1], z, tol_m, params.raw_radius_px));
    }
    h = forward ? mesh.next_halfedge_handle(h) : mesh.prev_halfedge_handle(h);
  }
  return side;
}

}  // namespace

LoopOutliner::LoopOutliner(const Limits& limits) {
  const auto n = static_cast<std::size_t>(std::max(3, limits.max_loop_vertices));
  vertices_.assign(n, Mesh::VertexHandle());
  bridge_after_.assign(n, 0);
}

BoundaryLoop LoopOutliner::bend(Mesh& mesh, const BoundaryLoop& loop, const Intrinsics& k,
                                const LoopOutlineParams& params, LoopOutlineStats& stats, DepthView raw) {
  const std::size_t n = loop.vertices.size();
  if (!params.enabled || n < 3 || n > vertices_.size() || loop.bridge_after.size() < n || !k.valid() ||
      !(params.spacing_px > 0))
    return loop;
  std::size_t out = 0;
  int added = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Mesh::VertexHandle a = loop.vertices[i], b = loop.vertices[(i + 1) % n];
    vertices_[out] = a;
    bridge_after_[out] = loop.bridge_after[i];
    ++out;
    if (!loop.bridge_after[i]) continue;
    // The loop's halfedges into a and out of b (boundary halfedges, unless
    // they are bridges too).
    const std::size_t ip = (i + n - 1) % n, in = (i + 1) % n;
    if (loop.bridge_after[ip] || loop.bridge_after[in]) continue;
    const auto h_in = mesh.find_halfedge(loop.vertices[ip], a);
    const auto h_out = mesh.find_halfedge(b, loop.vertices[(i + 2) % n]);
    if (!h_in.is_valid() || !h_out.is_valid() || !mesh.is_boundary(h_in) || !mesh.is_boundary(h_out)) continue;
    const Vec2 pa = pixel_of(mesh, a), pb = pixel_of(mesh, b);
    const Vec2 d = pb - pa;
    const double len = d.norm();
    if (len < params.min_bridge_px) continue;
    // A hole loop has negative signed area in the image (core/hole_loop.h):
    // the hole lies on the right of each edge as the image shows it (u
    // right, v down), so outward is the edge's left.
    const Vec2 outward = Vec2(-d[1], d[0]) / len;
    // The boundary goes on from a away from the hole, and comes into b from it.
    const OutlineSide at_a = read_outline(mesh, mesh.next_halfedge_handle(h_in), true, a, outward, -d, params, raw);
    const OutlineSide at_b = read_outline(mesh, mesh.prev_halfedge_handle(h_out), false, b, outward, d, params, raw);
    const double off_a = std::min(params.max_offset_px, at_a.offset_px);
    const double off_b = std::min(params.max_offset_px, at_b.offset_px);
    if (!at_a.found || !at_b.found || std::max(off_a, off_b) < params.min_offset_px) continue;
    const int m = std::max(1, static_cast<int>(len / params.spacing_px) - 1);
    // The loop stays within core.limits.max_loop_vertices (the fill's limit).
    if (added + m > kMaxOutlineVerticesPerLoop || n + static_cast<std::size_t>(added + m) > vertices_.size()) continue;
    for (int j = 1; j <= m; ++j) {
      const double t = static_cast<double>(j) / (m + 1);
      const double off = off_a * (1 - t) + off_b * t;
      const Vec2 q = pa + d * t + outward * off;
      const double u = q[0], v = q[1];
      const double z = at_a.depth_m * (1 - t) + at_b.depth_m * t;
      const auto vh = mesh.add_vertex(Mesh::Point((u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z));
      auto& data = mesh.data(vh);
      data.pixel = OpenMesh::Vec2f(static_cast<float>(u), static_cast<float>(v));
      data.kind = VertexKind::Filled;
      data.occluder = 0;
      vertices_[out] = vh;
      bridge_after_[out] = 1;
      ++out;
    }
    added += m;
    ++stats.bridges_bent;
  }
  if (added == 0) return loop;
  stats.vertices_added += added;
  BoundaryLoop bent = loop;
  bent.vertices = std::span<const Mesh::VertexHandle>(vertices_.data(), out);
  bent.bridge_after = std::span<const std::uint8_t>(bridge_after_.data(), out);
  return bent;
}

}  // namespace boothscan::core
