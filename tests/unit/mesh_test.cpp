#include "core/mesh.h"

#include <gtest/gtest.h>

namespace boothscan::core {
namespace {

TEST(Mesh, CleanKeepReservationKeepsVertexStorage) {
  Mesh mesh;
  Limits limits;
  limits.max_samples = 100;
  limits.max_contour_points = 20;
  limits.max_triangles = 300;
  limits.max_holes = 1;
  limits.max_loop_vertices = 10;
  reserve_mesh(mesh, limits);
  for (int round = 0; round < 2; ++round) {
    mesh.clean_keep_reservation();
    auto a = mesh.add_vertex({0, 0, 1});
    auto b = mesh.add_vertex({1, 0, 1});
    auto c = mesh.add_vertex({0, 1, 1});
    mesh.data(a).kind = VertexKind::Silhouette;
    auto f = mesh.add_face(a, b, c);
    ASSERT_TRUE(f.is_valid());
    mesh.data(f).hole = 2;
    EXPECT_EQ(mesh.n_faces(), 1u);
    EXPECT_EQ(mesh.data(a).kind, VertexKind::Silhouette);
  }
}

}  // namespace
}  // namespace boothscan::core
