#include "core/rim_depth.h"

#include "core/raw_depth.h"

namespace boothscan::core {

int deepen_rim(Mesh& mesh, std::span<const Mesh::VertexHandle> loop, DepthView raw, const Intrinsics& k,
               const RimDepthParams& params) {
  if (!params.enabled || raw.empty() || !k.valid()) return 0;
  const double tol_m = params.max_step_mm * 1e-3;
  int moved = 0;
  for (const Mesh::VertexHandle v : loop) {
    if (!v.is_valid() || mesh.status(v).deleted()) continue;
    const auto& data = mesh.data(v);
    if (data.kind != VertexKind::Silhouette || data.occluder != 0) continue;
    const Mesh::Point p = mesh.point(v);
    const double z = p[2];
    if (!(z > 0)) continue;
    // The vertex's own pixel, not its contour point: lifting put a
    // silhouette vertex on the pixel its depth came from.
    const auto [u, w] = k.nearest_pixel(p[0], p[1], z);
    const double deepest = deepest_raw_depth_m(raw, u, w, z, tol_m, params.radius_px);
    if (!(deepest > z)) continue;
    mesh.set_point(v, p * (deepest / z));
    ++moved;
  }
  return moved;
}

}  // namespace boothscan::core
