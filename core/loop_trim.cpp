#include "core/loop_trim.h"

#include <algorithm>
#include <array>

namespace boothscan::core {

namespace {

// The fill adds the bridge a-b as a side of a new face: not where an edge
// joins them already, nor from a vertex to itself or to a split copy of
// itself (core/vertex_split: the same point, so the face would be degenerate).
bool can_bridge(const Mesh& mesh, Mesh::VertexHandle a, Mesh::VertexHandle b) {
  return a != b && !mesh.find_halfedge(a, b).is_valid() && (mesh.point(a) - mesh.point(b)).sqrnorm() >= 1e-12;
}

}  // namespace

LoopTrimmer::LoopTrimmer(const Limits& limits) {
  const auto n = static_cast<std::size_t>(std::max(3, limits.max_loop_vertices));
  vertices_.assign(n, Mesh::VertexHandle());
  bridge_after_.assign(n, 0);
  near_.assign(n, 0);
}

BoundaryLoop LoopTrimmer::trim(const Mesh& mesh, const BoundaryLoop& loop, const LoopTrimParams& params,
                               LoopTrimStats& stats) {
  const std::size_t n = loop.vertices.size();
  if (!(params.near_gap_mm > 0) || n > vertices_.size() || n < 5) return loop;
  // A short loop: as many neighbours on each side as it has.
  const int w = std::clamp(params.window, 1, std::min(8, static_cast<int>((n - 1) / 2)));
  const double gap_m = params.near_gap_mm * 1e-3;
  const auto z = [&](std::size_t i) { return mesh.point(loop.vertices[i % n])[2]; };
  for (std::size_t i = 0; i < n; ++i) {
    std::array<double, 16> around{};
    int m = 0;
    for (int d = 1; d <= w; ++d) {
      around[static_cast<std::size_t>(m++)] = z(i + static_cast<std::size_t>(d));
      around[static_cast<std::size_t>(m++)] = z(i + n - static_cast<std::size_t>(d));
    }
    std::nth_element(around.begin(), around.begin() + m / 2, around.begin() + m);
    near_[i] = z(i) < around[static_cast<std::size_t>(m / 2)] - gap_m ? 1 : 0;
  }
  const auto bridge = [&](std::size_t i) -> std::uint8_t {
    return i < loop.bridge_after.size() ? loop.bridge_after[i] : 0;
  };
  // Start at a kept vertex, so that every run of near ones lies between two.
  std::size_t start = 0;
  while (start < n && near_[start]) ++start;
  if (start == n) return loop;
  std::size_t out = 0, left_out = 0;
  for (std::size_t k = 0; k < n;) {
    const std::size_t i = (start + k) % n;
    vertices_[out] = loop.vertices[i];
    bridge_after_[out] = bridge(i);
    ++out;
    std::size_t run = 0;
    while (k + 1 + run < n && near_[(start + k + 1 + run) % n]) ++run;
    if (run > 0) {
      const Mesh::VertexHandle a = loop.vertices[i], b = loop.vertices[(start + k + 1 + run) % n];
      if (!can_bridge(mesh, a, b) || n - left_out - run < 3) {
        ++stats.runs_kept;
        for (std::size_t r = 1; r <= run; ++r) {
          const std::size_t j = (start + k + r) % n;
          vertices_[out] = loop.vertices[j];
          bridge_after_[out] = bridge(j);
          ++out;
        }
      } else {
        bridge_after_[out - 1] = 1;
        left_out += run;
      }
    }
    k += 1 + run;
  }
  left_out += leave_out_spikes(mesh, out, gap_m);
  if (out == n || out < 3) return loop;
  stats.vertices_left_out += static_cast<int>(left_out);
  BoundaryLoop trimmed = loop;
  trimmed.vertices = {vertices_.data(), out};
  trimmed.bridge_after = {bridge_after_.data(), out};
  // vertices[0] -> vertices[1] may now be a bridge: then no halfedge yet.
  trimmed.first = bridge_after_[0] ? Mesh::HalfedgeHandle() : mesh.find_halfedge(vertices_[0], vertices_[1]);
  return trimmed;
}

// Why a second pass: the median test sees a vertex against 2 x window
// neighbours, and a lone vertex of another layer next to a run of near ones
// passes it. arm-across: where the loop turns round the flank's end, one
// vertex on the upper arm (2.080 m) sat between the flank above the forearm
// (2.140 m) and below it (2.135 m), next to an elbow vertex the first pass
// left out; its 16 neighbours' median (2.103 m, mostly the belly) was only
// 23 mm deeper, and the membrane anchored to it stayed 15-40 mm in front of
// the flank.
std::size_t LoopTrimmer::leave_out_spikes(const Mesh& mesh, std::size_t& out, double gap_m) {
  if (out < 4) return 0;
  const auto z = [&](std::size_t i) { return mesh.point(vertices_[i % out])[2]; };
  // Two spikes are never neighbours: each would be the nearer by the gap.
  std::size_t spikes = 0;
  for (std::size_t i = 0; i < out; ++i) {
    near_[i] = z(i) < z(i + 1) - gap_m && z(i) < z(i + out - 1) - gap_m ? 1 : 0;
    spikes += near_[i];
  }
  if (spikes == 0 || out - spikes < 3) return 0;
  // Begin at a kept vertex (the next one is, when the first is a spike).
  if (near_[0]) {
    std::rotate(vertices_.begin(), vertices_.begin() + 1, vertices_.begin() + static_cast<std::ptrdiff_t>(out));
    std::rotate(bridge_after_.begin(), bridge_after_.begin() + 1, bridge_after_.begin() + static_cast<std::ptrdiff_t>(out));
    std::rotate(near_.begin(), near_.begin() + 1, near_.begin() + static_cast<std::ptrdiff_t>(out));
  }
  std::size_t kept = 0, left_out = 0;
  for (std::size_t i = 0; i < out; ++i) {
    if (near_[i]) {
      // Its neighbours are kept; the fill bridges them, as for a run above.
      if (can_bridge(mesh, vertices_[kept - 1], vertices_[(i + 1) % out])) {
        bridge_after_[kept - 1] = 1;
        ++left_out;
        continue;
      }
    }
    vertices_[kept] = vertices_[i];
    bridge_after_[kept] = bridge_after_[i];
    ++kept;
  }
  out = kept;
  return left_out;
}

}  // namespace boothscan::core
