#include "core/bridge.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "core/curtain.h"
#include "core/hole_fill.h"
#include "tests/support/test_meshes.h"

namespace boothscan::core {
namespace {

using test_support::build_grid_mesh;
using test_support::check_manifold;

Limits bridge_limits() {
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

struct Pipeline {
  explicit Pipeline(const Limits& l) : limits(l), curtain(l), bridge(l) { reserve_mesh(mesh, l); }
  void run(const test_support::Scene& scene) {
    build_grid_mesh(scene, 1, mesh);
    auto c = curtain.run(mesh, scene.depth.view(), {});
    ASSERT_TRUE(c) << c.error().message;
    auto b = bridge.run(mesh, curtain.marks(), {});
    ASSERT_TRUE(b) << b.error().message;
    stats = *b;
  }
  Limits limits;
  Mesh mesh;
  CurtainRemover curtain;
  BridgeBuilder bridge;
  BridgeStats stats;
};

// Every step of the loop is a boundary halfedge, or a bridge edge between two
// vertices not yet joined; the last step returns to the first vertex, and
// `first` is the halfedge out of vertices[0].
void expect_closed_boundary_loop(const Mesh& mesh, const BoundaryLoop& loop) {
  ASSERT_GE(loop.vertices.size(), 3u);
  ASSERT_EQ(loop.bridge_after.size(), loop.vertices.size());
  for (std::size_t i = 0; i < loop.vertices.size(); ++i) {
    const auto a = loop.vertices[i], b = loop.vertices[(i + 1) % loop.vertices.size()];
    const auto h = mesh.find_halfedge(a, b);
    if (loop.bridge_after[i]) {
      EXPECT_FALSE(h.is_valid()) << "bridge edge " << i << " joins vertices that already share an edge";
      continue;
    }
    ASSERT_TRUE(h.is_valid()) << "no edge between loop vertices " << i << " and " << i + 1;
    EXPECT_TRUE(mesh.is_boundary(h)) << "loop step " << i << " is not a boundary halfedge";
  }
  EXPECT_EQ(mesh.from_vertex_handle(loop.first), loop.vertices[0]);
  double area2 = 0;
  for (std::size_t i = 0; i < loop.vertices.size(); ++i) {
    const auto p = mesh.data(loop.vertices[i]).pixel;
    const auto q = mesh.data(loop.vertices[(i + 1) % loop.vertices.size()]).pixel;
    area2 += double(p[0]) * q[1] - double(q[0]) * p[1];
  }
  EXPECT_LT(area2, 0.0) << "hole loops wind like the faces (negative image area)";
}

struct Box {
  float u0 = 1e9f, u1 = -1e9f, v0 = 1e9f, v1 = -1e9f;
};
Box pixel_box(const Mesh& mesh, const BoundaryLoop& loop) {
  Box b;
  for (auto vh : loop.vertices) {
    const auto p = mesh.data(vh).pixel;
    b.u0 = std::min(b.u0, p[0]), b.u1 = std::max(b.u1, p[0]);
    b.v0 = std::min(b.v0, p[1]), b.v1 = std::max(b.v1, p[1]);
  }
  return b;
}

TEST(Bridge, ReportsTheClosedHoleBehindABarInsideTheBody) {
  Pipeline p(bridge_limits());
  p.run(test_support::plane_with_bar());
  ASSERT_EQ(p.bridge.loops().size(), 1u) << "one hole behind the bar, never the outer silhouette";
  const auto& loop = p.bridge.loops()[0];
  expect_closed_boundary_loop(p.mesh, loop);
  EXPECT_EQ(loop.occluder, 1);
  EXPECT_FALSE(loop.bridged);
  EXPECT_EQ(p.stats.closed_loops, 1);
  // Behind the bar (columns 14..49, rows 20..27): the loop rings it within a
  // pixel and lies on the body, farther than the bar.
  const Box b = pixel_box(p.mesh, loop);
  EXPECT_GE(b.u0, 12.f);
  EXPECT_LE(b.u1, 51.f);
  EXPECT_GE(b.v0, 18.f);
  EXPECT_LE(b.v1, 29.f);
  for (auto vh : loop.vertices) {
    EXPECT_GT(p.mesh.point(vh)[2], 1.8) << "loop vertex on the bar, not behind it";
    EXPECT_EQ(p.mesh.data(vh).occluder, 0);
  }
  const auto m = check_manifold(p.mesh);
  EXPECT_EQ(m.complex_vertices, 0);
  EXPECT_EQ(m.flipped_faces, 0);
}

TEST(Bridge, GivesEachOfTwoBarsItsHoleAndOccluderId) {
  Pipeline p(bridge_limits());
  p.run(test_support::two_bars());
  ASSERT_EQ(p.bridge.loops().size(), 2u);
  int ids = 0;
  for (const auto& loop : p.bridge.loops()) {
    expect_closed_boundary_loop(p.mesh, loop);
    ids |= 1 << loop.occluder;
    // The occluder id of the loop is the id of the bar in front of it.
    const Box b = pixel_box(p.mesh, loop);
    const float uc = (b.u0 + b.u1) / 2, vc = (b.v0 + b.v1) / 2;
    int front = -1;
    for (auto vh : p.mesh.vertices()) {
      const auto q = p.mesh.data(vh).pixel;
      if (p.mesh.data(vh).occluder != 0 && std::abs(q[1] - vc) < 6 && std::abs(q[0] - uc) < 10)
        front = p.mesh.data(vh).occluder;
    }
    EXPECT_EQ(loop.occluder, front) << "loop centred at (" << uc << "," << vc << ")";
  }
  EXPECT_EQ(ids, (1 << 1) | (1 << 2)) << "occluder ids 1 and 2";
}

TEST(Bridge, ClosesTheOpenBoundaryOfABarFromTheImageBorder) {
  Pipeline p(bridge_limits());
  p.run(test_support::bar_to_border());
  ASSERT_EQ(p.bridge.loops().size(), 1u);
  const auto& loop = p.bridge.loops()[0];
  EXPECT_TRUE(loop.bridged);
  EXPECT_EQ(p.stats.bridged_loops, 1);
  EXPECT_EQ(p.stats.bridge_edges, 1) << "one bridge edge closes the body's boundary around the bar";
  EXPECT_EQ(loop.occluder, 1);
  expect_closed_boundary_loop(p.mesh, loop);
  for (auto vh : loop.vertices) {
    EXPECT_GT(p.mesh.point(vh)[2], 1.8) << "loop vertex on the bar";
    EXPECT_EQ(p.mesh.data(vh).occluder, 0);
  }
  // The loop spans the bar's footprint: above and below it.
  const Box b = pixel_box(p.mesh, loop);
  EXPECT_GT(b.v1 - b.v0, 6.f) << "the loop runs on both sides of the bar";
}

TEST(Bridge, ItsBridgedLoopFillsBehindTheBarWithAManifoldPatch) {
  Pipeline p(bridge_limits());
  const auto scene = test_support::bar_to_border();
  p.run(scene);
  ASSERT_EQ(p.bridge.loops().size(), 1u);
  const auto& loop = p.bridge.loops()[0];
  HoleFiller filler(p.limits);
  auto filled = filler.fill(p.mesh, loop.vertices, 1, scene.intrinsics, {}, loop.bridge_after);
  ASSERT_TRUE(filled) << filled.error().message;
  EXPECT_GT(filled->faces_added, 0);
  int behind_bar = 0;
  for (auto fh : p.mesh.faces()) {
    if (p.mesh.data(fh).hole != 1) continue;
    for (auto vh : p.mesh.fv_range(fh))
      EXPECT_GT(p.mesh.point(vh)[2], 1.8) << "a filled face reaches the bar: a curtain, not the body behind";
    const auto c = (p.mesh.data(*p.mesh.fv_begin(fh)).pixel);
    behind_bar += c[1] >= 20.f && c[1] <= 27.f;
  }
  EXPECT_GT(behind_bar, 0) << "no filled face lies behind the bar (rows 20..27)";
  const auto m = check_manifold(p.mesh);
  EXPECT_EQ(m.complex_vertices, 0);
  EXPECT_EQ(m.bad_edges, 0);
  EXPECT_EQ(m.flipped_faces, 0);
}

TEST(Bridge, ReportsALoopOverTheLengthLimitInsteadOfDroppingItSilently) {
  Limits limits = bridge_limits();
  limits.max_loop_vertices = 20;  // the hole behind the bar has ~80
  Pipeline p(limits);
  p.run(test_support::plane_with_bar());
  EXPECT_TRUE(p.bridge.loops().empty());
  EXPECT_EQ(p.stats.loops_too_long, 1);
  EXPECT_GT(p.stats.longest_loop, 20);
}

TEST(Bridge, FindsNoHoleWithoutOcclusion) {
  Pipeline p(bridge_limits());
  p.run(test_support::steep_ramp());
  EXPECT_TRUE(p.bridge.loops().empty());
  EXPECT_EQ(p.stats.bridge_edges, 0);
}

}  // namespace
}  // namespace boothscan::core
