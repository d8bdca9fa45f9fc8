#include "tests/support/baselines.h"

#include <gtest/gtest.h>

#include "core/metrics.h"

namespace boothscan::test {
namespace {

using namespace boothscan::core;

// A body plane at 2.0 m with a bar (an "arm") at 1.7 m in front of it.
struct BarScene {
  static constexpr int W = 60, H = 40;
  Intrinsics k{60, 60, 29.5, 19.5, W, H};
  DepthImage depth{W, H}, hidden{W, H};
  GreyImage labels{W, H}, hidden_labels{W, H};
  BarScene() {
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const bool bar = y >= 15 && y < 25 && x >= 5 && x < 55;
        depth.at(x, y) = bar ? 1700 : 2000;
        labels.at(x, y) = bar ? 7 : 1;
        hidden.at(x, y) = 2000;
        hidden_labels.at(x, y) = 1;
      }
  }
  GroundTruth truth() const { return {k, depth.view(), labels.view(), hidden.view(), hidden_labels.view(), 1ull << 7}; }
};

TEST(Baselines, FullGridLeavesCurtainsThatTheShadowAngleRuleRemoves) {
  BarScene scene;
  Mesh grid, shadow;
  mesh_full_grid(scene.depth.view(), scene.k, grid);
  mesh_shadow_angle(scene.depth.view(), scene.k, shadow);
  auto grid_q = evaluate_mesh(grid, scene.truth());
  auto shadow_q = evaluate_mesh(shadow, scene.truth());
  ASSERT_TRUE(grid_q && shadow_q);
  EXPECT_EQ(grid.n_faces(), 2u * (BarScene::W - 1) * (BarScene::H - 1));
  EXPECT_GT(grid_q->curtain_residue, 0.01) << "a grid mesh joins the bar to the plane";
  EXPECT_LT(shadow_q->curtain_residue, grid_q->curtain_residue);
  EXPECT_EQ(grid_q->validity.back_facing_faces, 0);
  EXPECT_LT(grid_q->hidden_completeness, 0.2) << "neither fills the plane behind the bar";
}

}  // namespace
}  // namespace boothscan::test
