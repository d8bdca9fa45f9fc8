#include "core/lift.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace boothscan::core {
namespace {

Intrinsics camera() {
  Intrinsics k;
  k.fx = 500;
  k.fy = 520;
  k.cx = 50;
  k.cy = 40;
  k.width = 100;
  k.height = 80;
  return k;
}

Limits small_limits() {
  Limits l;
  l.max_samples = 100;
  l.max_contour_points = 20;
  l.max_triangles = 200;
  l.max_holes = 1;
  l.max_loop_vertices = 20;
  return l;
}

// A 3x3 grid of pixels, two triangles per cell, the second of each cell given
// clockwise and the first counter-clockwise in the image.
void grid(float depth_mm, std::vector<LiftPoint>& points, std::vector<LiftTriangle>& triangles) {
  points.clear();
  triangles.clear();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) points.push_back({40.f + 10.f * c, 30.f + 10.f * r, depth_mm, VertexKind::Sample});
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 2; ++c) {
      const int a = r * 3 + c, b = a + 1, d = a + 3, e = a + 4;
      triangles.push_back({a, b, e});
      triangles.push_back({a, d, e});
    }
}

TEST(Lift, FrontalPlaneBecomesMetresWithNormalsTowardTheCamera) {
  const Limits limits = small_limits();
  Mesh mesh;
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  std::vector<LiftPoint> points;
  std::vector<LiftTriangle> triangles;
  grid(2000.f, points, triangles);
  points[4].kind = VertexKind::Silhouette;
  points[5].u = 60.5f;  // sub-pixel
  const auto k = camera();
  auto stats = lifter.run(points, triangles, k, mesh);
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->vertices, 9);
  EXPECT_EQ(stats->faces, 8);
  ASSERT_EQ(mesh.n_faces(), 8u);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const auto vh = lifter.vertex_of_point()[i];
    ASSERT_TRUE(vh.is_valid());
    const auto& p = mesh.point(vh);
    EXPECT_NEAR(p[0], (points[i].u - k.cx) * 2.0 / k.fx, 1e-9) << "X of point " << i;
    EXPECT_NEAR(p[1], (points[i].v - k.cy) * 2.0 / k.fy, 1e-9) << "Y of point " << i;
    EXPECT_DOUBLE_EQ(p[2], 2.0) << "Z of point " << i << " in metres";
    EXPECT_EQ(mesh.data(vh).pixel, OpenMesh::Vec2f(points[i].u, points[i].v));
    EXPECT_EQ(mesh.data(vh).kind, points[i].kind);
  }
  for (auto fh : mesh.faces()) {
    const auto n = mesh.calc_face_normal(fh);
    EXPECT_LT(n[2], -0.99) << "face " << fh.idx() << " normal z, expected toward the camera";
  }
}

TEST(Lift, TiltedPlaneKeepsEveryVertexOnThePlane) {
  const Limits limits = small_limits();
  Mesh mesh;
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  std::vector<LiftPoint> points;
  std::vector<LiftTriangle> triangles;
  grid(0.f, points, triangles);
  const auto k = camera();
  // Plane 0.3 X + 0.1 Y + Z = 1.5 m; the depth along pixel (u, v)'s ray.
  for (auto& p : points) {
    const double x = (p.u - k.cx) / k.fx, y = (p.v - k.cy) / k.fy;
    p.depth_mm = static_cast<float>(1500.0 / (0.3 * x + 0.1 * y + 1.0));
  }
  ASSERT_TRUE(lifter.run(points, triangles, k, mesh));
  for (auto vh : mesh.vertices()) {
    const auto& p = mesh.point(vh);
    EXPECT_NEAR(0.3 * p[0] + 0.1 * p[1] + p[2], 1.5, 1e-6) << "vertex " << vh.idx() << " off the plane";
  }
  for (auto fh : mesh.faces()) EXPECT_LT(mesh.calc_face_normal(fh)[2], 0) << "face " << fh.idx();
}

TEST(Lift, SkipsTrianglesTouchingAPointWithoutDepth) {
  const Limits limits = small_limits();
  Mesh mesh;
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  std::vector<LiftPoint> points;
  std::vector<LiftTriangle> triangles;
  grid(1000.f, points, triangles);
  points[4].depth_mm = 0.f;  // the centre point
  auto stats = lifter.run(points, triangles, camera(), mesh);
  ASSERT_TRUE(stats);
  int touching = 0;
  for (const auto& t : triangles) touching += (t[0] == 4 || t[1] == 4 || t[2] == 4) ? 1 : 0;
  EXPECT_EQ(stats->skipped_no_depth, touching);
  EXPECT_EQ(stats->faces, 8 - touching);
  EXPECT_EQ(mesh.n_vertices(), 8u);
  EXPECT_FALSE(lifter.vertex_of_point()[4].is_valid());
}

TEST(Lift, SecondRunStartsFromAnEmptyMesh) {
  const Limits limits = small_limits();
  Mesh mesh;
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  std::vector<LiftPoint> points;
  std::vector<LiftTriangle> triangles;
  grid(1000.f, points, triangles);
  ASSERT_TRUE(lifter.run(points, triangles, camera(), mesh));
  ASSERT_TRUE(lifter.run(points, triangles, camera(), mesh));
  EXPECT_EQ(mesh.n_vertices(), 9u);
  EXPECT_EQ(mesh.n_faces(), 8u);
}

TEST(Lift, RejectsBadIndicesAndInputsOverTheLimits) {
  const Limits limits = small_limits();
  Mesh mesh;
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  std::vector<LiftPoint> points;
  std::vector<LiftTriangle> triangles;
  grid(1000.f, points, triangles);
  triangles.push_back({0, 1, 9});
  auto bad = lifter.run(points, triangles, camera(), mesh);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, Errc::InvalidInput);

  std::vector<LiftPoint> many(121);
  auto over = lifter.run(many, {}, camera(), mesh);
  ASSERT_FALSE(over);
  EXPECT_EQ(over.error().code, Errc::LimitExceeded);
  EXPECT_NE(over.error().message.find("core.limits.max_samples"), std::string::npos) << over.error().message;

  std::vector<LiftTriangle> faces(201, LiftTriangle{0, 1, 2});
  auto too_many = lifter.run(points, faces, camera(), mesh);
  ASSERT_FALSE(too_many);
  EXPECT_NE(too_many.error().message.find("core.limits.max_triangles"), std::string::npos);

  auto no_camera = lifter.run(points, {}, Intrinsics{}, mesh);
  ASSERT_FALSE(no_camera);
  EXPECT_EQ(no_camera.error().code, Errc::InvalidInput);
}

}  // namespace
}  // namespace boothscan::core
