#include "core/column_prior.h"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <vector>

namespace boothscan::core {
namespace {

constexpr int kW = 64, kH = 96;

// A seen depth image: the body at body_mm(row) in every column, with an arm
// at arm_mm over rows [arm_top, arm_bottom).
struct Scene {
  std::vector<std::uint16_t> depth = std::vector<std::uint16_t>(static_cast<std::size_t>(kW) * kH, 0);
  DepthView view() const { return {depth.data(), kW, kH, static_cast<std::ptrdiff_t>(kW * sizeof(std::uint16_t))}; }
  std::uint16_t& at(int x, int y) { return depth[static_cast<std::size_t>(y) * kW + x]; }
};

Scene arm_across(int arm_top, int arm_bottom, std::uint16_t arm_mm) {
  Scene s;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      s.at(x, y) = y >= arm_top && y < arm_bottom ? arm_mm : static_cast<std::uint16_t>(2000 + 5 * y);  // 5 mm a row
  return s;
}

Intrinsics intrinsics() {
  Intrinsics k;
  k.fx = k.fy = 100;
  k.cx = (kW - 1) / 2.0;
  k.cy = (kH - 1) / 2.0;
  k.width = kW;
  k.height = kH;
  return k;
}

// A vertex of `kind` at pixel (u, v), depth z_mm.
Mesh::VertexHandle add_at(Mesh& mesh, const Intrinsics& k, double u, double v, double z_mm, VertexKind kind) {
  const double z = z_mm * 1e-3;
  const auto vh = mesh.add_vertex({(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z});
  mesh.data(vh).kind = kind;
  mesh.data(vh).pixel = {static_cast<float>(u), static_cast<float>(v)};
  return vh;
}

// One filled vertex at pixel (20, 50), depth z_mm, through the prior: its
// stats, its depth after (mm) and the pixel it projects to.
struct Outcome {
  ColumnPriorStats stats;
  double z_mm = 0;
  std::array<int, 2> pixel{};
};

Outcome run_one(const Scene& scene, double z_mm, const ColumnPriorParams& params = {}) {
  const Intrinsics k = intrinsics();
  Mesh mesh;
  const auto v = add_at(mesh, k, 20, 50, z_mm, VertexKind::Filled);
  auto stats = apply_column_prior(mesh, scene.view(), k, params);
  EXPECT_TRUE(stats) << stats.error().message;
  const Mesh::Point p = mesh.point(v);
  return {stats.value_or(ColumnPriorStats{}), p[2] * 1000, k.nearest_pixel(p[0], p[1], p[2])};
}

TEST(ColumnPrior, AFilledVertexTakesTheDepthBetweenTheSurfaceAboveAndBelowTheArm) {
  // The membrane left it some 290 mm in front of the body, 60 mm behind the arm.
  const Outcome o = run_one(arm_across(40, 60, 1900), 1960);
  EXPECT_EQ(o.stats.filled_vertices, 1);
  EXPECT_EQ(o.stats.moved, 1);
  // Row 39 is 11 rows up (the median of 39, 38, 37: 2190 mm), row 60 is 10
  // down (60, 61, 62: 2305 mm); the surface is linear in the row, and so is
  // the interpolation: the body's own depth at row 50 within the medians'
  // 1-row offset, 2250 +- 5 mm.
  EXPECT_NEAR(o.z_mm, 2250.0, 5.0);
  // It moved along its ray: the same pixel.
  EXPECT_EQ(o.pixel[0], 20);
  EXPECT_EQ(o.pixel[1], 50);
}

TEST(ColumnPrior, PassesOverPixelsTheSensorLostAtTheArmsEdge) {
  Scene scene = arm_across(40, 60, 1900);
  for (int x = 0; x < kW; ++x) scene.at(x, 39) = scene.at(x, 38) = scene.at(x, 60) = 0;  // edge loss
  const Outcome o = run_one(scene, 1960);
  EXPECT_EQ(o.stats.moved, 1);
  EXPECT_NEAR(o.z_mm, 2250.0, 10.0);
}

TEST(ColumnPrior, AVertexWithNoSurfaceOnOneSideKeepsTheMembranesDepth) {
  // Below the arm: nothing for 4 rows (the arm at the body's lower end, or
  // the sensor lost more than max_missing_px).
  Scene scene = arm_across(40, 60, 1900);
  for (int y = 60; y < 64; ++y)
    for (int x = 0; x < kW; ++x) scene.at(x, y) = 0;
  Outcome o = run_one(scene, 1960);
  EXPECT_EQ(o.stats.moved, 0);
  EXPECT_DOUBLE_EQ(o.z_mm, 1960.0);
  // Within max_missing_px the same gap is passed over.
  ColumnPriorParams params;
  params.max_missing_px = 4;
  o = run_one(scene, 1960, params);
  EXPECT_EQ(o.stats.moved, 1);
}

TEST(ColumnPrior, AnArmLongerThanTheReachLeavesTheVertexAlone) {
  const Scene scene = arm_across(10, 90, 1900);  // 41 rows up and 40 down from row 50
  ColumnPriorParams params;
  params.reach_px = 40;
  Outcome o = run_one(scene, 1960, params);
  EXPECT_EQ(o.stats.moved, 0);
  EXPECT_DOUBLE_EQ(o.z_mm, 1960.0);
  params.reach_px = 41;
  o = run_one(scene, 1960, params);
  EXPECT_EQ(o.stats.moved, 1);
}

TEST(ColumnPrior, AVertexAtTheArmsOwnDepthStaysThere) {
  // The fill decides which layer a vertex is on; the prior only refines it.
  // A vertex within layer_gap_mm of the arm counts the arm as its surface,
  // on both sides, and keeps the arm's depth.
  const Outcome o = run_one(arm_across(40, 60, 1900), 1900);
  EXPECT_NEAR(o.z_mm, 1900.0, 1e-6);
}

TEST(ColumnPrior, OnlyFilledVerticesMoveAndDisabledMovesNone) {
  const Scene scene = arm_across(40, 60, 1900);
  const Intrinsics k = intrinsics();
  Mesh mesh;
  const auto seen = add_at(mesh, k, 20, 50, 1960, VertexKind::Sample);
  const auto outline = add_at(mesh, k, 21, 50, 1960, VertexKind::Silhouette);
  const auto filled = add_at(mesh, k, 22, 50, 1960, VertexKind::Filled);
  ColumnPriorParams params;
  params.enabled = false;
  auto stats = apply_column_prior(mesh, scene.view(), k, params);
  ASSERT_TRUE(stats);
  EXPECT_EQ(stats->filled_vertices, 1);
  EXPECT_EQ(stats->moved, 0);
  EXPECT_DOUBLE_EQ(mesh.point(filled)[2], 1.960);
  stats = apply_column_prior(mesh, scene.view(), k, {});
  ASSERT_TRUE(stats);
  EXPECT_EQ(stats->moved, 1);
  EXPECT_DOUBLE_EQ(mesh.point(seen)[2], 1.960);
  EXPECT_DOUBLE_EQ(mesh.point(outline)[2], 1.960);
  EXPECT_GT(mesh.point(filled)[2], 2.2);
}

TEST(ColumnPrior, RefusesParametersOutOfRangeAndInvalidIntrinsics) {
  const Scene scene = arm_across(40, 60, 1900);
  Mesh mesh;
  ColumnPriorParams params;
  params.median_px = 6;
  auto r = apply_column_prior(mesh, scene.view(), intrinsics(), params);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::InvalidInput);
  EXPECT_NE(r.error().message.find("median_px"), std::string::npos);
  r = apply_column_prior(mesh, scene.view(), Intrinsics{}, {});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("intrinsics"), std::string::npos);
}

}  // namespace
}  // namespace boothscan::core
