#include "core/column_prior.h"

#include <algorithm>
#include <array>
#include <cstdlib>

namespace boothscan::core {

namespace {

struct SideDepth {
  float depth_mm = 0;  // 0 = no surface found
  int rows = 0;        // rows from the vertex's pixel to the first surface pixel
};

// Walks column u from row v in direction dir (-1 up, +1 down) to the first
// pixel of the surface behind (not nearer than vertex_mm - gap_mm).
SideDepth find_surface(DepthView seen, int u, int v, int dir, float vertex_mm, const ColumnPriorParams& params) {
  const float min_mm = vertex_mm - static_cast<float>(params.layer_gap_mm);
  int missing = 0;
  for (int l = 1; l <= params.reach_px; ++l) {
    const int y = v + dir * l;
    if (y < 0 || y >= seen.height) return {};
    const float d = seen.at(u, y);
    if (d == 0.f) {
      if (++missing > params.max_missing_px) return {};
      continue;
    }
    missing = 0;
    if (d < min_mm) continue;  // the occluder
    // The median of the first median_px surface pixels outwards (empty ones
    // skipped): the pixel next to an occluder's edge is often a mix of both.
    std::array<float, 5> run{};
    int n = 0;
    for (int yy = y; n < params.median_px && yy >= 0 && yy < seen.height && std::abs(yy - y) <= 2 * params.median_px;
         yy += dir) {
      const float e = seen.at(u, yy);
      if (e >= min_mm) run[static_cast<std::size_t>(n++)] = e;
    }
    std::nth_element(run.begin(), run.begin() + n / 2, run.begin() + n);
    return {run[static_cast<std::size_t>(n / 2)], l};
  }
  return {};
}

}  // namespace

Result<ColumnPriorStats> apply_column_prior(Mesh& mesh, DepthView seen, const Intrinsics& intrinsics,
                                            const ColumnPriorParams& params) {
  if (params.reach_px < 1 || !(params.layer_gap_mm > 0) || params.max_missing_px < 0 || params.median_px < 1 ||
      params.median_px > 5)
    return fail(Errc::InvalidInput, "column prior: ColumnPriorParams reach_px must be >= 1, layer_gap_mm > 0, "
                                    "max_missing_px >= 0 and median_px 1..5");
  if (!intrinsics.valid()) return fail(Errc::InvalidInput, "column prior: intrinsics not valid");
  ColumnPriorStats stats;
  for (auto v : mesh.vertices()) {
    if (mesh.status(v).deleted() || mesh.data(v).kind != VertexKind::Filled) continue;
    ++stats.filled_vertices;
    if (!params.enabled || seen.empty()) continue;
    const Mesh::Point p = mesh.point(v);
    if (!(p[2] > 0)) continue;
    const auto [u, w] = intrinsics.nearest_pixel(p[0], p[1], p[2]);
    if (u < 0 || w < 0 || u >= seen.width || w >= seen.height) continue;
    const auto vertex_mm = static_cast<float>(p[2] * 1000.0);
    const SideDepth above = find_surface(seen, u, w, -1, vertex_mm, params);
    if (above.rows == 0) continue;
    const SideDepth below = find_surface(seen, u, w, 1, vertex_mm, params);
    if (below.rows == 0) continue;
    const double z_mm = (static_cast<double>(above.depth_mm) * below.rows + static_cast<double>(below.depth_mm) * above.rows) /
                        (above.rows + below.rows);
    mesh.set_point(v, p * (z_mm * 1e-3 / p[2]));
    ++stats.moved;
  }
  return stats;
}

}  // namespace boothscan::core
