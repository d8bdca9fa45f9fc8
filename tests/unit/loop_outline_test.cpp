#include "core/loop_outline.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <vector>

#include "core/hole_fill.h"
#include "core/lift.h"

namespace boothscan::core {
namespace {

// A flat body 2 m from a camera, sampled on a grid of `kCells`+1 squared
// points 2 px apart (two triangles per cell); grid points (row, column) for
// which `empty` holds get no depth. Column 0 is the body's left outline.
constexpr int kCells = 40;
constexpr float kStepPx = 2.f;

Intrinsics camera() {
  Intrinsics k;
  k.fx = k.fy = 300;
  k.cx = k.cy = 100;
  k.width = k.height = 200;
  return k;
}

float u_of(int column) { return static_cast<float>(camera().cx) + (column - kCells / 2) * kStepPx; }
float v_of(int row) { return static_cast<float>(camera().cy) + (row - kCells / 2) * kStepPx; }

Limits test_limits() {
  Limits l;
  l.max_loop_vertices = 400;
  return l;
}

void build(Mesh& mesh, const std::function<bool(int, int)>& empty) {
  const Limits limits = test_limits();
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  std::vector<LiftPoint> points;
  std::vector<LiftTriangle> triangles;
  const int n = kCells + 1;
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c)
      points.push_back({u_of(c), v_of(r), empty(r, c) ? 0.f : 2000.f, VertexKind::Silhouette});
  for (int r = 0; r < kCells; ++r)
    for (int c = 0; c < kCells; ++c) {
      const int a = r * n + c;
      triangles.push_back({a, a + 1, a + n + 1});
      triangles.push_back({a, a + n + 1, a + n});
    }
  auto lifted = lifter.run(points, triangles, camera(), mesh);
  ASSERT_TRUE(lifted) << lifted.error().message;
}

Mesh::VertexHandle vertex_at(const Mesh& mesh, int row, int column) {
  for (auto v : mesh.vertices())
    if (mesh.data(v).pixel == OpenMesh::Vec2f(u_of(column), v_of(row))) return v;
  ADD_FAILURE() << "no vertex at row " << row << ", column " << column;
  return Mesh::VertexHandle();
}

// The boundary from `from` to `to` (both included), along next_halfedge().
std::vector<Mesh::VertexHandle> boundary_path(const Mesh& mesh, Mesh::VertexHandle from, Mesh::VertexHandle to) {
  Mesh::HalfedgeHandle h;
  for (auto g : mesh.voh_range(from))
    if (mesh.is_boundary(g)) h = g;
  std::vector<Mesh::VertexHandle> path{from};
  for (int guard = 0; h.is_valid() && path.back() != to && guard < 10000; ++guard, h = mesh.next_halfedge_handle(h))
    path.push_back(mesh.to_vertex_handle(h));
  return path;
}

// The hole an occluder across the outline leaves, as the bridge stage hands
// it over: the boundary behind the occluder from one outline vertex to the
// other, closed by a bridge edge back. Which way the boundary runs is read:
// the chain is the shorter way round.
struct NotchLoop {
  std::vector<Mesh::VertexHandle> vertices;
  std::vector<std::uint8_t> bridge_after;
  BoundaryLoop view() const {
    BoundaryLoop l;
    l.vertices = vertices;
    l.bridge_after = bridge_after;
    l.bridged = true;
    return l;
  }
};

NotchLoop notch_loop(const Mesh& mesh, Mesh::VertexHandle top, Mesh::VertexHandle bottom) {
  auto down = boundary_path(mesh, top, bottom), up = boundary_path(mesh, bottom, top);
  NotchLoop l;
  l.vertices = down.size() < up.size() ? down : up;
  l.bridge_after.assign(l.vertices.size(), 0);
  l.bridge_after.back() = 1;
  return l;
}

// Rows 18-24, columns 0-12: the arm's footprint, gone with the curtain.
bool arm(int r, int c) { return r >= 18 && r <= 24 && c <= 12; }

TEST(LoopOutline, ABridgeWhoseEndsTheSensorLostFollowsTheOutlineBeyondThem) {
  // Beside the arm (rows 17 and 25) the outline has lost columns 0-2, as a
  // sensor loses the pixels next to an occluder's edge; farther on it is at
  // column 0 again.
  Mesh mesh;
  build(mesh, [](int r, int c) { return arm(r, c) || ((r == 17 || r == 25) && c < 3); });
  const auto top = vertex_at(mesh, 17, 3), bottom = vertex_at(mesh, 25, 3);
  NotchLoop straight = notch_loop(mesh, top, bottom);
  const std::size_t n = straight.vertices.size();
  const std::size_t vertices_before = mesh.n_vertices();

  LoopOutliner outliner(test_limits());
  LoopOutlineStats stats;
  const BoundaryLoop bent = outliner.bend(mesh, straight.view(), camera(), LoopOutlineParams{}, stats);
  EXPECT_EQ(stats.bridges_bent, 1);
  ASSERT_GT(stats.vertices_added, 0);
  EXPECT_EQ(bent.vertices.size(), n + static_cast<std::size_t>(stats.vertices_added));
  EXPECT_EQ(mesh.n_vertices(), vertices_before + static_cast<std::size_t>(stats.vertices_added));
  for (std::size_t i = 0; i < bent.vertices.size(); ++i) {
    const auto v = bent.vertices[i];
    if (static_cast<std::size_t>(v.idx()) < vertices_before) continue;
    // Out from the straight edge at column 3, never past the outline seen.
    const auto p = mesh.data(v).pixel;
    EXPECT_LT(p[0], u_of(3) - 1.f) << "new loop vertex " << i;
    EXPECT_GE(p[0], u_of(0) - 1e-3f) << "new loop vertex " << i;
    EXPECT_GT(p[1], v_of(17));
    EXPECT_LT(p[1], v_of(25));
    EXPECT_EQ(mesh.data(v).kind, VertexKind::Filled);
    EXPECT_NEAR(mesh.point(v)[2], 2.0, 1e-6);
    EXPECT_EQ(bent.bridge_after[i], 1) << "the fill joins a new vertex with bridge edges";
  }

  // The bent loop fills, and the patch reaches out to the flank.
  HoleFiller filler(test_limits());
  auto filled = filler.fill(mesh, bent.vertices, 1, camera(), HoleFillParams{}, bent.bridge_after);
  ASSERT_TRUE(filled) << filled.error().message;
  float leftmost_filled = 1e9f;
  for (auto f : mesh.faces()) {
    if (mesh.data(f).hole != 1) continue;
    ASSERT_LT(mesh.calc_face_normal(f)[2], 0) << "a filled face turned away from the camera";
    for (auto v : mesh.fv_range(f)) leftmost_filled = std::min(leftmost_filled, mesh.data(v).pixel[0]);
  }
  for (auto v : mesh.vertices()) ASSERT_TRUE(mesh.is_manifold(v));
  EXPECT_LE(leftmost_filled, u_of(1));
}

// The median reads an outline nearer than the sensor did; the ends' depths
// are also read from the unfiltered depth around each vertex, the deepest
// within max_depth_step_mm of the vertex (a pixel farther off is another
// surface and is passed over).
TEST(LoopOutline, NewVerticesTakeTheDeepestUnfilteredDepthAtTheEnds) {
  const auto depth_of_new_vertices = [](int raw_mm, int raw_radius_px) {
    Mesh mesh;
    build(mesh, [](int r, int c) { return arm(r, c) || ((r == 17 || r == 25) && c < 3); });
    NotchLoop loop = notch_loop(mesh, vertex_at(mesh, 17, 3), vertex_at(mesh, 25, 3));
    const Intrinsics k = camera();
    DepthImage raw(k.width, k.height);
    for (int y = 0; y < k.height; ++y)
      for (int x = 0; x < k.width; ++x) raw.at(x, y) = static_cast<std::uint16_t>(raw_mm);
    const std::size_t vertices_before = mesh.n_vertices();
    LoopOutliner outliner(test_limits());
    LoopOutlineStats stats;
    LoopOutlineParams params;
    params.raw_radius_px = raw_radius_px;
    outliner.bend(mesh, loop.view(), k, params, stats, raw.view());
    EXPECT_GT(stats.vertices_added, 0);
    double lo = 1e9, hi = 0;
    for (std::size_t i = vertices_before; i < mesh.n_vertices(); ++i) {
      const double z = mesh.point(Mesh::VertexHandle(static_cast<int>(i)))[2];
      lo = std::min(lo, z);
      hi = std::max(hi, z);
    }
    EXPECT_NEAR(hi - lo, 0.0, 1e-9) << "both ends read the same depth";
    return lo;
  };
  EXPECT_NEAR(depth_of_new_vertices(2030, 1), 2.030, 1e-9);
  EXPECT_NEAR(depth_of_new_vertices(2030, -1), 2.000, 1e-9) << "raw depth not read";
  EXPECT_NEAR(depth_of_new_vertices(1990, 1), 2.000, 1e-9) << "a nearer raw depth does not pull it forward";
  EXPECT_NEAR(depth_of_new_vertices(2080, 1), 2.000, 1e-9) << "80 mm deeper is another surface";
}

TEST(LoopOutline, ABridgeAlongAStraightOutlineStaysStraight) {
  Mesh mesh;
  build(mesh, arm);
  NotchLoop loop = notch_loop(mesh, vertex_at(mesh, 17, 0), vertex_at(mesh, 25, 0));
  const std::size_t vertices_before = mesh.n_vertices();
  LoopOutliner outliner(test_limits());
  LoopOutlineStats stats;
  const BoundaryLoop bent = outliner.bend(mesh, loop.view(), camera(), LoopOutlineParams{}, stats);
  EXPECT_EQ(stats.bridges_bent, 0);
  EXPECT_EQ(bent.vertices.data(), loop.vertices.data()) << "the loop itself is handed back";
  EXPECT_EQ(mesh.n_vertices(), vertices_before);
}

TEST(LoopOutline, ABridgeAcrossTheGapBetweenTwoPartsStaysStraight) {
  // Below the arm a gap (columns 3-4) parts an upper arm (columns 0-2) from
  // the torso (5 on). The hole's loop runs from the outline above the arm
  // round the footprint to the torso's corner (25, 5), bridges the gap to the
  // upper arm's corner (25, 2), runs along the upper arm's top to the outline
  // (25, 0) and bridges back up. At (25, 5) the boundary goes on down the
  // gap, beside the bridge rather than beyond it: that is the torso's side,
  // not the outline the bridge crosses, and bending the bridge out along it
  // would lay a patch over the gap.
  Mesh mesh;
  build(mesh, [](int r, int c) { return arm(r, c) || (r >= 25 && (c == 3 || c == 4)); });
  const auto top = vertex_at(mesh, 17, 0), torso = vertex_at(mesh, 25, 5);
  const auto upper_arm = vertex_at(mesh, 25, 2), outline = vertex_at(mesh, 25, 0);
  auto first = boundary_path(mesh, top, torso), second = boundary_path(mesh, upper_arm, outline);
  NotchLoop loop;
  if (first.size() > 40) {  // the boundary runs the other way round
    first = boundary_path(mesh, torso, top);
    second = boundary_path(mesh, outline, upper_arm);
    std::swap(first, second);
  }
  loop.vertices = first;
  loop.vertices.insert(loop.vertices.end(), second.begin(), second.end());
  loop.bridge_after.assign(loop.vertices.size(), 0);
  loop.bridge_after[first.size() - 1] = 1;
  loop.bridge_after.back() = 1;
  ASSERT_LT(loop.vertices.size(), 60u) << "the two chains were not found";

  const std::size_t vertices_before = mesh.n_vertices();
  LoopOutliner outliner(test_limits());
  LoopOutlineStats stats;
  outliner.bend(mesh, loop.view(), camera(), LoopOutlineParams{}, stats);
  EXPECT_EQ(stats.bridges_bent, 0);
  EXPECT_EQ(mesh.n_vertices(), vertices_before);
}

TEST(LoopOutline, OffOrOnALoopWithoutBridgesTheLoopIsHandedBack) {
  Mesh mesh;
  build(mesh, [](int r, int c) { return arm(r, c) || ((r == 17 || r == 25) && c < 3); });
  NotchLoop loop = notch_loop(mesh, vertex_at(mesh, 17, 3), vertex_at(mesh, 25, 3));
  LoopOutliner outliner(test_limits());
  LoopOutlineStats stats;
  LoopOutlineParams off;
  off.enabled = false;
  EXPECT_EQ(outliner.bend(mesh, loop.view(), camera(), off, stats).vertices.data(), loop.vertices.data());
  BoundaryLoop unbridged = loop.view();
  unbridged.bridge_after = {};
  EXPECT_EQ(outliner.bend(mesh, unbridged, camera(), LoopOutlineParams{}, stats).vertices.data(),
            loop.vertices.data());
  EXPECT_EQ(stats.vertices_added, 0);
}

}  // namespace
}  // namespace boothscan::core
