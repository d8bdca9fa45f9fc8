#include "tests/support/baselines.h"

#include <cmath>
#include <numbers>
#include <vector>

namespace boothscan::test {
namespace {

using core::Mesh;
using Vec3 = OpenMesh::Vec3d;

// An edge is "shadowed" when it runs almost along the viewing ray of its
// first point (|cos| of the angle at least cos(tolerance)), as PCL decides.
bool shadowed(const Vec3& a, const Vec3& b, double cos_tolerance) {
  const Vec3 to_viewer = -a;
  const Vec3 edge = b - a;
  const double denom = to_viewer.norm() * edge.norm();
  if (!(denom > 0)) return false;
  return std::abs((to_viewer | edge) / denom) >= cos_tolerance;
}

void mesh_grid(core::DepthView depth, const core::Intrinsics& k, Mesh& out, double cos_tolerance) {
  out.clean();
  const int W = depth.width, H = depth.height;
  std::vector<Mesh::VertexHandle> handle(static_cast<std::size_t>(W) * H);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const std::uint16_t d = depth.at(x, y);
      if (!d) continue;
      const double z = d * 1e-3;
      auto v = out.add_vertex({(x - k.cx) * z / k.fx, (y - k.cy) * z / k.fy, z});
      out.data(v).pixel = {static_cast<float>(x), static_cast<float>(y)};
      handle[static_cast<std::size_t>(y) * W + x] = v;
    }
  auto add = [&](Mesh::VertexHandle a, Mesh::VertexHandle b, Mesh::VertexHandle c) {
    if (!a.is_valid() || !b.is_valid() || !c.is_valid()) return;
    const Vec3 &pa = out.point(a), &pb = out.point(b), &pc = out.point(c);
    if (cos_tolerance > 0 &&
        (shadowed(pa, pb, cos_tolerance) || shadowed(pb, pc, cos_tolerance) || shadowed(pc, pa, cos_tolerance)))
      return;
    out.add_face(a, b, c);
  };
  for (int y = 0; y + 1 < H; ++y)
    for (int x = 0; x + 1 < W; ++x) {
      auto at = [&](int dx, int dy) { return handle[static_cast<std::size_t>(y + dy) * W + x + dx]; };
      // Image y points down, so (tl, bl, tr) turns toward the camera.
      const auto tl = at(0, 0), tr = at(1, 0), bl = at(0, 1), br = at(1, 1);
      if (tl.is_valid() && br.is_valid()) {
        add(tl, bl, br);
        add(tl, br, tr);
      } else {
        add(tl, bl, tr);
        add(tr, bl, br);
      }
    }
  out.update_normals();
}

}  // namespace

void mesh_full_grid(core::DepthView depth_mm, const core::Intrinsics& k, core::Mesh& out) {
  mesh_grid(depth_mm, k, out, 0.0);
}

void mesh_shadow_angle(core::DepthView depth_mm, const core::Intrinsics& k, core::Mesh& out,
                       double shadow_angle_deg) {
  mesh_grid(depth_mm, k, out, std::cos(shadow_angle_deg * std::numbers::pi / 180.0));
}

}  // namespace boothscan::test
