#include "tests/support/test_meshes.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace boothscan::test_support {

using core::Mesh;

Scene make_scene(int w, int h, double focal_px, const std::function<std::uint16_t(int, int)>& depth_mm) {
  Scene scene;
  scene.depth.allocate(w, h);
  scene.intrinsics = core::Intrinsics{focal_px, focal_px, (w - 1) / 2.0, (h - 1) / 2.0, w, h};
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) scene.depth.at(u, v) = depth_mm(u, v);
  return scene;
}

void build_grid_mesh(const Scene& scene, int step_px, Mesh& mesh) {
  mesh.clean_keep_reservation();
  const int w = scene.depth.width(), h = scene.depth.height();
  const auto& k = scene.intrinsics;
  std::vector<Mesh::VertexHandle> at(static_cast<std::size_t>(w) * h);
  auto index = [w](int u, int v) { return static_cast<std::size_t>(v) * w + u; };
  for (int v = 0; v < h; v += step_px)
    for (int u = 0; u < w; u += step_px) {
      const std::uint16_t d = scene.depth.at(u, v);
      if (d == 0) continue;
      const double z = d / 1000.0;
      auto vh = mesh.add_vertex(Mesh::Point((u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z));
      mesh.data(vh).pixel = OpenMesh::Vec2f(static_cast<float>(u), static_cast<float>(v));
      at[index(u, v)] = vh;
    }
  // Corner order per cell: a=(u,v) b=(u+s,v) c=(u,v+s) d=(u+s,v+s). With y
  // down and z away, (a,c,b) and (b,c,d) have normals toward the camera; the
  // four three-corner triangles below keep that winding.
  for (int v = 0; v + step_px < h; v += step_px)
    for (int u = 0; u + step_px < w; u += step_px) {
      auto a = at[index(u, v)], b = at[index(u + step_px, v)];
      auto c = at[index(u, v + step_px)], d = at[index(u + step_px, v + step_px)];
      const int n = a.is_valid() + b.is_valid() + c.is_valid() + d.is_valid();
      if (n == 4) {
        mesh.add_face(a, c, b);
        mesh.add_face(b, c, d);
      } else if (n == 3) {
        if (!a.is_valid()) mesh.add_face(b, c, d);
        else if (!d.is_valid()) mesh.add_face(a, c, b);
        else if (!b.is_valid()) mesh.add_face(a, c, d);
        else mesh.add_face(a, d, b);
      }
    }
  for (auto vh : mesh.vertices()) {
    if (mesh.is_isolated(vh)) continue;
    mesh.data(vh).kind = mesh.is_boundary(vh) ? core::VertexKind::Silhouette : core::VertexKind::Sample;
  }
}

namespace {

std::uint16_t rounded_body_mm(int u, int v, int u0, int u1) {
  if (u < u0 || u > u1 || v < kBodyV0 || v > kBodyV1) return 0;
  const double uc = (u0 + u1) / 2.0, half = (u1 - u0) / 2.0 + 0.5;
  const double t = (u - uc) / half;
  return static_cast<std::uint16_t>(std::lround(2000.0 - 150.0 * std::sqrt(std::max(0.0, 1.0 - t * t))));
}

}  // namespace

Scene body_with_bars(std::initializer_list<Bar> bars, int body_u0, int body_u1) {
  std::vector<Bar> list(bars);
  return make_scene(kSceneWidth, kSceneHeight, 60.0, [&](int u, int v) -> std::uint16_t {
    for (const Bar& b : list)
      if (u >= b.u0 && u <= b.u1 && v >= b.v0 && v <= b.v1) return kBarDepthMm;
    return rounded_body_mm(u, v, body_u0, body_u1);
  });
}

Scene plane_with_bar() { return body_with_bars({Bar{14, 49, 20, 27}}); }
Scene two_bars() { return body_with_bars({Bar{12, 26, 13, 20}, Bar{36, 50, 27, 34}}); }
Scene bar_to_border() { return body_with_bars({Bar{0, 30, 20, 27}}, 0, kSceneWidth - 1); }

Scene steep_ramp() {
  return make_scene(kSceneWidth, kSceneHeight, 60.0, [](int u, int v) -> std::uint16_t {
    if (u < 8 || u > 55 || v < kBodyV0 || v > kBodyV1) return 0;
    // Slope grows from 40 to 100 mm per pixel over columns 20..36; the
    // integral of the slope gives the depth, so the profile has no step.
    double z = 1800.0;
    for (int x = 20; x < std::min(u, 37); ++x) z += 40.0 + 60.0 * (x - 20) / 16.0;
    return static_cast<std::uint16_t>(std::lround(z));
  });
}

int faces_joining_layers(const Mesh& mesh, double gap_m) {
  int n = 0;
  for (auto fh : mesh.faces()) {
    double lo = 1e9, hi = -1e9;
    for (auto vh : mesh.fv_range(fh)) {
      lo = std::min(lo, mesh.point(vh)[2]);
      hi = std::max(hi, mesh.point(vh)[2]);
    }
    n += hi - lo > gap_m;
  }
  return n;
}

ManifoldReport check_manifold(const Mesh& mesh) {
  ManifoldReport r;
  for (auto eh : mesh.edges()) {
    const int faces = mesh.face_handle(mesh.halfedge_handle(eh, 0)).is_valid() +
                      mesh.face_handle(mesh.halfedge_handle(eh, 1)).is_valid();
    r.bad_edges += faces == 0;
  }
  for (auto vh : mesh.vertices()) r.complex_vertices += !mesh.is_manifold(vh);
  for (auto fh : mesh.faces()) {
    OpenMesh::Vec2f p[3];
    int i = 0;
    for (auto vh : mesh.fv_range(fh)) p[i++] = mesh.data(vh).pixel;
    const float area = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]);
    r.flipped_faces += area > 0.f;
  }
  return r;
}

}  // namespace boothscan::test_support
