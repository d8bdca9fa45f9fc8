#include "core/hole_fill.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <ctime>
#include <new>
#include <string>
#include <vector>

#include "core/lift.h"
#include "core/loop_trim.h"
#include "core/smooth.h"

#include "tests/support/alloc_counter.h"

#define BOOTHSCAN_COUNT_ALLOCATIONS (boothscan::test::kAllocationCounting)

namespace boothscan::core {
namespace {

struct AllocCount {
  long new_calls = 0, malloc_calls = 0, malloc_bytes = 0;
};
template <class F>
AllocCount count_allocations(F&& f) {
  // Every heap call (operator new and malloc alike: Eigen uses malloc).
  boothscan::test::AllocationScope scope;
  f();
  const auto counts = scope.counts();
  return {counts.total(), counts.total(), counts.bytes};
}

// A depth camera looking at a height field: an (cells+1)^2 grid of pixels
// `step_px` apart centred on the principal point, two triangles per cell; the
// points within hole_px of the centre get no depth, which cuts a round hole.
struct Surface {
  enum Kind { Plane, Sphere } kind = Plane;
  OpenMesh::Vec3d normal{0.2, 0.1, 1.0};  // plane normal . X = offset
  double offset = 1.0;
  OpenMesh::Vec3d centre{0, 0, 1.1};  // sphere
  double radius = 0.2;
  // Depth (metres along z) of the first hit of the ray through normalised (x, y).
  double depth(double x, double y) const {
    const OpenMesh::Vec3d d(x, y, 1.0);
    if (kind == Plane) return offset / OpenMesh::dot(normal, d);
    const double a = d.sqrnorm(), b = -2 * OpenMesh::dot(d, centre), c = centre.sqrnorm() - radius * radius;
    return (-b - std::sqrt(b * b - 4 * a * c)) / (2 * a);
  }
  double distance(const OpenMesh::Vec3d& p) const {
    if (kind == Plane) return (OpenMesh::dot(normal, p) - offset) / normal.norm();
    return (p - centre).norm() - radius;
  }
};

struct Scene {
  int cells = 40;
  float step_px = 2.f;
  float hole_px = 12.f;
  // When set: the grid points (row, column) without depth, instead of hole_px.
  std::function<bool(int, int)> hole_at;
  Intrinsics k;
  Scene() {
    k.fx = k.fy = 300;
    k.cx = k.cy = 100;
    k.width = k.height = 200;
  }
};

void build(const Scene& s, const Surface& surface, Lifter& lifter, Mesh& mesh) {
  std::vector<LiftPoint> points;
  std::vector<LiftTriangle> triangles;
  const int n = s.cells + 1;
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const float u = static_cast<float>(s.k.cx) + (c - s.cells / 2) * s.step_px;
      const float v = static_cast<float>(s.k.cy) + (r - s.cells / 2) * s.step_px;
      const double du = u - s.k.cx, dv = v - s.k.cy;
      const bool hole = s.hole_at ? s.hole_at(r, c) : std::hypot(du, dv) < s.hole_px;
      const double z = surface.depth(du / s.k.fx, dv / s.k.fy);
      points.push_back({u, v, hole ? 0.f : static_cast<float>(z * 1000.0), VertexKind::Sample});
    }
  for (int r = 0; r < s.cells; ++r)
    for (int c = 0; c < s.cells; ++c) {
      const int a = r * n + c;
      triangles.push_back({a, a + 1, a + n + 1});
      triangles.push_back({a, a + n + 1, a + n});
    }
  auto lifted = lifter.run(points, triangles, s.k, mesh);
  ASSERT_TRUE(lifted) << lifted.error().message;
}

using Loop = std::vector<Mesh::VertexHandle>;

// Every boundary loop, each in boundary-halfedge order.
std::vector<Loop> boundary_loops(const Mesh& mesh) {
  std::vector<Loop> loops;
  std::vector<char> seen(mesh.n_halfedges(), 0);
  for (auto h : mesh.halfedges()) {
    if (!mesh.is_boundary(h) || seen[static_cast<std::size_t>(h.idx())]) continue;
    Loop loop;
    for (auto g = h; !seen[static_cast<std::size_t>(g.idx())]; g = mesh.next_halfedge_handle(g)) {
      seen[static_cast<std::size_t>(g.idx())] = 1;
      loop.push_back(mesh.from_vertex_handle(g));
    }
    loops.push_back(loop);
  }
  return loops;
}

Loop hole_loop(const Mesh& mesh) {
  auto loops = boundary_loops(mesh);
  EXPECT_EQ(loops.size(), 2u) << "expected the outer boundary and one hole";
  Loop shortest;
  for (auto& l : loops)
    if (shortest.empty() || l.size() < shortest.size()) shortest = l;
  return shortest;
}

void expect_manifold_and_facing_the_camera(const Mesh& mesh) {
  for (auto vh : mesh.vertices()) ASSERT_TRUE(mesh.is_manifold(vh)) << "vertex " << vh.idx() << " is not manifold";
  for (auto fh : mesh.faces()) {
    const auto n = mesh.calc_face_normal(fh);
    ASSERT_LT(n[2], 0) << "face " << fh.idx() << " (hole " << mesh.data(fh).hole << ") faces away from the camera";
  }
}

Limits test_limits() {
  Limits l;
  l.max_loop_vertices = 400;
  return l;
}

double mean_edge_length(const Mesh& mesh, bool filled) {
  double sum = 0;
  int count = 0;
  for (auto eh : mesh.edges()) {
    bool any_filled = false;
    for (int i = 0; i < 2; ++i) {
      const auto f = mesh.face_handle(mesh.halfedge_handle(eh, i));
      any_filled = any_filled || (f.is_valid() && mesh.data(f).hole != 0);
    }
    if (any_filled != filled) continue;
    sum += mesh.calc_edge_length(eh);
    ++count;
  }
  return count ? sum / count : 0;
}

TEST(HoleFill, ClosesAPlanarHoleLeavingOnlyTheOuterBoundary) {
  const Limits limits = test_limits();
  Mesh mesh;
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  HoleFiller filler(limits);
  const Scene scene;
  const Surface plane;
  build(scene, plane, lifter, mesh);
  const Loop loop = hole_loop(mesh);
  const auto faces_before = mesh.n_faces();
  const auto vertices_before = mesh.n_vertices();
  auto stats = filler.fill(mesh, loop, 3, scene.k);
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(boundary_loops(mesh).size(), 1u) << "only the outer boundary should remain";
  expect_manifold_and_facing_the_camera(mesh);
  EXPECT_EQ(mesh.n_faces() - faces_before, static_cast<std::size_t>(stats->faces_added));
  EXPECT_EQ(mesh.n_vertices() - vertices_before, static_cast<std::size_t>(stats->vertices_added));
  EXPECT_GT(stats->vertices_added, 0) << "refinement added no vertex";
  double worst = 0;
  for (std::size_t i = vertices_before; i < mesh.n_vertices(); ++i) {
    const Mesh::VertexHandle vh(static_cast<int>(i));
    const auto& p = mesh.point(vh);
    worst = std::max(worst, std::abs(plane.distance(p)));
    EXPECT_EQ(mesh.data(vh).kind, VertexKind::Filled);
    EXPECT_NEAR(mesh.data(vh).pixel[0], scene.k.fx * p[0] / p[2] + scene.k.cx, 1e-3);
    EXPECT_NEAR(mesh.data(vh).pixel[1], scene.k.fy * p[1] / p[2] + scene.k.cy, 1e-3);
  }
  EXPECT_LT(worst, 1e-3) << "a filled vertex lies " << worst * 1e3 << " mm off the plane";
  int marked = 0;
  for (auto fh : mesh.faces()) marked += mesh.data(fh).hole == 3 ? 1 : 0;
  EXPECT_EQ(marked, stats->faces_added) << "new faces carry the hole id";
}

// A hole loop over a plane with loop vertices [first, first + count) moved
// toward the camera by near_mm along their rays (an arm's rim the curtain
// stage left unmarked), trimmed (core/loop_trim) and filled.
struct TrimmedFill {
  Loop loop, trimmed;
  std::vector<std::uint8_t> bridge_after;
  LoopTrimStats stats;
  Result<HoleFillStats> filled = std::unexpected(Error{Errc::Internal, "not run"});
};
TrimmedFill trim_and_fill(Mesh& mesh, std::size_t first, std::size_t count, double near_mm) {
  const Limits limits = test_limits();
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  const Scene scene;
  build(scene, Surface{}, lifter, mesh);
  TrimmedFill t;
  t.loop = hole_loop(mesh);
  for (std::size_t i = first; i < first + count; ++i) {
    const auto p = mesh.point(t.loop[i]);
    mesh.set_point(t.loop[i], p * ((p[2] - near_mm * 1e-3) / p[2]));
  }
  LoopTrimmer trimmer(limits);
  BoundaryLoop loop;
  loop.vertices = t.loop;
  const BoundaryLoop trimmed = trimmer.trim(mesh, loop, LoopTrimParams{}, t.stats);
  t.trimmed.assign(trimmed.vertices.begin(), trimmed.vertices.end());
  t.bridge_after.assign(trimmed.bridge_after.begin(), trimmed.bridge_after.end());
  HoleFiller filler(limits);
  t.filled = filler.fill(mesh, trimmed.vertices, 1, scene.k, HoleFillParams{}, trimmed.bridge_after);
  return t;
}

TEST(HoleFill, ALoopVertexOnTheOccluderIsLeftOutAndItsNotchStaysOpen) {
  Mesh mesh;
  const TrimmedFill t = trim_and_fill(mesh, 5, 1, 100);
  ASSERT_TRUE(t.filled) << t.filled.error().message;
  EXPECT_EQ(t.stats.vertices_left_out, 1);
  ASSERT_EQ(t.trimmed.size(), t.loop.size() - 1);
  EXPECT_EQ(std::count(t.trimmed.begin(), t.trimmed.end(), t.loop[5]), 0) << "the near vertex is still on the loop";
  const auto at = std::find(t.trimmed.begin(), t.trimmed.end(), t.loop[4]) - t.trimmed.begin();
  ASSERT_LT(static_cast<std::size_t>(at) + 1, t.trimmed.size());
  EXPECT_EQ(t.trimmed[static_cast<std::size_t>(at) + 1], t.loop[6]);
  EXPECT_EQ(t.bridge_after[static_cast<std::size_t>(at)], 1) << "the fill bridges the near vertex's neighbours";
  for (auto fh : mesh.vf_range(t.loop[5])) EXPECT_EQ(mesh.data(fh).hole, 0) << "a filled face on the near vertex";
  // The outer boundary and the notch the near vertex stands in.
  const auto loops = boundary_loops(mesh);
  ASSERT_EQ(loops.size(), 2u);
  const Loop& notch = loops[0].size() < loops[1].size() ? loops[0] : loops[1];
  EXPECT_EQ(notch.size(), 3u);
  EXPECT_EQ(std::count(notch.begin(), notch.end(), t.loop[5]), 1);
  expect_manifold_and_facing_the_camera(mesh);
}

TEST(HoleFill, ARunOfLoopVerticesOnTheOccluderIsLeftOutAsOne) {
  Mesh mesh;
  const TrimmedFill t = trim_and_fill(mesh, 7, 3, 80);
  ASSERT_TRUE(t.filled) << t.filled.error().message;
  EXPECT_EQ(t.stats.vertices_left_out, 3);
  EXPECT_EQ(t.trimmed.size(), t.loop.size() - 3);
  const auto loops = boundary_loops(mesh);
  ASSERT_EQ(loops.size(), 2u);
  EXPECT_EQ(std::min(loops[0].size(), loops[1].size()), 5u) << "the notch: the run and its two neighbours";
  expect_manifold_and_facing_the_camera(mesh);
}

TEST(HoleFill, ALoneLoopVertexNearerThanBothNeighboursIsLeftOut) {
  // Vertex 6 is 30 mm near, under the median test's gap, but its two
  // neighbours are 30 mm far: a spike of another layer 60 mm in front of
  // both (the upper arm between the flank above and below a forearm).
  const Limits limits = test_limits();
  Mesh mesh;
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  const Scene scene;
  build(scene, Surface{}, lifter, mesh);
  const Loop loop = hole_loop(mesh);
  const auto move = [&](Mesh::VertexHandle v, double near_mm) {
    const auto p = mesh.point(v);
    mesh.set_point(v, p * ((p[2] - near_mm * 1e-3) / p[2]));
  };
  move(loop[5], -30);
  move(loop[6], 30);
  move(loop[7], -30);
  LoopTrimmer trimmer(limits);
  BoundaryLoop in;
  in.vertices = loop;
  LoopTrimStats stats;
  const BoundaryLoop trimmed = trimmer.trim(mesh, in, LoopTrimParams{}, stats);
  EXPECT_EQ(stats.vertices_left_out, 1);
  ASSERT_EQ(trimmed.vertices.size(), loop.size() - 1);
  EXPECT_EQ(std::count(trimmed.vertices.begin(), trimmed.vertices.end(), loop[6]), 0) << "the spike is still on the loop";
  const auto at = std::find(trimmed.vertices.begin(), trimmed.vertices.end(), loop[5]) - trimmed.vertices.begin();
  ASSERT_LT(static_cast<std::size_t>(at) + 1, trimmed.vertices.size());
  EXPECT_EQ(trimmed.vertices[static_cast<std::size_t>(at) + 1], loop[7]);
  EXPECT_EQ(trimmed.bridge_after[static_cast<std::size_t>(at)], 1) << "the fill bridges the spike's neighbours";
  HoleFiller filler(limits);
  auto filled = filler.fill(mesh, trimmed.vertices, 1, scene.k, HoleFillParams{}, trimmed.bridge_after);
  ASSERT_TRUE(filled) << filled.error().message;
  for (auto fh : mesh.vf_range(loop[6])) EXPECT_EQ(mesh.data(fh).hole, 0) << "a filled face on the spike";
  expect_manifold_and_facing_the_camera(mesh);

  // The same relief without the neighbours' dip: a vertex 30 mm near stays.
  Mesh flat;
  const TrimmedFill t = trim_and_fill(flat, 6, 1, 30);
  EXPECT_EQ(t.stats.vertices_left_out, 0);
}

TEST(HoleFill, ALoopVertexAFewCentimetresNearIsKept) {
  // Body relief along a loop, not an occluder: under LoopTrimParams::near_gap_mm.
  Mesh mesh;
  const TrimmedFill t = trim_and_fill(mesh, 5, 2, 30);
  ASSERT_TRUE(t.filled) << t.filled.error().message;
  EXPECT_EQ(t.stats.vertices_left_out, 0);
  EXPECT_EQ(t.trimmed, t.loop);
  EXPECT_EQ(boundary_loops(mesh).size(), 1u) << "the hole is closed whole";
}

TEST(HoleFill, SphereCapHoleIsFilledCloseToTheSphere) {
  const Limits limits = test_limits();
  Mesh mesh;
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  HoleFiller filler(limits);
  const Scene scene;
  Surface sphere;
  sphere.kind = Surface::Sphere;
  double rms_by_order[3] = {0, 0, 0};
  for (int order = 1; order <= 2; ++order) {
    build(scene, sphere, lifter, mesh);
    const Loop loop = hole_loop(mesh);
    const auto before = mesh.n_vertices();
    HoleFillParams params;
    params.fairing_order = order;
    auto stats = filler.fill(mesh, loop, 1, scene.k, params);
    ASSERT_TRUE(stats) << stats.error().message;
    EXPECT_EQ(boundary_loops(mesh).size(), 1u);
    expect_manifold_and_facing_the_camera(mesh);
    double sum = 0;
    for (std::size_t i = before; i < mesh.n_vertices(); ++i) {
      const double d = sphere.distance(mesh.point(Mesh::VertexHandle(static_cast<int>(i))));
      sum += d * d;
    }
    ASSERT_GT(mesh.n_vertices(), before);
    rms_by_order[order] = std::sqrt(sum / static_cast<double>(mesh.n_vertices() - before));
  }
  std::printf("sphere-cap hole (R 200 mm, hole radius ~37 mm): RMS distance to sphere, membrane %.3f mm, "
              "thin plate %.3f mm\n",
              rms_by_order[1] * 1e3, rms_by_order[2] * 1e3);
  EXPECT_LT(rms_by_order[2], 0.5e-3) << "thin-plate fill RMS " << rms_by_order[2] * 1e3 << " mm";
  EXPECT_LT(rms_by_order[2], rms_by_order[1]) << "thin plate should follow the curvature better than a membrane";
}

TEST(HoleFill, RefinementMatchesTheSurroundingEdgeLength) {
  const Limits limits = test_limits();
  Mesh mesh;
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  HoleFiller filler(limits);
  Scene scene;
  scene.hole_px = 16.f;
  build(scene, Surface{}, lifter, mesh);
  const Loop loop = hole_loop(mesh);
  HoleFillParams coarse;
  coarse.refine = false;
  auto dp = filler.fill(mesh, loop, 1, scene.k, coarse);
  ASSERT_TRUE(dp);
  const double unrefined = mean_edge_length(mesh, true);

  build(scene, Surface{}, lifter, mesh);
  auto stats = filler.fill(mesh, hole_loop(mesh), 1, scene.k);
  ASSERT_TRUE(stats);
  EXPECT_FALSE(stats->refinement_capped);
  const double surrounding = mean_edge_length(mesh, false), filled = mean_edge_length(mesh, true);
  std::printf("mean edge length: surrounding %.2f mm, filled %.2f mm (%.2f mm before refinement)\n",
              surrounding * 1e3, filled * 1e3, unrefined * 1e3);
  // Liepa's alpha = sqrt(2) leaves edges up to ~1.2 sigma, most shorter.
  EXPECT_GT(filled, 0.6 * surrounding) << "filled " << filled << " m vs surrounding " << surrounding << " m";
  EXPECT_LT(filled, 1.4 * surrounding) << "filled " << filled << " m vs surrounding " << surrounding << " m";
}

TEST(HoleFill, TriangulationOfAnNGonWithoutRefinementHasNMinus2Triangles) {
  const Limits limits = test_limits();
  Mesh mesh;
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  HoleFiller filler(limits);
  for (float hole_px : {3.f, 7.f, 12.f}) {
    Scene scene;
    scene.hole_px = hole_px;
    build(scene, Surface{}, lifter, mesh);
    const Loop loop = hole_loop(mesh);
    const auto vertices = mesh.n_vertices();
    HoleFillParams params;
    params.refine = false;
    auto stats = filler.fill(mesh, loop, 1, scene.k, params);
    ASSERT_TRUE(stats) << stats.error().message;
    EXPECT_EQ(stats->faces_added, static_cast<int>(loop.size()) - 2) << "loop of " << loop.size();
    EXPECT_EQ(stats->vertices_added, 0);
    EXPECT_EQ(mesh.n_vertices(), vertices);
    EXPECT_EQ(boundary_loops(mesh).size(), 1u);
    expect_manifold_and_facing_the_camera(mesh);
    EXPECT_LT(stats->max_dihedral_deg, 1.0) << "a planar hole has a flat triangulation";
  }
}

TEST(HoleFill, FillsTwoHolesOfOneMeshWithTheirOwnIds) {
  const Limits limits = test_limits();
  Mesh mesh;
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  HoleFiller filler(limits);
  Scene scene;
  scene.hole_px = 20.f;
  build(scene, Surface{}, lifter, mesh);
  // A second hole: drop the faces around a vertex far from the first.
  const Mesh::VertexHandle far(static_cast<int>(5 * (scene.cells + 1) + 5));
  std::vector<Mesh::FaceHandle> ring;
  for (auto fh : mesh.vf_range(far)) ring.push_back(fh);
  for (auto fh : ring) mesh.delete_face(fh, true);
  mesh.garbage_collection();
  auto loops = boundary_loops(mesh);
  ASSERT_EQ(loops.size(), 3u);
  std::sort(loops.begin(), loops.end(), [](const Loop& a, const Loop& b) { return a.size() < b.size(); });
  auto first = filler.fill(mesh, loops[0], 1, scene.k);
  auto second = filler.fill(mesh, loops[1], 2, scene.k);
  ASSERT_TRUE(first && second);
  EXPECT_EQ(boundary_loops(mesh).size(), 1u);
  expect_manifold_and_facing_the_camera(mesh);
  int by_id[3] = {0, 0, 0};
  for (auto fh : mesh.faces()) ++by_id[std::min<int>(mesh.data(fh).hole, 2)];
  EXPECT_EQ(by_id[1], first->faces_added);
  EXPECT_EQ(by_id[2], second->faces_added);
}

TEST(HoleFill, LoopLongerThanTheLimitIsReportedNotSkipped) {
  Limits limits = test_limits();
  limits.max_loop_vertices = 10;
  Mesh mesh;
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  HoleFiller filler(limits);
  const Scene scene;
  build(scene, Surface{}, lifter, mesh);
  const Loop loop = hole_loop(mesh);
  ASSERT_GT(loop.size(), 10u);
  const auto faces = mesh.n_faces();
  auto r = filler.fill(mesh, loop, 1, scene.k);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::LimitExceeded);
  EXPECT_NE(r.error().message.find("core.limits.max_loop_vertices"), std::string::npos) << r.error().message;
  EXPECT_EQ(mesh.n_faces(), faces) << "the mesh must be left unchanged";
}

TEST(HoleFill, RejectsAVertexSequenceThatIsNotABoundaryLoop) {
  const Limits limits = test_limits();
  Mesh mesh;
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  HoleFiller filler(limits);
  const Scene scene;
  build(scene, Surface{}, lifter, mesh);
  Loop loop = hole_loop(mesh);
  std::reverse(loop.begin(), loop.end());  // against the boundary halfedges
  const auto faces = mesh.n_faces();
  auto r = filler.fill(mesh, loop, 1, scene.k);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::InvalidInput) << r.error().message;
  EXPECT_EQ(mesh.n_faces(), faces);
  EXPECT_FALSE(filler.fill(mesh, std::span(loop).first(2), 1, scene.k));
}

// A plane as a 10x10 grid, 8 px apart, with two grid points without depth two
// cells apart on the diagonal: each takes its one-ring of faces, and the two
// hexagonal holes touch at the grid point between them, which is left with
// two fans (a pinch): `pinch`.
struct PinchedHoles {
  Limits limits = test_limits();
  Mesh mesh;
  Lifter lifter{limits};
  HoleFiller filler{limits};
  Scene scene;
  Mesh::VertexHandle pinch;
  PinchedHoles() {
    reserve_mesh(mesh, limits);
    scene.cells = 10;
    scene.step_px = 8.f;
    scene.hole_at = [](int r, int c) { return (r == 4 && c == 4) || (r == 6 && c == 6); };
    build(scene, Surface{}, lifter, mesh);
    pinch = lifter.vertex_of_point()[static_cast<std::size_t>(5 * (scene.cells + 1) + 5)];
  }
};

// The two holes of PinchedHoles: OpenMesh links the boundary through
// the pinch either as one loop passing it twice or as two loops that both
// pass it; whichever, every hole must close, with faces that have area, and
// leave the outer boundary alone.
TEST(HoleFill, ClosesTwoHolesThatTouchAtOneVertex) {
  PinchedHoles p;
  Mesh& mesh = p.mesh;
  ASSERT_FALSE(mesh.is_manifold(p.pinch)) << "the test mesh must pinch between the two holes";

  auto loops = boundary_loops(mesh);
  ASSERT_GE(loops.size(), 2u);
  std::sort(loops.begin(), loops.end(), [](const Loop& a, const Loop& b) { return a.size() > b.size(); });
  const std::size_t outer = loops.front().size();
  std::uint16_t id = 0;
  for (std::size_t i = 1; i < loops.size(); ++i) {
    auto r = p.filler.fill(mesh, loops[i], ++id, p.scene.k, HoleFillParams{.refine = false});
    ASSERT_TRUE(r) << "loop " << i << " of " << loops[i].size() << " vertices: " << r.error().message;
    EXPECT_EQ(r->loops_left_open, 0);
  }
  const auto after = boundary_loops(mesh);
  ASSERT_EQ(after.size(), 1u) << "a hole is left open";
  EXPECT_EQ(after.front().size(), outer);
  int filled = 0;
  for (auto f : mesh.faces()) {
    if (mesh.status(f).deleted() || mesh.data(f).hole == 0) continue;
    ++filled;
    EXPECT_GT(mesh.calc_face_area(f), 1e-9) << "face " << f.idx() << " has no area";
  }
  EXPECT_EQ(filled, 8) << "each hole has 6 corners: 4 triangles";
  for (auto v : mesh.vertices()) EXPECT_TRUE(mesh.is_manifold(v)) << "vertex " << v.idx();
}

// The same two holes handed over as one loop that passes the pinch twice, as
// the bridge stage can produce: the fill must split it there and close both,
// or leave the mesh as it was, never half a patch.
TEST(HoleFill, SplitsALoopThatPassesAVertexTwiceIntoTheHolesItJoins) {
  PinchedHoles p;
  Mesh& mesh = p.mesh;
  // Each hole's boundary from the pinch round to it again, one after the other.
  Loop joined;
  for (auto h : mesh.voh_range(p.pinch)) {
    if (!mesh.is_boundary(h)) continue;
    for (auto g = h;; g = mesh.next_halfedge_handle(g)) {
      joined.push_back(mesh.from_vertex_handle(g));
      if (mesh.to_vertex_handle(g) == p.pinch) break;
    }
  }
  ASSERT_EQ(joined.size(), 12u) << "two hexagons through the pinch";
  const std::size_t faces_before = mesh.n_faces();

  // The whole loop is refused first (OpenMesh cannot link the pinch twice);
  // the fill handles that itself, so OpenMesh's own complaint stays quiet.
  ::testing::internal::CaptureStderr();
  auto r = p.filler.fill(mesh, joined, 1, p.scene.k, HoleFillParams{.refine = false});
  const std::string stderr_text = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(stderr_text, "") << "OpenMesh wrote to stderr";
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->loops_left_open, 0);
  int filled = 0;
  for (auto f : mesh.faces()) {
    if (mesh.status(f).deleted()) continue;
    EXPECT_GT(mesh.calc_face_area(f), 1e-9) << "face " << f.idx() << " has no area";
    filled += mesh.data(f).hole == 1;
  }
  EXPECT_EQ(filled, 8) << "two hexagons, 4 triangles each";
  EXPECT_EQ(boundary_loops(mesh).size(), 1u) << "a hole is left open";
  EXPECT_GE(mesh.n_faces(), faces_before + 8);
}

TEST(HoleFill, WarmFillsAllocateTheSameAmountAndNothingWithoutTheSolver) {
  if (!BOOTHSCAN_COUNT_ALLOCATIONS) GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
  const Limits limits = test_limits();
  Mesh mesh;
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  HoleFiller filler(limits);
  const Scene scene;
  Surface sphere;
  sphere.kind = Surface::Sphere;
  AllocCount runs[3], unfaired[3];
  for (int run = 0; run < 3; ++run) {
    build(scene, sphere, lifter, mesh);
    const Loop loop = hole_loop(mesh);
    runs[run] = count_allocations([&] { ASSERT_TRUE(filler.fill(mesh, loop, 1, scene.k)); });
  }
  HoleFillParams no_fairing;
  no_fairing.fairing_order = 0;
  for (int run = 0; run < 3; ++run) {
    build(scene, sphere, lifter, mesh);
    const Loop loop = hole_loop(mesh);
    unfaired[run] = count_allocations([&] { ASSERT_TRUE(filler.fill(mesh, loop, 1, scene.k, no_fairing)); });
  }
  std::printf("fill allocations (runs 1..3): operator new %ld/%ld/%ld, malloc %ld/%ld/%ld calls, "
              "%ld/%ld/%ld bytes; without fairing: malloc %ld/%ld/%ld calls\n",
              runs[0].new_calls, runs[1].new_calls, runs[2].new_calls, runs[0].malloc_calls, runs[1].malloc_calls,
              runs[2].malloc_calls, runs[0].malloc_bytes, runs[1].malloc_bytes, runs[2].malloc_bytes,
              unfaired[0].malloc_calls, unfaired[1].malloc_calls, unfaired[2].malloc_calls);
  EXPECT_EQ(runs[1].malloc_calls, runs[2].malloc_calls);
  EXPECT_EQ(runs[1].malloc_bytes, runs[2].malloc_bytes);
  EXPECT_EQ(unfaired[1].malloc_calls, 0) << "a warm fill without fairing must not allocate";
  EXPECT_EQ(unfaired[2].malloc_calls, 0);

  // The other stages of this module: warm lift and smooth allocate nothing.
  Smoother smoother(limits);
  ASSERT_TRUE(smoother.run(mesh, {}));
  const auto smooth = count_allocations([&] { ASSERT_TRUE(smoother.run(mesh, {})); });
  EXPECT_EQ(smooth.malloc_calls, 0) << "warm smooth allocated";
  std::vector<LiftPoint> points(100, LiftPoint{10.f, 10.f, 1000.f, VertexKind::Sample});
  for (int i = 0; i < 100; ++i) points[static_cast<std::size_t>(i)].u = 10.f + static_cast<float>(i % 10) + 0.f,
                                 points[static_cast<std::size_t>(i)].v = 10.f + static_cast<float>(i / 10);
  std::vector<LiftTriangle> triangles;
  for (int r = 0; r < 9; ++r)
    for (int c = 0; c < 9; ++c) triangles.push_back({r * 10 + c, r * 10 + c + 1, r * 10 + c + 11});
  ASSERT_TRUE(lifter.run(points, triangles, scene.k, mesh));
  const auto lift = count_allocations([&] { ASSERT_TRUE(lifter.run(points, triangles, scene.k, mesh)); });
  EXPECT_EQ(lift.malloc_calls, 0) << "warm lift allocated";
}

TEST(HoleFill, LongLoopFigures) {
  const Limits limits;  // the defaults: max_loop_vertices 2000
  Mesh mesh;
  reserve_mesh(mesh, limits);
  Lifter lifter(limits);
  HoleFiller filler(limits);
  Scene scene;
  scene.cells = 120;
  scene.step_px = 1.f;
  scene.hole_px = 44.f;
  Surface sphere;
  sphere.kind = Surface::Sphere;
  for (int order : {-1, 2}) {
    build(scene, sphere, lifter, mesh);
    const Loop loop = hole_loop(mesh);
    HoleFillParams params;
    params.refine = order >= 0;
    params.fairing_order = std::max(order, 0);
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    HoleFillStats stats;
    const auto alloc = count_allocations([&] {
      auto r = filler.fill(mesh, loop, 1, scene.k, params);
      ASSERT_TRUE(r) << r.error().message;
      stats = *r;
    });
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const double cpu_ms = 1e3 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    std::printf("loop of %zu vertices, %s: %.1f ms wall, %.1f ms CPU, %d faces, %d vertices added%s, %ld mallocs / %ld bytes\n",
                loop.size(), params.refine ? "DP + refine + thin-plate fairing" : "DP only", ms, cpu_ms, stats.faces_added,
                stats.vertices_added, stats.refinement_capped ? " (refinement capped)" : "", alloc.malloc_calls,
                alloc.malloc_bytes);
    EXPECT_EQ(boundary_loops(mesh).size(), 1u);
  }
}

}  // namespace
}  // namespace boothscan::core
