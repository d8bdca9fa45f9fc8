#include "core/curtain.h"

#include <gtest/gtest.h>

#include <cstdio>

#include "tests/support/test_meshes.h"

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

TEST(Curtain, Debug) {
  Limits limits = small_limits();
  for (auto scene : {test_support::plane_with_bar(), test_support::steep_ramp(), test_support::two_bars(),
                     test_support::bar_to_border()}) {
    for (auto removal : {CurtainRemoval::FarVertex, CurtainRemoval::Faces})
      for (auto test : {CurtainTest::Otsu, CurtainTest::OtsuAndStep, CurtainTest::Step}) {
        Mesh mesh;
        reserve_mesh(mesh, limits);
        build_grid_mesh(scene, 1, mesh);
        const int joined = faces_joining_layers(mesh, 0.05);
        CurtainRemover remover(limits);
        CurtainParams params;
        params.removal = removal;
        params.test = test;
        auto stats = remover.run(mesh, scene.depth.view(), params);
        ASSERT_TRUE(stats) << stats.error().message;
        auto m = check_manifold(mesh);
        std::printf("rem %d test %d: pos %d thr %.3f cand %d ramp %d curtain %d vdel %d fdel %d occ %d joined %d->%d  complex %d flipped %d\n",
                    int(removal), int(test), stats->positive_edges, stats->threshold_f, stats->candidate_edges,
                    stats->ramp_edges, stats->curtain_edges, stats->vertices_deleted, stats->faces_deleted,
                    stats->occluders, joined, faces_joining_layers(mesh, 0.05), m.complex_vertices, m.flipped_faces);
      }
  }
}

}  // namespace
}  // namespace boothscan::core
