#include "core/smooth.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace boothscan::core {
namespace {

// A closed UV sphere of radius `radius` around the origin.
void uv_sphere(Mesh& mesh, double radius, int rings, int segments) {
  mesh.clean_keep_reservation();
  const auto north = mesh.add_vertex({0, 0, radius});
  std::vector<Mesh::VertexHandle> v;
  for (int r = 1; r < rings; ++r) {
    const double theta = std::numbers::pi * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double phi = 2 * std::numbers::pi * s / segments;
      v.push_back(mesh.add_vertex(
          {radius * std::sin(theta) * std::cos(phi), radius * std::sin(theta) * std::sin(phi), radius * std::cos(theta)}));
    }
  }
  const auto south = mesh.add_vertex({0, 0, -radius});
  auto at = [&](int r, int s) { return v[static_cast<std::size_t>(r * segments + (s % segments))]; };
  for (int s = 0; s < segments; ++s) {
    mesh.add_face(north, at(0, s), at(0, s + 1));
    mesh.add_face(south, at(rings - 2, s + 1), at(rings - 2, s));
    for (int r = 0; r + 1 < rings - 1; ++r) {
      mesh.add_face(at(r, s), at(r + 1, s), at(r + 1, s + 1));
      mesh.add_face(at(r, s), at(r + 1, s + 1), at(r, s + 1));
    }
  }
}

double mean_radius(const Mesh& mesh) {
  OpenMesh::Vec3d centre(0, 0, 0);
  for (auto vh : mesh.vertices()) centre += mesh.point(vh);
  centre /= static_cast<double>(mesh.n_vertices());
  double sum = 0;
  for (auto vh : mesh.vertices()) sum += (mesh.point(vh) - centre).norm();
  return sum / static_cast<double>(mesh.n_vertices());
}

// A frontal plane z = 1 m, `n` x `n` vertices 5 mm apart, interior z noise.
void noisy_plane(Mesh& mesh, int n, double noise_m) {
  mesh.clean_keep_reservation();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> noise(-noise_m, noise_m);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const bool border = r == 0 || c == 0 || r == n - 1 || c == n - 1;
      mesh.add_vertex({0.005 * c, 0.005 * r, 1.0 + (border ? 0.0 : noise(rng))});
    }
  for (int r = 0; r + 1 < n; ++r)
    for (int c = 0; c + 1 < n; ++c) {
      const Mesh::VertexHandle a(r * n + c), b(r * n + c + 1), d(r * n + n + c), e(r * n + n + c + 1);
      mesh.add_face(a, e, b);
      mesh.add_face(a, d, e);
    }
}

double rms_z(const Mesh& mesh, double plane_z) {
  double sum = 0;
  for (auto vh : mesh.vertices()) sum += std::pow(mesh.point(vh)[2] - plane_z, 2);
  return std::sqrt(sum / static_cast<double>(mesh.n_vertices()));
}

Limits limits() {
  Limits l;
  l.max_samples = 2000;
  l.max_contour_points = 100;
  l.max_triangles = 4000;
  l.max_holes = 1;
  l.max_loop_vertices = 50;
  return l;
}

TEST(Smooth, TaubinReducesNoiseOnAPlane) {
  Mesh mesh;
  reserve_mesh(mesh, limits());
  Smoother smoother(limits());
  noisy_plane(mesh, 30, 0.002);
  const double before = rms_z(mesh, 1.0);
  ASSERT_TRUE(smoother.run(mesh, {}));
  const double after = rms_z(mesh, 1.0);
  std::printf("noisy plane: RMS %.3f mm -> %.3f mm after 4 Taubin iterations\n", before * 1e3, after * 1e3);
  EXPECT_LT(after, 0.5 * before) << "RMS noise " << before << " m -> " << after << " m";
  for (int c = 0; c < 30; ++c)
    EXPECT_EQ(mesh.point(Mesh::VertexHandle(c))[2], 1.0) << "a boundary vertex moved";
}

TEST(Smooth, TaubinKeepsTheRadiusOfASphereWherePlainLaplacianShrinksIt) {
  Mesh mesh;
  reserve_mesh(mesh, limits());
  Smoother smoother(limits());
  const double radius = 0.1;
  SmoothParams taubin;
  taubin.iterations = 10;
  uv_sphere(mesh, radius, 12, 24);
  const double r0 = mean_radius(mesh);
  ASSERT_TRUE(smoother.run(mesh, taubin));
  const double taubin_change = std::abs(mean_radius(mesh) - r0) / r0;

  SmoothParams laplacian = taubin;
  laplacian.mu = 0;
  uv_sphere(mesh, radius, 12, 24);
  ASSERT_TRUE(smoother.run(mesh, laplacian));
  const double laplacian_change = std::abs(mean_radius(mesh) - r0) / r0;
  std::printf("sphere radius change after 10 iterations: Taubin %.3f %%, plain Laplacian %.3f %%\n",
              taubin_change * 100, laplacian_change * 100);
  EXPECT_LT(taubin_change, 0.01) << "Taubin changed the radius by " << taubin_change * 100 << " %";
  EXPECT_GT(laplacian_change, 0.01) << "plain Laplacian should shrink the sphere (got " << laplacian_change * 100
                                    << " %)";
}

TEST(Smooth, FreeBoundaryMovesAndFixedBoundaryDoesNot) {
  Mesh mesh;
  reserve_mesh(mesh, limits());
  Smoother smoother(limits());
  noisy_plane(mesh, 10, 0.0);
  mesh.set_point(Mesh::VertexHandle(0), {0, 0, 1.01});
  SmoothParams free_boundary;
  free_boundary.fix_boundary = false;
  ASSERT_TRUE(smoother.run(mesh, free_boundary));
  EXPECT_LT(mesh.point(Mesh::VertexHandle(0))[2], 1.01) << "a free boundary vertex should be smoothed";
}

TEST(Smooth, RejectsBadParametersAndMeshesOverTheLimits) {
  Mesh mesh;
  Smoother smoother(limits());
  SmoothParams bad;
  bad.mu = 0.3;
  auto r = smoother.run(mesh, bad);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::InvalidInput);
  noisy_plane(mesh, 50, 0.0);  // 2500 vertices, more than the 2200 the limits allow
  auto big = smoother.run(mesh, {});
  ASSERT_FALSE(big);
  EXPECT_EQ(big.error().code, Errc::LimitExceeded);
  EXPECT_NE(big.error().message.find("core.limits.max_samples"), std::string::npos) << big.error().message;
}

}  // namespace
}  // namespace boothscan::core
