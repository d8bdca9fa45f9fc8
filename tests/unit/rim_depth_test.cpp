#include "core/rim_depth.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace boothscan::core {
namespace {

Intrinsics camera() {
  Intrinsics k;
  k.fx = k.fy = 300;
  k.cx = k.cy = 20;
  k.width = k.height = 40;
  return k;
}

// An unfiltered depth image of a flat surface `mm` away.
DepthImage flat_raw(std::uint16_t mm) {
  DepthImage raw(camera().width, camera().height);
  for (int y = 0; y < raw.height(); ++y)
    for (int x = 0; x < raw.width(); ++x) raw.at(x, y) = mm;
  return raw;
}

// A vertex on the ray of pixel (u, v) at depth z_m.
Mesh::VertexHandle add_at(Mesh& mesh, double u, double v, double z_m, VertexKind kind, std::uint8_t occluder = 0) {
  const Intrinsics k = camera();
  const auto vh = mesh.add_vertex(Mesh::Point((u - k.cx) * z_m / k.fx, (v - k.cy) * z_m / k.fy, z_m));
  mesh.data(vh).pixel = OpenMesh::Vec2f(static_cast<float>(u), static_cast<float>(v));
  mesh.data(vh).kind = kind;
  mesh.data(vh).occluder = occluder;
  return vh;
}

// Where the vertex now projects, and its depth.
void expect_on_ray(const Mesh& mesh, Mesh::VertexHandle v, double u, double w, double z_m) {
  const Intrinsics k = camera();
  const Mesh::Point p = mesh.point(v);
  EXPECT_NEAR(p[2], z_m, 1e-9);
  EXPECT_NEAR(k.fx * p[0] / p[2] + k.cx, u, 1e-9);
  EXPECT_NEAR(k.fy * p[1] / p[2] + k.cy, w, 1e-9);
}

TEST(RimDepth, ASilhouetteVertexTakesTheDeepestReadingWithinAPixelAndTheStep) {
  // The median read the rim 20 mm near; around it the sensor saw 2000 mm,
  // 2015 mm one pixel out (the surface turning away), 2060 mm diagonally
  // (another surface, beyond the 40-mm step) and 2030 mm two pixels out
  // (beyond the radius).
  DepthImage raw = flat_raw(2000);
  raw.at(11, 10) = 2015;
  raw.at(9, 9) = 2060;
  raw.at(12, 10) = 2030;
  Mesh mesh;
  const auto v = add_at(mesh, 10, 10, 1.980, VertexKind::Silhouette);
  const std::vector<Mesh::VertexHandle> loop{v};
  EXPECT_EQ(deepen_rim(mesh, loop, raw.view(), camera(), RimDepthParams{}), 1);
  expect_on_ray(mesh, v, 10, 10, 2.015);
}

TEST(RimDepth, AVertexIsNeverMovedNearer) {
  const DepthImage raw = flat_raw(2000);
  Mesh mesh;
  const auto v = add_at(mesh, 10, 10, 2.030, VertexKind::Silhouette);
  const std::vector<Mesh::VertexHandle> loop{v};
  EXPECT_EQ(deepen_rim(mesh, loop, raw.view(), camera(), RimDepthParams{}), 0);
  expect_on_ray(mesh, v, 10, 10, 2.030);
}

TEST(RimDepth, OnlySeenSilhouetteVerticesOfTheLoopMove) {
  const DepthImage raw = flat_raw(2000);
  Mesh mesh;
  const auto rim = add_at(mesh, 10, 10, 1.980, VertexKind::Silhouette);
  const auto sample = add_at(mesh, 14, 10, 1.980, VertexKind::Sample);
  const auto filled = add_at(mesh, 18, 10, 1.980, VertexKind::Filled);
  const auto on_occluder = add_at(mesh, 22, 10, 1.980, VertexKind::Silhouette, 1);
  const auto not_on_loop = add_at(mesh, 26, 10, 1.980, VertexKind::Silhouette);
  const std::vector<Mesh::VertexHandle> loop{rim, sample, filled, on_occluder};
  EXPECT_EQ(deepen_rim(mesh, loop, raw.view(), camera(), RimDepthParams{}), 1);
  EXPECT_NEAR(mesh.point(rim)[2], 2.000, 1e-9);
  for (auto v : {sample, filled, on_occluder, not_on_loop}) EXPECT_NEAR(mesh.point(v)[2], 1.980, 1e-9);
}

TEST(RimDepth, RadiusZeroReadsTheVertexsOwnPixel) {
  // The vertex sits on the pixel its depth came from, (10, 10); its contour
  // point (the pixel trait) is half a pixel out and is not what is read.
  DepthImage raw = flat_raw(2000);
  raw.at(10, 10) = 1990;
  raw.at(11, 10) = 2020;
  Mesh mesh;
  const auto v = add_at(mesh, 10, 10, 1.980, VertexKind::Silhouette);
  mesh.data(v).pixel = OpenMesh::Vec2f(10.6f, 10.f);
  const std::vector<Mesh::VertexHandle> loop{v};
  RimDepthParams params;
  params.radius_px = 0;
  EXPECT_EQ(deepen_rim(mesh, loop, raw.view(), camera(), params), 1);
  expect_on_ray(mesh, v, 10, 10, 1.990);
}

TEST(RimDepth, NothingMovesWhenOffOrWithoutAReading) {
  const DepthImage raw = flat_raw(2000);
  Mesh mesh;
  const auto v = add_at(mesh, 10, 10, 1.980, VertexKind::Silhouette);
  const auto at_border = add_at(mesh, 0, 0, 1.980, VertexKind::Silhouette);
  const std::vector<Mesh::VertexHandle> loop{v, at_border};
  RimDepthParams off;
  off.enabled = false;
  EXPECT_EQ(deepen_rim(mesh, loop, raw.view(), camera(), off), 0);
  EXPECT_EQ(deepen_rim(mesh, loop, DepthView{}, camera(), RimDepthParams{}), 0);
  EXPECT_EQ(deepen_rim(mesh, loop, raw.view(), Intrinsics{}, RimDepthParams{}), 0);
  EXPECT_NEAR(mesh.point(v)[2], 1.980, 1e-9);
  // No reading within the step (the sensor lost the pixels around it).
  DepthImage lost = flat_raw(0);
  lost.at(30, 30) = 2000;
  EXPECT_EQ(deepen_rim(mesh, loop, lost.view(), camera(), RimDepthParams{}), 0);
  EXPECT_NEAR(mesh.point(v)[2], 1.980, 1e-9);
  // The image's corner is read within the image only.
  EXPECT_EQ(deepen_rim(mesh, std::vector<Mesh::VertexHandle>{at_border}, raw.view(), camera(), RimDepthParams{}), 1);
  expect_on_ray(mesh, at_border, 0, 0, 2.000);
}

}  // namespace
}  // namespace boothscan::core
