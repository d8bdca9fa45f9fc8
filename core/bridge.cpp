#include "core/bridge.h"

#include <algorithm>
#include <string>

namespace boothscan::core {

BridgeBuilder::BridgeBuilder(const Limits& limits) {
  const MeshCapacity cap = mesh_capacity(limits);
  max_vertices_ = cap.vertices;
  max_halfedges_ = 2 * cap.edges;
  max_loop_ = static_cast<std::size_t>(std::max(limits.max_loop_vertices, 3));
  max_holes_ = static_cast<std::size_t>(std::max(limits.max_holes, 1));
  visited_.resize(max_halfedges_);
  cycle_.reserve(max_halfedges_);
  runs_.reserve(max_halfedges_);
  storage_.resize(max_holes_ * max_loop_);
  loops_.reserve(max_holes_);
  votes_.resize(256);
}

bool BridgeBuilder::is_new(const Mesh& mesh, const CurtainMarks& marks, Mesh::HalfedgeHandle h) const {
  const auto e = static_cast<std::size_t>(mesh.edge_handle(h).idx());
  return e >= marks.was_boundary.size() || marks.was_boundary[e] == 0;
}

void BridgeBuilder::emit(const CurtainMarks& marks, std::span<const Mesh::VertexHandle> loop,
                         Mesh::HalfedgeHandle first, bool bridged, BridgeStats& stats) {
  stats.longest_loop = std::max(stats.longest_loop, static_cast<int>(loop.size()));
  if (loop.size() > max_loop_) {
    ++stats.loops_too_long;
    return;
  }
  if (loops_.size() >= max_holes_) {
    ++stats.loops_over_limit;
    return;
  }
  std::fill(votes_.begin(), votes_.end(), std::uint16_t{0});
  for (auto vh : loop) {
    const auto i = static_cast<std::size_t>(vh.idx());
    if (i < marks.behind.size() && marks.behind[i] != 0 && votes_[marks.behind[i]] < 0xffff) ++votes_[marks.behind[i]];
  }
  const auto best = std::max_element(votes_.begin() + 1, votes_.end());
  const auto id = static_cast<std::uint8_t>(*best == 0 ? 0 : best - votes_.begin());
  const std::size_t offset = loops_.size() * max_loop_;
  if (loop.data() != storage_.data() + offset)
    std::copy(loop.begin(), loop.end(), storage_.begin() + static_cast<std::ptrdiff_t>(offset));
  loops_.push_back(BoundaryLoop{std::span<const Mesh::VertexHandle>(storage_.data() + offset, loop.size()), first,
                                id, bridged});
}

Result<BridgeStats> BridgeBuilder::run(Mesh& mesh, const CurtainMarks& marks, const BridgeParams& params) {
  if (mesh.n_vertices() > max_vertices_ || mesh.n_halfedges() > max_halfedges_)
    return fail(Errc::LimitExceeded, "bridge: mesh of " + std::to_string(mesh.n_vertices()) +
                                         " vertices exceeds core.limits.max_samples / core.limits.max_triangles");
  BridgeStats stats;
  loops_.clear();
  runs_.clear();
  std::fill_n(visited_.begin(), mesh.n_halfedges(), std::uint8_t{0});
  auto behind_vertex = [&](Mesh::VertexHandle v) {
    const auto i = static_cast<std::size_t>(v.idx());
    return mesh.data(v).occluder == 0 && i < marks.behind.size() && marks.behind[i] != 0;
  };
  auto enough_behind = [&](int behind, int total) {
    return total > 0 && behind >= params.min_behind_fraction * total;
  };

  // Phase 1: classify every boundary cycle as it was left by the removal.
  // Closed holes are emitted now; open runs are only recorded, because
  // bridging changes the cycles being walked.
  for (auto h0 : mesh.halfedges()) {
    if (!mesh.is_boundary(h0) || visited_[static_cast<std::size_t>(h0.idx())]) continue;
    cycle_.clear();
    auto h = h0;
    do {
      visited_[static_cast<std::size_t>(h.idx())] = 1;
      cycle_.push_back(h);
      h = mesh.next_halfedge_handle(h);
    } while (h != h0 && cycle_.size() < max_halfedges_);
    const auto n = cycle_.size();
    std::size_t n_new = 0;
    for (auto c : cycle_) n_new += is_new(mesh, marks, c);
    if (n_new == 0) continue;  // a silhouette, untouched

    if (n_new == n) {
      int behind = 0;
      double area2 = 0.0;
      for (auto c : cycle_) {
        const auto v = mesh.from_vertex_handle(c);
        behind += behind_vertex(v);
        const auto p = mesh.data(v).pixel, q = mesh.data(mesh.to_vertex_handle(c)).pixel;
        area2 += static_cast<double>(p[0]) * q[1] - static_cast<double>(q[0]) * p[1];
      }
      // Negative image area: a hole in the surface, not the outline of a part
      // (see hole_loop.h). The occluder's own outline has positive area.
      if (!enough_behind(behind, static_cast<int>(n)) || area2 >= 0.0) continue;
      if (n > max_loop_) {
        stats.longest_loop = std::max(stats.longest_loop, static_cast<int>(n));
        ++stats.loops_too_long;
        continue;
      }
      // Vertices go straight into the next free loop slot.
      if (loops_.size() >= max_holes_) {
        ++stats.loops_over_limit;
        continue;
      }
      Mesh::VertexHandle* out = storage_.data() + loops_.size() * max_loop_;
      for (std::size_t i = 0; i < n; ++i) out[i] = mesh.from_vertex_handle(cycle_[i]);
      emit(marks, std::span<const Mesh::VertexHandle>(out, n), cycle_[0], false, stats);
      ++stats.closed_loops;
      continue;
    }
    // Mixed cycle: maximal runs of new halfedges between original ones.
    for (std::size_t i = 0; i < n; ++i) {
      if (is_new(mesh, marks, cycle_[i]) || !is_new(mesh, marks, cycle_[(i + 1) % n])) continue;
      const std::size_t s = (i + 1) % n;
      std::size_t t = s, len = 1;
      while (is_new(mesh, marks, cycle_[(t + 1) % n])) {
        t = (t + 1) % n;
        ++len;
      }
      // Interior vertices v1..vk are the ends of the run's halfedges but the last.
      int behind = 0;
      for (std::size_t j = 0; j + 1 < len; ++j) behind += behind_vertex(mesh.to_vertex_handle(cycle_[(s + j) % n]));
      if (!enough_behind(behind, static_cast<int>(len) - 1)) continue;
      runs_.push_back(cycle_[s]);
      runs_.push_back(cycle_[t]);
    }
  }

  // Phase 2: bridge each open run between its intermediate points A and B.
  for (std::size_t r = 0; r + 1 < runs_.size(); r += 2) {
    const auto first = runs_[r], last = runs_[r + 1];
    if (!mesh.is_boundary(first) || !mesh.is_boundary(last)) {
      ++stats.unbridgeable_runs;
      continue;
    }
    const auto a = mesh.from_vertex_handle(first), b = mesh.to_vertex_handle(last);
    const auto v1 = mesh.to_vertex_handle(first), vk = mesh.from_vertex_handle(last);
    if (v1 == vk || mesh.next_halfedge_handle(first) == last) {
      // One or two interior vertices: a notch, filled outright (no hole).
      const auto f1 = mesh.add_face(a, v1, vk == v1 ? b : vk);
      const auto f2 = vk == v1 || !f1.is_valid() ? Mesh::FaceHandle() : mesh.add_face(a, vk, b);
      stats.bridge_faces += f1.is_valid() + f2.is_valid();
      if (!f1.is_valid()) ++stats.unbridgeable_runs;
      continue;
    }
    const auto f1 = mesh.add_face(a, v1, vk);
    if (!f1.is_valid()) {
      ++stats.unbridgeable_runs;
      continue;
    }
    const auto f2 = mesh.add_face(a, vk, b);
    stats.bridge_faces += 1 + f2.is_valid();
    if (!f2.is_valid()) ++stats.unbridgeable_runs;
    // The hole: v1 .. vk closed by the boundary halfedge vk -> v1.
    const auto h0 = mesh.find_halfedge(vk, v1);
    if (!h0.is_valid() || !mesh.is_boundary(h0)) continue;
    if (loops_.size() >= max_holes_) {
      ++stats.loops_over_limit;
      continue;
    }
    Mesh::VertexHandle* out = storage_.data() + loops_.size() * max_loop_;
    std::size_t count = 0;
    auto h = h0;
    do {
      if (count < max_loop_) out[count] = mesh.from_vertex_handle(h);
      ++count;
      h = mesh.next_halfedge_handle(h);
    } while (h != h0 && count <= max_halfedges_);
    if (count > max_loop_) {
      stats.longest_loop = std::max(stats.longest_loop, static_cast<int>(count));
      ++stats.loops_too_long;
      continue;
    }
    emit(marks, std::span<const Mesh::VertexHandle>(out, count), h0, true, stats);
    ++stats.bridged_loops;
  }
  return stats;
}

}  // namespace boothscan::core
