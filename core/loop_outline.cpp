#include "core/loop_outline.h"

#include <algorithm>
#include <cmath>

namespace boothscan::core {

namespace {

struct Vec2 {
  double x = 0, y = 0;
};

Vec2 pixel_of(const Mesh& mesh, Mesh::VertexHandle v) {
  const auto p = mesh.data(v).pixel;
  return {p[0], p[1]};
}

// The deepest unfiltered depth within radius_px pixels of `p` that lies
// within tol_m of z_ref (metres; 0 when none). A contour point lies between
// the last body pixel and the first empty one, so its own pixel is often
// empty; and the 5x5 median reads an outline 10-40 mm nearer than the sensor
// did (it counts the empty pixels beyond as the smallest values), most where
// a flank falls away from the camera.
double deepest_raw_m(DepthView raw, Vec2 p, double z_ref, double tol_m, int radius_px) {
  double best = 0;
  const int x = static_cast<int>(std::lround(p.x)), y = static_cast<int>(std::lround(p.y));
  radius_px = std::min(radius_px, 3);
  for (int yy = std::max(0, y - radius_px); yy <= std::min(raw.height - 1, y + radius_px); ++yy)
    for (int xx = std::max(0, x - radius_px); xx <= std::min(raw.width - 1, x + radius_px); ++xx) {
      const double d_m = raw.at(xx, yy) * 1e-3;
      if (d_m > 0 && std::abs(d_m - z_ref) <= tol_m) best = std::max(best, d_m);
    }
  return best;
}

// How far the outline beyond `end` stands out of the bridge's line along the
// outward normal n, pixels (0 when it does not), from the first
// context_vertices vertices `step` walks along the boundary away from the
// hole. Only vertices that lie beyond `end` in the direction `away` (along
// the bridge, away from its other end) count: where the boundary runs back
// beside the bridge it is another part's outline across a gap (a torso's
// flank and the upper arm beside it, both ending under the forearm), not
// the same outline going on. `found` says whether any counted; `z_m` is the
// deepest of `end` and the counted vertices, each read from the mesh and
// from the unfiltered depth `raw` around it (an outline's surface turns away
// from the camera, and an upper arm's rim beside a flank is nearer).
template <class Step>
double outline_offset(const Mesh& mesh, Mesh::HalfedgeHandle h, Mesh::VertexHandle end, Vec2 n, Vec2 away,
                      const LoopOutlineParams& params, bool& found, double& z_m, Step step, DepthView raw) {
  const Vec2 e = pixel_of(mesh, end);
  const double z_end = mesh.point(end)[2], tol_m = params.max_depth_step_mm * 1e-3;
  double offset = 0;
  found = false;
  z_m = z_end;
  if (params.raw_radius_px >= 0) z_m = std::max(z_m, deepest_raw_m(raw, e, z_end, tol_m, params.raw_radius_px));
  for (int i = 0; i < params.context_vertices && h.is_valid(); ++i) {
    const auto v = step.vertex(h);
    if (v == end || mesh.data(v).occluder != 0 || std::abs(mesh.point(v)[2] - z_end) > tol_m) break;
    const Vec2 p = pixel_of(mesh, v);
    if ((p.x - e.x) * away.x + (p.y - e.y) * away.y > 0) {
      offset = std::max(offset, (p.x - e.x) * n.x + (p.y - e.y) * n.y);
      z_m = std::max(z_m, mesh.point(v)[2]);
      if (params.raw_radius_px >= 0)
        z_m = std::max(z_m, deepest_raw_m(raw, p, mesh.point(v)[2], tol_m, params.raw_radius_px));
      found = true;
    }
    h = step.next(h);
  }
  return offset;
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
  if (!params.enabled || n < 3 || loop.bridge_after.size() < n || !k.valid() || !(params.spacing_px > 0)) return loop;
  // A loop of negative signed area (core/hole_loop.h) has the hole on the
  // right of each edge as the image shows it (u right, v down), so outward is
  // the edge's left, (-dv, du); the sign is read, not assumed.
  double area2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2 a = pixel_of(mesh, loop.vertices[i]), b = pixel_of(mesh, loop.vertices[(i + 1) % n]);
    area2 += a.x * b.y - b.x * a.y;
  }
  const double side = area2 < 0 ? 1.0 : -1.0;
  // The outline beyond a bridge's start runs on from it (next halfedges);
  // the one before its end runs into it (previous halfedges).
  struct Forward {
    const Mesh& m;
    Mesh::VertexHandle vertex(Mesh::HalfedgeHandle h) const { return m.to_vertex_handle(h); }
    Mesh::HalfedgeHandle next(Mesh::HalfedgeHandle h) const { return m.next_halfedge_handle(h); }
  };
  struct Backward {
    const Mesh& m;
    Mesh::VertexHandle vertex(Mesh::HalfedgeHandle h) const { return m.from_vertex_handle(h); }
    Mesh::HalfedgeHandle next(Mesh::HalfedgeHandle h) const { return m.prev_halfedge_handle(h); }
  };

  if (n > vertices_.size()) return loop;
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
    const Vec2 d{pb.x - pa.x, pb.y - pa.y};
    const double len = std::hypot(d.x, d.y);
    if (len < params.min_bridge_px) continue;
    const Vec2 nrm{-d.y / len * side, d.x / len * side};
    bool found_a = false, found_b = false;
    double za = 0, zb = 0;
    // The boundary goes on from a away from the hole, and comes into b from it.
    const double off_a = std::min(params.max_offset_px, outline_offset(mesh, mesh.next_halfedge_handle(h_in), a, nrm,
                                                                       Vec2{-d.x, -d.y}, params, found_a, za,
                                                                       Forward{mesh}, raw));
    const double off_b = std::min(params.max_offset_px, outline_offset(mesh, mesh.prev_halfedge_handle(h_out), b, nrm,
                                                                       d, params, found_b, zb, Backward{mesh}, raw));
    if (!found_a || !found_b || std::max(off_a, off_b) < params.min_offset_px) continue;
    const int m = std::max(1, static_cast<int>(len / params.spacing_px) - 1);
    // The loop stays within core.limits.max_loop_vertices (the fill's limit).
    if (added + m > kMaxOutlineVerticesPerLoop || n + static_cast<std::size_t>(added + m) > vertices_.size()) continue;
    for (int j = 1; j <= m; ++j) {
      const double t = static_cast<double>(j) / (m + 1);
      const double off = off_a * (1 - t) + off_b * t;
      const double u = pa.x + t * d.x + off * nrm.x, v = pa.y + t * d.y + off * nrm.y;
      const double z = za * (1 - t) + zb * t;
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
