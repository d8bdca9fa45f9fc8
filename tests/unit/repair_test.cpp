#include "core/repair.h"

#include <gtest/gtest.h>

#include <vector>

#include "core/bridge.h"
#include "core/curtain.h"
#include "tests/support/test_meshes.h"

namespace boothscan::core {
namespace {

using test_support::check_manifold;

Limits repair_limits() {
  Limits limits;
  limits.max_width = 64;
  limits.max_height = 48;
  limits.max_samples = 4000;
  limits.max_contour_points = 400;
  limits.max_triangles = 8000;
  limits.max_holes = 4;
  limits.max_loop_vertices = 400;
  return limits;
}

// A strip of an occluder (id 1) whose lower edge is a saw tooth: tips at
// image row 20 for even columns, valleys at row 5 for odd ones (pixels = 10x
// these units), as removal leaves it on an arm. Three valleys: 1, 3, 5.
struct SawTooth {
  Mesh mesh;
  std::vector<Mesh::VertexHandle> top, bottom;
  std::vector<std::uint8_t> no_silhouette;
};

SawTooth make_saw_tooth() {
  SawTooth s;
  reserve_mesh(s.mesh, repair_limits());
  auto add = [&](double x, double y) {
    auto vh = s.mesh.add_vertex(Mesh::Point(x * 0.03, y * 0.03, 1.6));
    s.mesh.data(vh).pixel = OpenMesh::Vec2f(float(x * 10), float(y * 10));
    s.mesh.data(vh).occluder = 1;
    return vh;
  };
  for (int i = 0; i <= 6; ++i) s.top.push_back(add(i, 0));
  for (int i = 0; i <= 6; ++i) s.bottom.push_back(add(i, i % 2 ? 0.5 : 2.0));
  for (int i = 0; i < 6; ++i) {
    EXPECT_TRUE(s.mesh.add_face(s.top[i], s.bottom[i], s.top[i + 1]).is_valid());
    EXPECT_TRUE(s.mesh.add_face(s.top[i + 1], s.bottom[i], s.bottom[i + 1]).is_valid());
  }
  s.no_silhouette.assign(s.mesh.n_edges(), 0);
  return s;
}

TEST(Repair, ClosesOnlyTheConcaveNotchesOfASawToothInOnePass) {
  SawTooth s = make_saw_tooth();
  CollapsedAreaRepair repair(repair_limits());
  const CurtainMarks marks{{}, s.no_silhouette};
  const int faces_before = static_cast<int>(s.mesh.n_faces());
  auto r = repair.run(s.mesh, marks, {});
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->notches_closed, 3) << "valleys at columns 1, 3, 5";
  EXPECT_EQ(static_cast<int>(s.mesh.n_faces()), faces_before + 3);
  // Each added face closes a valley: it holds a valley vertex and its two tips.
  for (int i : {1, 3, 5}) {
    const auto h = s.mesh.find_halfedge(s.bottom[i + 1], s.bottom[i - 1]);
    EXPECT_TRUE(h.is_valid()) << "valley " << i << " not closed";
    EXPECT_FALSE(s.mesh.is_boundary(s.bottom[i])) << "valley vertex " << i << " still on the boundary";
  }
  for (int i : {2, 4}) EXPECT_TRUE(s.mesh.is_boundary(s.bottom[i])) << "tip " << i << " must stay";
  const auto m = check_manifold(s.mesh);
  EXPECT_EQ(m.complex_vertices, 0);
  EXPECT_EQ(m.flipped_faces, 0);
}

TEST(Repair, LeavesTheSilhouetteAndTheOccludedSurfaceAlone) {
  SawTooth s = make_saw_tooth();
  // Same teeth, but on the original silhouette: not a collapsed area.
  std::vector<std::uint8_t> all_silhouette(s.mesh.n_edges(), 1);
  CollapsedAreaRepair repair(repair_limits());
  auto r = repair.run(s.mesh, CurtainMarks{{}, all_silhouette}, {});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->notches_closed, 0);
  // And on a surface that is no occluder (occluder 0).
  SawTooth t = make_saw_tooth();
  for (auto vh : t.mesh.vertices()) t.mesh.data(vh).occluder = 0;
  auto r2 = repair.run(t.mesh, CurtainMarks{{}, t.no_silhouette}, {});
  ASSERT_TRUE(r2);
  EXPECT_EQ(r2->notches_closed, 0);
}

TEST(Repair, KeepsTheMeshManifoldAfterTheWholeOcclusionChain) {
  const Limits limits = repair_limits();
  for (const auto& scene : {test_support::plane_with_bar(), test_support::two_bars(), test_support::bar_to_border()}) {
    Mesh mesh;
    reserve_mesh(mesh, limits);
    test_support::build_grid_mesh(scene, 1, mesh);
    CurtainRemover curtain(limits);
    BridgeBuilder bridge(limits);
    CollapsedAreaRepair repair(limits);
    ASSERT_TRUE(curtain.run(mesh, scene.depth.view(), {}));
    ASSERT_TRUE(bridge.run(mesh, curtain.marks(), {}));
    auto r = repair.run(mesh, curtain.marks(), {});
    ASSERT_TRUE(r);
    const auto m = check_manifold(mesh);
    EXPECT_EQ(m.complex_vertices, 0);
    EXPECT_EQ(m.flipped_faces, 0);
    EXPECT_EQ(m.bad_edges, 0);
    EXPECT_EQ(test_support::faces_joining_layers(mesh, 0.05), 0) << "repair must not rejoin the layers";
  }
}

}  // namespace
}  // namespace boothscan::core
