#include "core/bridge.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace boothscan::core {

BridgeBuilder::BridgeBuilder(const Limits& limits) {
  const MeshCapacity cap = mesh_capacity(limits);
  max_vertices_ = cap.vertices;
  max_halfedges_ = 2 * cap.edges;
  max_loop_ = static_cast<std::size_t>(std::max(limits.max_loop_vertices, 3));
  max_holes_ = static_cast<std::size_t>(std::max(limits.max_holes, 1));
  visited_.resize(max_halfedges_);
  chains_.reserve(max_halfedges_ / 2);
  out_.resize(max_loop_ + 1);
  out_bridge_.resize(max_loop_ + 1);
  storage_.resize(max_holes_ * max_loop_);
  bridge_storage_.resize(max_holes_ * max_loop_);
  loops_.reserve(max_holes_);
  votes_.resize(256);
}

bool BridgeBuilder::on_body_boundary(const Mesh& mesh, const CurtainMarks& marks, Mesh::HalfedgeHandle h) const {
  if (!mesh.is_boundary(h)) return false;
  const auto e = static_cast<std::size_t>(mesh.edge_handle(h).idx());
  if (e < marks.was_boundary.size() && marks.was_boundary[e] != 0) return false;  // the silhouette
  const auto a = mesh.from_vertex_handle(h), b = mesh.to_vertex_handle(h);
  if (mesh.data(a).occluder != 0 || mesh.data(b).occluder != 0) return false;  // the occluder's rim
  auto behind = [&](Mesh::VertexHandle v) {
    const auto i = static_cast<std::size_t>(v.idx());
    return i < marks.behind.size() && marks.behind[i] != 0;
  };
  return behind(a) || behind(b);
}

bool BridgeBuilder::closes_to(const Mesh& mesh, Mesh::VertexHandle from, Mesh::VertexHandle to) const {
  // What the fill (stage 8) accepts as a loop's side: a free boundary
  // halfedge in loop order, or a bridge between vertices no edge joins.
  const auto h = mesh.find_halfedge(from, to);
  return h.is_valid() ? mesh.is_boundary(h) : mesh.point(from) != mesh.point(to);
}

std::uint8_t BridgeBuilder::vote(const Mesh& mesh, const CurtainMarks& marks, Mesh::HalfedgeHandle first,
                                 int edges) {
  std::fill(votes_.begin(), votes_.end(), std::uint16_t{0});
  auto h = first;
  for (int k = 0; k <= edges; ++k) {
    const auto v = k < edges ? mesh.from_vertex_handle(h) : mesh.to_vertex_handle(mesh.prev_halfedge_handle(h));
    const auto i = static_cast<std::size_t>(v.idx());
    if (i < marks.behind.size() && marks.behind[i] != 0 && votes_[marks.behind[i]] < 0xffff) ++votes_[marks.behind[i]];
    if (k < edges) h = mesh.next_halfedge_handle(h);
  }
  const auto best = std::max_element(votes_.begin() + 1, votes_.end());
  return static_cast<std::uint8_t>(*best == 0 ? 0 : best - votes_.begin());
}

void BridgeBuilder::push(Mesh::VertexHandle v, bool bridge_after) {
  // Counts past the limit too, so emit() can report the true length.
  if (out_count_ <= max_loop_) {
    out_[out_count_] = v;
    out_bridge_[out_count_] = bridge_after ? 1 : 0;
  }
  ++out_count_;
}

void BridgeBuilder::emit(std::uint8_t occluder, Mesh::HalfedgeHandle first, bool bridged, const BridgeParams& params,
                         BridgeStats& stats) {
  const std::size_t n = out_count_;
  stats.longest_loop = std::max(stats.longest_loop, static_cast<int>(n));
  if (out_overflow_ || n > max_loop_) {
    ++stats.loops_too_long;
    return;
  }
  if (n < static_cast<std::size_t>(std::max(params.min_loop_vertices, 3))) {
    ++stats.notches;
    return;
  }
  if (loops_.size() >= max_holes_) {
    ++stats.loops_over_limit;
    return;
  }
  const std::size_t offset = loops_.size() * max_loop_;
  std::copy_n(out_.begin(), n, storage_.begin() + static_cast<std::ptrdiff_t>(offset));
  std::copy_n(out_bridge_.begin(), n, bridge_storage_.begin() + static_cast<std::ptrdiff_t>(offset));
  loops_.push_back(BoundaryLoop{std::span<const Mesh::VertexHandle>(storage_.data() + offset, n), first, occluder,
                                std::span<const std::uint8_t>(bridge_storage_.data() + offset, n), bridged});
  if (bridged) {
    ++stats.bridged_loops;
    for (std::size_t i = 0; i < n; ++i) stats.bridge_edges += out_bridge_[i];
  } else {
    ++stats.closed_loops;
  }
}

Result<BridgeStats> BridgeBuilder::run(const Mesh& mesh, const CurtainMarks& marks, const BridgeParams& params) {
  if (mesh.n_vertices() > max_vertices_ || mesh.n_halfedges() > max_halfedges_)
    return fail(Errc::LimitExceeded, "bridge: mesh of " + std::to_string(mesh.n_vertices()) +
                                         " vertices exceeds core.limits.max_samples / core.limits.max_triangles");
  if (!(params.max_bridge_px >= 0) || !(params.bridge_depth_scale_m >= 0) || params.min_loop_vertices < 3)
    return fail(Errc::InvalidInput, "bridge: BridgeParams::max_bridge_px and bridge_depth_scale_m must be >= 0 and "
                                    "min_loop_vertices >= 3");
  BridgeStats stats;
  loops_.clear();
  chains_.clear();
  std::fill_n(visited_.begin(), mesh.n_halfedges(), std::uint8_t{0});
  auto body = [&](Mesh::HalfedgeHandle h) { return on_body_boundary(mesh, marks, h); };
  auto visited = [&](Mesh::HalfedgeHandle h) -> std::uint8_t& { return visited_[static_cast<std::size_t>(h.idx())]; };

  // Chains: maximal runs of body-boundary halfedges, each starting where the
  // previous boundary halfedge is not one.
  for (auto h0 : mesh.halfedges()) {
    if (visited(h0) || !body(h0) || body(mesh.prev_halfedge_handle(h0))) continue;
    Chain c;
    c.first = h0;
    auto h = h0;
    for (;;) {
      visited(h) = 1;
      ++c.edges;
      const auto next = mesh.next_halfedge_handle(h);
      if (!body(next) || visited(next)) break;
      h = next;
    }
    c.last = h;
    c.occluder = vote(mesh, marks, c.first, c.edges);
    chains_.push_back(c);
  }
  stats.chains = static_cast<int>(chains_.size());

  // Closed cycles made only of body-boundary halfedges: holes as they are.
  // A cycle winding the other way (positive image area) is the outline of a
  // piece of body cut free by the removal, not a hole in it.
  for (auto h0 : mesh.halfedges()) {
    if (visited(h0) || !body(h0)) continue;
    out_count_ = 0;
    out_overflow_ = false;
    double area2 = 0.0;
    auto h = h0;
    do {
      visited(h) = 1;
      const auto p = mesh.data(mesh.from_vertex_handle(h)).pixel, q = mesh.data(mesh.to_vertex_handle(h)).pixel;
      area2 += static_cast<double>(p[0]) * q[1] - static_cast<double>(q[0]) * p[1];
      push(mesh.from_vertex_handle(h), false);
      h = mesh.next_halfedge_handle(h);
    } while (h != h0 && out_count_ <= max_halfedges_);
    out_overflow_ = out_count_ > max_loop_;
    if (area2 >= 0.0) continue;
    emit(vote(mesh, marks, h0, static_cast<int>(std::min(out_count_, max_halfedges_))), h0, false, params, stats);
  }

  // Open chains, longest first, are linked into loops by bridge edges.
  std::sort(chains_.begin(), chains_.end(), [](const Chain& a, const Chain& b) {
    return a.edges != b.edges ? a.edges > b.edges : a.first.idx() < b.first.idx();
  });
  link_chains(mesh, params, stats);
  return stats;
}

void BridgeBuilder::link_chains(const Mesh& mesh, const BridgeParams& params, BridgeStats& stats) {
  auto pixel_distance = [&](Mesh::VertexHandle a, Mesh::VertexHandle b) {
    return static_cast<double>((mesh.data(a).pixel - mesh.data(b).pixel).norm());
  };
  // Eq. 2 bridges across the arm to the vertex with little x and z
  // difference. A chain start at another depth is, at the same distance,
  // often on another stretch of the body (the chest showing between two
  // forearms, 7 cm nearer than the flank the chain ended on), so depth
  // lengthens the distance.
  auto bridge_cost = [&](Mesh::VertexHandle a, Mesh::VertexHandle b) {
    const double d = pixel_distance(a, b);
    if (!(params.bridge_depth_scale_m > 0)) return d;
    return d * (1 + std::abs(mesh.point(a)[2] - mesh.point(b)[2]) / params.bridge_depth_scale_m);
  };
  for (std::size_t s = 0; s < chains_.size(); ++s) {
    if (chains_[s].loop != 0) continue;
    out_count_ = 0;
    out_overflow_ = false;
    std::uint8_t id = chains_[s].occluder;
    const auto loop_start = mesh.from_vertex_handle(chains_[s].first);
    std::size_t c = s;
    // Where the current chain's vertices begin in out_, and whether the loop
    // reached it through a copy of its first vertex.
    std::size_t chain_begin = 0;
    bool enter_past_first = false;
    for (;;) {
      Chain& chain = chains_[c];
      chain.loop = s + 1;
      chain_begin = out_count_;
      // The chain's vertices but its last: from_vertex of each halfedge. A
      // chain entered through a copy of its first vertex (core/vertex_split)
      // leaves that copy out: the bridge runs from the copy's twin to the
      // chain's second vertex, and the copy's own boundary edge stays open
      // as a slit of no area.
      auto h = chain.first;
      for (int k = 0; k < chain.edges; ++k) {
        if (k > 0 || !enter_past_first) push(mesh.from_vertex_handle(h), false);
        h = mesh.next_halfedge_handle(h);
      }
      const auto end = mesh.to_vertex_handle(chain.last);
      // The nearest start of an unused chain. Chains behind different
      // occluders are linked too: two forearms crossed in front of the body
      // hide one region whose boundary is behind one arm above, the other
      // below.
      double best = std::numeric_limits<double>::infinity();
      std::size_t next = chains_.size();
      for (std::size_t k = 0; k < chains_.size(); ++k) {
        if (chains_[k].loop != 0) continue;
        const auto start = mesh.from_vertex_handle(chains_[k].first);
        // Vertices already joined by an edge with a face on the hole's side
        // are not across a hole from each other: that face lies between them.
        if (start != end) {
          const auto existing = mesh.find_halfedge(end, start);
          if (existing.is_valid() && !mesh.is_boundary(existing)) continue;
          // Copies of one split vertex (core/vertex_split) are one point of
          // the boundary: the loop goes on along that chain, past the copy
          // (an edge between copies would have no length). A chain of one
          // edge has nothing past its copy.
          if (mesh.point(start) == mesh.point(end) && chains_[k].edges < 2) continue;
        }
        const double d = bridge_cost(end, start);
        if (d < best) best = d, next = k;
      }
      const double home = bridge_cost(end, loop_start);
      const bool too_far =
          next < chains_.size() && pixel_distance(end, mesh.from_vertex_handle(chains_[next].first)) > params.max_bridge_px;
      if (next == chains_.size() || too_far || home <= best) {
        // Close the loop: back to its own start, by a bridge edge unless the
        // chain already arrived there.
        if (end == loop_start) break;
        if (closes_to(mesh, end, loop_start)) {
          push(end, true);
          break;
        }
        // A copy of the start is the start: the loop closes from the vertex
        // before it. Otherwise an edge with a face on the hole's side joins
        // the two (that face lies between them, so no bridge can): the loop
        // leaves out its last chain (unless that is its only one), and then
        // vertices from its end, until it can close; what they bounded
        // stays an open notch.
        if (mesh.point(end) != mesh.point(loop_start) && chain_begin > 0) out_count_ = chain_begin;
        while (out_count_ > 1 && out_count_ <= max_loop_ + 1 && !closes_to(mesh, out_[out_count_ - 1], loop_start))
          --out_count_;
        if (out_count_ >= 1 && out_count_ <= max_loop_ + 1) out_bridge_[out_count_ - 1] = 1;
        break;
      }
      // Bridge to the next chain (no edge when it starts where this ends, or
      // at a copy of where it ends).
      const auto next_start = mesh.from_vertex_handle(chains_[next].first);
      enter_past_first = next_start != end && mesh.point(next_start) == mesh.point(end);
      if (end != next_start) push(end, true);
      c = next;
    }
    out_overflow_ = out_count_ > max_loop_;
    bool bridged = false;
    double area2 = 0.0;
    const std::size_t n = std::min(out_count_, max_loop_);
    for (std::size_t i = 0; i < n; ++i) {
      bridged |= out_bridge_[i] != 0;
      const auto p = mesh.data(out_[i]).pixel, q = mesh.data(out_[(i + 1) % n]).pixel;
      area2 += static_cast<double>(p[0]) * q[1] - static_cast<double>(q[0]) * p[1];
    }
    // A loop that winds like a face's outline encloses no hole (a chain and
    // its own chord around a bulge of the body's boundary).
    // Its chains are free again for the loops after it: a loop begins at the
    // longest chain left, and when that chain's own loop is such a notch
    // the chains are still the boundary of a hole another loop will need
    // (side-step: the arm's upper edge, its longest chain, was left out).
    if (area2 >= 0.0 && !out_overflow_) {
      ++stats.notches;
      for (Chain& chain : chains_)
        if (chain.loop == s + 1) chain.loop = 0;
      continue;
    }
    emit(id, chains_[s].first, bridged, params, stats);
  }
}

}  // namespace boothscan::core
