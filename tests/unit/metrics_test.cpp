#include "core/metrics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace boothscan::core {
namespace {

using Vec3 = OpenMesh::Vec3d;

TEST(PointTriangleDistance, CoversFaceEdgeAndVertexRegions) {
  const Vec3 a{0, 0, 0}, b{1, 0, 0}, c{0, 1, 0};
  EXPECT_NEAR(point_triangle_distance({0.2, 0.2, 0.5}, a, b, c), 0.5, 1e-12);      // over the face
  EXPECT_NEAR(point_triangle_distance({0.5, -1, 0}, a, b, c), 1.0, 1e-12);         // beside edge ab
  EXPECT_NEAR(point_triangle_distance({-3, -4, 0}, a, b, c), 5.0, 1e-12);          // beyond vertex a
  EXPECT_NEAR(point_triangle_distance({1, 1, 0}, a, b, c), std::sqrt(0.5), 1e-12);  // beyond edge bc
}

// A 40x30 scene: the body at 2.0 m everywhere, an occluder square at 1.8 m.
struct Scene {
  static constexpr int W = 40, H = 30;
  Intrinsics k{50, 50, 19.5, 14.5, W, H};
  DepthImage visible{W, H}, hidden{W, H};
  GreyImage labels{W, H}, hidden_labels{W, H};
  Scene() {
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const bool occ = x >= 10 && x < 20 && y >= 10 && y < 20;
        visible.at(x, y) = occ ? 1800 : 2000;
        labels.at(x, y) = occ ? 5 : 1;
        hidden.at(x, y) = 2000;
        hidden_labels.at(x, y) = 1;
      }
  }
  GroundTruth truth() const {
    return {k, visible.view(), labels.view(), hidden.view(), hidden_labels.view(), 1ull << 5};
  }
  Vec3 lift(double u, double v, double z) const { return {(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z}; }
};

TEST(EvaluateMesh, FaceJoiningOccluderAndBodyCountsAsCurtainResidue) {
  Scene scene;
  Mesh mesh;
  // A body face far from the occluder, and a curtain face from the occluder
  // (two vertices on it) to the body behind (one vertex).
  auto b0 = mesh.add_vertex(scene.lift(30, 5, 2.0));
  auto b1 = mesh.add_vertex(scene.lift(30, 25, 2.0));
  auto b2 = mesh.add_vertex(scene.lift(35, 15, 2.0));
  mesh.add_face(b0, b1, b2);
  auto o0 = mesh.add_vertex(scene.lift(12, 12, 1.8));
  auto o1 = mesh.add_vertex(scene.lift(12, 17, 1.8));
  auto bb = mesh.add_vertex(scene.lift(25, 15, 2.0));
  mesh.add_face(o0, o1, bb);
  auto report = evaluate_mesh(mesh, scene.truth());
  ASSERT_TRUE(report) << report.error().message;
  EXPECT_GT(report->curtain_residue, 0.1);
  EXPECT_LT(report->curtain_residue, 1.0);
  EXPECT_EQ(report->validity.back_facing_faces, 0) << "faces were wound toward the camera";
  EXPECT_LT(report->visible_rms_mm, 1.0) << "every vertex lies on the true surface";
  EXPECT_EQ(report->hidden_pixels, 100);
  EXPECT_LT(report->hidden_completeness, 0.5) << "no mesh behind the occluder";
}

TEST(EvaluateMesh, FaceSpanningTheLayersOnARealSurfaceIsNotACurtain) {
  // An elbow: right of the occluder square the surface ramps from the
  // occluder's depth (1.8 m at x = 19) to the body's (2.0 m at x = 25), as a
  // forearm joins its upper arm. A face along that ramp has a vertex on the
  // occluder and two on the body, 20 cm apart, yet lies on the surface.
  Scene scene;
  auto ramp_z = [](double x) { return 1.8 + 0.2 * std::clamp((x - 19) / 6, 0.0, 1.0); };
  for (int y = 0; y < Scene::H; ++y)
    for (int x = 20; x < 25; ++x) scene.visible.at(x, y) = static_cast<std::uint16_t>(std::lround(ramp_z(x) * 1000));
  Mesh mesh;
  auto o = mesh.add_vertex(scene.lift(19, 15, ramp_z(19)));
  auto r0 = mesh.add_vertex(scene.lift(25, 18, ramp_z(25)));
  auto r1 = mesh.add_vertex(scene.lift(25, 12, ramp_z(25)));
  mesh.add_face(o, r0, r1);
  auto report = evaluate_mesh(mesh, scene.truth());
  ASSERT_TRUE(report) << report.error().message;
  EXPECT_EQ(report->curtain_residue, 0.0) << "the face lies on the ramp";
  EXPECT_NEAR(report->layer_faces_on_surface, 1.0, 1e-12) << "... and is counted apart";

  // The same three layers joined across a step (the ramp replaced by the
  // body's depth): a curtain.
  for (int y = 0; y < Scene::H; ++y)
    for (int x = 20; x < 25; ++x) scene.visible.at(x, y) = 2000;
  report = evaluate_mesh(mesh, scene.truth());
  ASSERT_TRUE(report) << report.error().message;
  EXPECT_NEAR(report->curtain_residue, 1.0, 1e-12);
  EXPECT_EQ(report->layer_faces_on_surface, 0.0);
}

TEST(EvaluateMesh, FilledPatchBehindOccluderIsCompleteAndAccurate) {
  Scene scene;
  Mesh mesh;
  // A filled patch on the hidden plane, covering the occluded square.
  auto a = mesh.add_vertex(scene.lift(8, 8, 2.0));
  auto b = mesh.add_vertex(scene.lift(22, 8, 2.0));
  auto c = mesh.add_vertex(scene.lift(22, 22, 2.0));
  auto d = mesh.add_vertex(scene.lift(8, 22, 2.0));
  for (auto v : {a, b, c, d}) mesh.data(v).kind = VertexKind::Filled;
  for (auto f : {mesh.add_face(a, c, b), mesh.add_face(a, d, c)}) mesh.data(f).hole = 1;
  auto report = evaluate_mesh(mesh, scene.truth());
  ASSERT_TRUE(report) << report.error().message;
  EXPECT_DOUBLE_EQ(report->hidden_completeness, 1.0);
  EXPECT_LT(report->hidden_rms_mm, 0.5);
  EXPECT_EQ(report->filled_vertices, 4);
  EXPECT_EQ(report->validity.filled_faces_crossing_occluder, 0);
  EXPECT_TRUE(report->validity.valid());
  EXPECT_EQ(report->validity.back_facing_faces, 0);
}

TEST(EvaluateMesh, FilledFaceInFrontOfOccluderIsInvalid) {
  Scene scene;
  Mesh mesh;
  auto a = mesh.add_vertex(scene.lift(11, 11, 1.6));
  auto b = mesh.add_vertex(scene.lift(18, 11, 1.6));
  auto c = mesh.add_vertex(scene.lift(18, 18, 1.6));
  mesh.data(mesh.add_face(a, c, b)).hole = 1;
  auto report = evaluate_mesh(mesh, scene.truth());
  ASSERT_TRUE(report);
  EXPECT_EQ(report->validity.filled_faces_crossing_occluder, 1);
  EXPECT_FALSE(report->validity.valid());
}

TEST(EvaluateMesh, TruthOfWrongSizeIsAnError) {
  Scene scene;
  GroundTruth truth = scene.truth();
  truth.intrinsics.width = 41;
  auto report = evaluate_mesh(Mesh{}, truth);
  ASSERT_FALSE(report);
  EXPECT_NE(report.error().message.find("41x30"), std::string::npos) << report.error().message;
}

}  // namespace
}  // namespace boothscan::core
