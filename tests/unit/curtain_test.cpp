#include "core/curtain.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <initializer_list>
#include <new>

#include "core/bridge.h"
#include "core/repair.h"
#include "tests/support/alloc_counter.h"
#include "tests/support/test_meshes.h"

// Allocations counted by tests/support/alloc_counter (every caller, our code
// and OpenMesh's compiled library alike): `g_allocations` reads the count
// since the last reset.
namespace {
long g_mark = 0;
void reset_allocations() { g_mark = boothscan::test::allocation_counts().total(); }
long allocations() { return boothscan::test::allocation_counts().total() - g_mark; }
}  // namespace

namespace boothscan::core {
namespace {

using test_support::build_grid_mesh;
using test_support::check_manifold;
using test_support::faces_joining_layers;

Limits small_limits() {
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

struct CurtainRun {
  Mesh mesh;
  CurtainStats stats;
};

CurtainRun remove_curtains(const test_support::Scene& scene, const CurtainParams& params = {}) {
  const Limits limits = small_limits();
  CurtainRun run;
  reserve_mesh(run.mesh, limits);
  build_grid_mesh(scene, 1, run.mesh);
  CurtainRemover remover(limits);
  auto stats = remover.run(run.mesh, scene.depth.view(), params);
  EXPECT_TRUE(stats) << stats.error().message;
  if (stats) run.stats = *stats;
  return run;
}

TEST(CurtainWeight, IsNegativeOnAFrontalPlaneAndPositiveOnADepthStep) {
  Mesh mesh;
  auto a = mesh.add_vertex({0.0, 0.0, 2.0}), b = mesh.add_vertex({0.03, 0.0, 2.0});
  auto c = mesh.add_vertex({0.0, 0.03, 1.6});
  mesh.add_face(a, c, b);
  const double flat = CurtainRemover::edge_weight(mesh, mesh.edge_handle(mesh.find_halfedge(a, b)));
  const double step = CurtainRemover::edge_weight(mesh, mesh.edge_handle(mesh.find_halfedge(a, c)));
  EXPECT_LE(flat, 0.0) << "a frontal edge is regular surface";
  EXPECT_NEAR(step, (0.4 / std::sqrt(0.4 * 0.4 + 0.03 * 0.03)) * (0.4 - 0.03), 1e-9) << "eq. 1";
}

TEST(Curtain, RemovesTheCurtainBetweenABarAndThePlaneBehind) {
  const auto scene = test_support::plane_with_bar();
  CurtainRun run = remove_curtains(scene);
  EXPECT_GT(run.stats.curtain_edges, 0);
  EXPECT_EQ(faces_joining_layers(run.mesh, 0.05), 0) << "no face may join the bar (1.6 m) and the body (~1.9 m)";
  EXPECT_EQ(run.stats.occluders, 1);
  // Every bar vertex on the bar's rim is near side and flagged occluder 1;
  // nothing else is flagged.
  int rim = 0, flagged_rim = 0;
  for (auto vh : run.mesh.vertices()) {
    const auto p = run.mesh.data(vh).pixel;
    const bool on_bar = p[0] >= 14 && p[0] <= 49 && p[1] >= 20 && p[1] <= 27;
    const bool on_rim = on_bar && (p[0] == 14 || p[0] == 49 || p[1] == 20 || p[1] == 27);
    const auto id = run.mesh.data(vh).occluder;
    if (!on_bar) {
      EXPECT_EQ(id, 0) << "vertex at (" << p[0] << "," << p[1] << ") is not on the bar";
    }
    if (on_rim) {
      ++rim;
      flagged_rim += id == 1;
    }
  }
  EXPECT_EQ(flagged_rim, rim) << "bar rim vertices flagged occluder 1";
  const auto m = check_manifold(run.mesh);
  EXPECT_EQ(m.complex_vertices, 0);
  EXPECT_EQ(m.flipped_faces, 0);
  EXPECT_EQ(m.bad_edges, 0);
}

TEST(Curtain, KeepsEveryEdgeOfASteepRamp) {
  const auto scene = test_support::steep_ramp();
  CurtainRun run = remove_curtains(scene);
  EXPECT_GT(run.stats.positive_edges, 0) << "the ramp is steep enough for positive F";
  EXPECT_EQ(run.stats.curtain_edges, 0) << "a ramp is real surface: got " << run.stats.curtain_edges << " removed";
  EXPECT_EQ(run.stats.faces_deleted, 0);
}

TEST(Curtain, PaperRuleAloneCutsASteepRamp) {
  // Why the step test exists: Otsu always splits the positive F values, so a
  // flank with no occlusion loses its steepest edges.
  CurtainParams paper;
  paper.test = CurtainTest::Otsu;
  paper.removal = CurtainRemoval::FarVertex;
  CurtainRun run = remove_curtains(test_support::steep_ramp(), paper);
  EXPECT_GT(run.stats.curtain_edges, 0);
}

TEST(Curtain, GivesTwoBarsTheirOwnOccluderIds) {
  CurtainRun run = remove_curtains(test_support::two_bars());
  EXPECT_EQ(run.stats.occluders, 2);
  EXPECT_EQ(faces_joining_layers(run.mesh, 0.05), 0);
  int left_id = -1, right_id = -1;
  bool consistent = true;
  for (auto vh : run.mesh.vertices()) {
    const auto id = run.mesh.data(vh).occluder;
    if (id == 0) continue;
    int& slot = run.mesh.data(vh).pixel[0] < 32 ? left_id : right_id;
    if (slot == -1) slot = id;
    consistent &= slot == id;
  }
  EXPECT_TRUE(consistent) << "each bar carries one id";
  EXPECT_TRUE((left_id == 1 && right_id == 2) || (left_id == 2 && right_id == 1))
      << "ids 1 and 2 expected, got " << left_id << " and " << right_id;
}

// A hand (1.3 m) at the end of an arm (1.6 m) in front of the body: the arm's
// rim next to the hand is the near end of its edges to the body and the far
// end of its edges to the hand. It is still the arm, so still an occluder:
// counted as body it would lie on the hole's boundary, and the fill would
// join the arm to the body behind it.
TEST(Curtain, AVertexInFrontOfTheBodyAndBehindAHandIsOnTheOccluder) {
  const auto scene = test_support::make_scene(
      test_support::kSceneWidth, test_support::kSceneHeight, 60.0, [](int u, int v) -> std::uint16_t {
        if (u >= 40 && u <= 49 && v >= 20 && v <= 27) return 1300;  // the hand
        if (u >= 14 && u <= 49 && v >= 20 && v <= 27) return test_support::kBarDepthMm;
        return u >= 8 && u <= 55 && v >= test_support::kBodyV0 && v <= test_support::kBodyV1 ? 1900 : 0;
      });
  CurtainRun run = remove_curtains(scene);
  EXPECT_EQ(faces_joining_layers(run.mesh, 0.05), 0);
  int rim = 0, on_occluder = 0;
  for (auto vh : run.mesh.vertices()) {
    const auto p = run.mesh.data(vh).pixel;
    // The arm's top and bottom rows beside the hand (columns 36..39).
    if (p[0] < 36 || p[0] > 39 || (p[1] != 20 && p[1] != 27)) continue;
    ++rim;
    on_occluder += run.mesh.data(vh).occluder != 0;
  }
  ASSERT_EQ(rim, 8);
  EXPECT_EQ(on_occluder, rim) << "the arm's rim beside the hand lost its occluder id";
}

// One pixel standing 60 mm proud of a flat body (a stuck sensor pixel, or a
// fold on a flank): its edges are steps, but a single vertex is no occluding
// part, and cutting it out would leave a notch in the body.
TEST(Curtain, ASinglePixelStepIsNoOccludingPart) {
  const auto scene = test_support::make_scene(
      test_support::kSceneWidth, test_support::kSceneHeight, 60.0, [](int u, int v) -> std::uint16_t {
        if (u == 30 && v == 24) return 1840;
        return u >= 8 && u <= 55 && v >= test_support::kBodyV0 && v <= test_support::kBodyV1 ? 1900 : 0;
      });
  CurtainRun run = remove_curtains(scene);
  EXPECT_EQ(run.stats.curtain_edges, 0);
  EXPECT_EQ(run.stats.faces_deleted, 0);
  EXPECT_EQ(run.stats.occluders, 0);
  EXPECT_EQ(run.stats.parts_dropped, 1);
  EXPECT_GT(run.stats.curtain_edges_kept_as_surface, 0);

  CurtainParams every_group;
  every_group.min_part_vertices = 1;
  CurtainRun cut = remove_curtains(scene, every_group);
  EXPECT_GT(cut.stats.curtain_edges, 0) << "with every group a part, the pixel's edges are cut";
  EXPECT_EQ(cut.stats.occluders, 1);
}

// A bar with three single pixels at its depth beyond its end: at two pixels
// (27 mm at this focal length: a fragment of the bar's rim, as a sparse
// sampling leaves them), at four (53 mm from the bar, but 27 mm from the
// first fragment) and at twelve (107 mm from the nearest: a step of its own).
// The first two join the bar's part, link by link; the last is no part.
TEST(Curtain, AGroupTooSmallToBeAPartJoinsThePartBesideIt) {
  constexpr int kBarDepthMm = 1600;
  const auto scene = test_support::make_scene(
      test_support::kSceneWidth, test_support::kSceneHeight, 120.0, [](int u, int v) -> std::uint16_t {
        if (u >= 14 && u <= 40 && v >= 20 && v <= 27) return kBarDepthMm;
        if ((u == 42 || u == 44 || u == 52) && v == 24) return kBarDepthMm;
        return u >= 8 && u <= 55 && v >= test_support::kBodyV0 && v <= test_support::kBodyV1 ? 1900 : 0;
      });
  // A lone pixel's faces are all curtain faces: removing them deletes the
  // vertex too, so deleted vertices are looked at as well (handles stay).
  auto id_at = [](const Mesh& mesh, int u, int v) {
    for (auto vh : mesh.all_vertices())
      if (mesh.data(vh).pixel == OpenMesh::Vec2f(static_cast<float>(u), static_cast<float>(v)))
        return static_cast<int>(mesh.data(vh).occluder);
    return -1;
  };
  CurtainRun run = remove_curtains(scene);
  EXPECT_EQ(run.stats.occluders, 1);
  EXPECT_EQ(run.stats.parts_joined, 2);
  EXPECT_EQ(run.stats.parts_dropped, 1);
  EXPECT_EQ(id_at(run.mesh, 42, 24), 1) << "the fragment beside the bar is on the bar's part";
  EXPECT_EQ(id_at(run.mesh, 44, 24), 1) << "the fragment beside the fragment is on the bar's part";
  EXPECT_EQ(id_at(run.mesh, 52, 24), 0) << "the pixel 107 mm from the nearest fragment is no part";

  CurtainParams never_join;
  never_join.join_part_mm = 0;
  CurtainRun alone = remove_curtains(scene, never_join);
  EXPECT_EQ(alone.stats.parts_joined, 0);
  EXPECT_EQ(alone.stats.parts_dropped, 3);
  EXPECT_EQ(id_at(alone.mesh, 42, 24), 0);
  EXPECT_LT(alone.stats.curtain_edges, run.stats.curtain_edges) << "the fragment's edges are kept as surface";
}

TEST(Curtain, ComparesVariantsOnTheTestScenes) {
  // Prints the measurement behind CurtainParams' defaults: curtain faces left
  // (faces joining layers), edges removed on a ramp, faces removed.
  struct Variant {
    const char* name;
    CurtainRemoval removal;
    CurtainTest test;
  };
  const Variant variants[] = {
      {"paper: Otsu + far vertex", CurtainRemoval::FarVertex, CurtainTest::Otsu},
      {"Otsu + faces", CurtainRemoval::Faces, CurtainTest::Otsu},
      {"Otsu+step + far vertex", CurtainRemoval::FarVertex, CurtainTest::OtsuAndStep},
      {"Otsu+step + faces", CurtainRemoval::Faces, CurtainTest::OtsuAndStep},
      {"step + far vertex", CurtainRemoval::FarVertex, CurtainTest::Step},
      {"step + faces (default)", CurtainRemoval::Faces, CurtainTest::Step},
  };
  std::printf("%-26s | bar: left/joined del | 2 bars: left del | border: left del | ramp: edges del\n", "variant");
  for (const auto& v : variants) {
    CurtainParams p;
    p.removal = v.removal;
    p.test = v.test;
    auto row = [&](const test_support::Scene& s, int& joined_before, int& left, int& deleted, int& edges) {
      Mesh m;
      reserve_mesh(m, small_limits());
      build_grid_mesh(s, 1, m);
      joined_before = faces_joining_layers(m, 0.05);
      CurtainRun r = remove_curtains(s, p);
      left = faces_joining_layers(r.mesh, 0.05);
      deleted = r.stats.faces_deleted;
      edges = r.stats.curtain_edges;
      EXPECT_EQ(check_manifold(r.mesh).bad_edges, 0);
    };
    int jb1, l1, d1, e1, jb2, l2, d2, e2, jb3, l3, d3, e3, jb4, l4, d4, e4;
    row(test_support::plane_with_bar(), jb1, l1, d1, e1);
    row(test_support::two_bars(), jb2, l2, d2, e2);
    row(test_support::bar_to_border(), jb3, l3, d3, e3);
    row(test_support::steep_ramp(), jb4, l4, d4, e4);
    std::printf("%-26s | %3d/%3d %4d | %3d/%3d %4d | %3d/%3d %4d | %4d %4d\n", v.name, l1, jb1, d1, l2, jb2, d2, l3,
                jb3, d3, e4, d4);
    if (v.test == CurtainTest::Step) {
      EXPECT_EQ(l1 + l2 + l3, 0) << v.name << ": curtain faces left";
      EXPECT_EQ(e4, 0) << v.name << ": ramp edges removed";
    }
  }
}

// The step test on one line of depth, as the 5x5 median left it in a synth
// recording; `at` is the edge's first pixel, `to` its last.
bool step_on_line(std::initializer_list<std::uint16_t> line, bool vertical, int at, int to,
                  const CurtainParams& params = {}) {
  const int n = static_cast<int>(line.size());
  DepthImage depth(vertical ? 1 : n, vertical ? n : 1);
  int i = 0;
  for (std::uint16_t z : line) {
    (vertical ? depth.at(0, i) : depth.at(i, 0)) = z;
    ++i;
  }
  auto pixel = [&](int k) {
    const float at_k = static_cast<float>(k);
    return vertical ? OpenMesh::Vec2f(0.f, at_k) : OpenMesh::Vec2f(at_k, 0.f);
  };
  CurtainRemover remover(small_limits());
  return remover.is_step(depth.view(), pixel(at), pixel(to), params);
}

TEST(CurtainStep, AOnePixelJumpFromAForearmToTheUpperArmItCrossesIsAStep) {
  // both-arms seed 2, column 345, rows 170-189: the left upper arm slopes
  // toward the camera (11-15 mm a pixel) down to row 180, then the forearm in
  // front of it, flat at 1.96 m. The mesh's edge runs from row 182 to row
  // 179: 60 mm over 3 pixels, 40 of them between rows 180 and 181.
  const std::initializer_list<std::uint16_t> column = {2107, 2092, 2092, 2092, 2077, 2071, 2065,
                                                       2051, 2036, 2020, 2006, 1966, 1960, 1959,
                                                       1956, 1954, 1952, 1954, 1954, 1956};
  EXPECT_TRUE(step_on_line(column, true, 12, 9));
  EXPECT_TRUE(step_on_line(column, true, 9, 12)) << "either direction";
  CurtainParams whole_edge;
  whole_edge.pixel_jump = false;
  EXPECT_FALSE(step_on_line(column, true, 12, 9, whole_edge))
      << "the whole-edge test alone reads it as a ramp: 60 mm < 2 x 14 mm x 3 pixels";
}

TEST(CurtainStep, AJumpWhoseNearSideSlopesStaysSurface) {
  // side-step seed 5, row 178, columns 336-357: the torso's flank turning
  // away (6-17 mm a pixel) up to 2.200 m, then the far upper arm behind it,
  // flat at 2.27 m. The edge from column 352 to 348 fails the whole-edge test
  // (69 mm < 2 x 10 mm x 4 pixels); its jump between columns 348 and 349, 49
  // mm, is over the 30-mm minimum and twice the steeper side's slope, so only
  // the near side's slope keeps it surface.
  const std::initializer_list<std::uint16_t> row = {2107, 2109, 2114, 2121, 2128, 2132, 2136, 2144,
                                                    2150, 2156, 2166, 2183, 2200, 2249, 2264, 2268,
                                                    2269, 2269, 2270, 2274, 2274, 2274};
  EXPECT_FALSE(step_on_line(row, false, 16, 12));
  EXPECT_FALSE(step_on_line(row, false, 12, 16));
}

TEST(Curtain, RejectsAMeshOverItsLimits) {
  Limits tiny = small_limits();
  tiny.max_samples = 10;
  tiny.max_contour_points = 0;
  tiny.max_holes = 0;
  tiny.max_triangles = 10;
  CurtainRemover remover(tiny);
  const auto scene = test_support::plane_with_bar();
  Mesh mesh;
  build_grid_mesh(scene, 1, mesh);
  auto r = remover.run(mesh, scene.depth.view(), {});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::LimitExceeded);
  EXPECT_NE(r.error().message.find("core.limits."), std::string::npos) << r.error().message;
}

TEST(OcclusionStages, WarmRunAllocatesOnlyInsideOpenMesh) {
  const Limits limits = small_limits();
  CurtainRemover remover(limits);
  BridgeBuilder bridge(limits);
  CollapsedAreaRepair repair(limits);
  const auto scene = test_support::bar_to_border();
  Mesh mesh;
  reserve_mesh(mesh, limits);
  long curtain_allocs = 0, bridge_allocs = 0, repair_allocs = 0, detect_allocs = 0;
  int faces_deleted = 0;
  for (int round = 0; round < 2; ++round) {
    build_grid_mesh(scene, 1, mesh);
    // Detection alone (a parameter set that finds nothing to delete: the
    // steep-ramp case) must not allocate at all.
    CurtainParams none;
    none.min_step_mm = 1e9;
    reset_allocations();
    auto d = remover.run(mesh, scene.depth.view(), none);
    detect_allocs = allocations();
    ASSERT_TRUE(d);
    ASSERT_EQ(d->curtain_edges, 0);

    reset_allocations();
    auto c = remover.run(mesh, scene.depth.view(), {});
    curtain_allocs = allocations();
    reset_allocations();
    auto b = bridge.run(mesh, remover.marks(), {});
    bridge_allocs = allocations();
    reset_allocations();
    auto r = repair.run(mesh, remover.marks(), {});
    repair_allocs = allocations();
    ASSERT_TRUE(c && b && r);
    faces_deleted = c->faces_deleted;
    if (round == 1)
      std::printf("warm run allocations: detection %ld, curtain %ld (%d faces deleted), bridge %ld, repair %ld\n",
                  detect_allocs, curtain_allocs, c->faces_deleted, bridge_allocs, repair_allocs);
  }
#ifndef NDEBUG
  GTEST_SKIP() << "built without NDEBUG: OpenMesh's property accessors assert() on a std::string of the type "
                  "name, one allocation per access; build with CXXFLAGS=-DNDEBUG to measure";
#endif
  EXPECT_EQ(detect_allocs, 0) << "F, Otsu, step test and occluder labelling allocate nothing";
  // OpenMesh's delete_face builds small temporary vectors (measured ~7 per
  // face); bounded by the faces deleted, freed at once.
  EXPECT_LE(curtain_allocs, 8L * faces_deleted);
  EXPECT_EQ(bridge_allocs, 0) << "bridge faces reuse OpenMesh's add_face buffers when warm";
  EXPECT_EQ(repair_allocs, 0);
}

}  // namespace
}  // namespace boothscan::core
