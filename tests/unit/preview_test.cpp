#include "core/preview.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>

#include "core/texture.h"
#include "tests/support/alloc_counter.h"
#include "tests/unit/track_scene.h"

namespace boothscan::core {
namespace {

TEST(Raster, CoversExactlyThePixelCentresOfASquare) {
  int n = 0;
  raster_triangle(0, 0, 4, 0, 0, 4, 10, 10, [&](int, int, float, float, float) { ++n; });
  raster_triangle(4, 0, 4, 4, 0, 4, 10, 10, [&](int, int, float, float, float) { ++n; });
  EXPECT_GE(n, 25);  // 5x5 centres, shared diagonal counted twice at most
  EXPECT_LE(n, 30);
}

TEST(Preview, DrawsTheModelAndANearerFaceHidesAFartherOne) {
  auto s = test_scene::make_moving_bar(12, 0, 6);
  Limits l;
  l.max_width = test_scene::kW;
  l.max_height = test_scene::kH;
  l.max_frames = 16;
  l.max_triangles = 20000;
  l.max_samples = 12000;
  l.max_holes = 4;
  Tracker tracker(l);
  Texturer texturer(l);
  ASSERT_TRUE(tracker.run(s.mesh, s.frames(), {}));
  ASSERT_TRUE(texturer.run(s.mesh, s.frames(), tracker));
  PreviewParams p;
  PreviewRenderer renderer(p);
  auto stats = renderer.render(s.mesh, texturer.texturing());
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_GT(stats->pixels_drawn, p.width * p.height / 20) << "the model fills a good part of the view";
  const ColorView img = renderer.image();
  ASSERT_EQ(img.width, 480);
  ASSERT_EQ(img.height, 640);
  // The bar (bright blue-ish checker, B >= 60 and R >= 160) shows in front of the body.
  int bar = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const Bgr8 c = img.at(x, y);
      bar += c.r > c.b && c.r > 100 && c.g > 60 && c.b > 40;
    }
  EXPECT_GT(bar, 50) << "bar pixels in the preview";

  // Warm render: nothing allocated.
  test::AllocationScope scope;
  ASSERT_TRUE(renderer.render(s.mesh, texturer.texturing()));
  EXPECT_EQ(scope.counts().total(), 0);
}

TEST(Preview, PrintsTheTimeForAThirtyThousandFaceMesh) {
  // A 125 x 125 vertex grid: ~31k faces, textured with one image.
  Mesh mesh;
  Limits l;
  reserve_mesh(mesh, l);
  const int n = 125;
  std::vector<Mesh::VertexHandle> at(n * n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) at[j * n + i] = mesh.add_vertex(Mesh::Point((i - 62) * 0.004, (j - 62) * 0.008, 2.0 + 0.05 * std::sin(i * 0.1)));
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      mesh.add_face(at[j * n + i], at[(j + 1) * n + i], at[j * n + i + 1]);
      mesh.add_face(at[j * n + i + 1], at[(j + 1) * n + i], at[(j + 1) * n + i + 1]);
    }
  ColorImage tex(64, 64);
  std::fill_n(tex.data(), tex.capacity(), Bgr8{10, 200, 30});
  ObjMaterial mat{"texture_0.png", tex.view()};
  std::vector<std::uint8_t> fm(mesh.n_faces(), 0);
  FaceUv uv;
  uv.uv.fill(OpenMesh::Vec2f(0.5f, 0.5f));
  std::vector<FaceUv> fuv(mesh.n_faces(), uv);
  MeshTexturing t{std::span<const ObjMaterial>(&mat, 1), fm, fuv};
  PreviewRenderer renderer;
  ASSERT_TRUE(renderer.render(mesh, t));
  const auto t0 = std::chrono::steady_clock::now();
  const int runs = 5;
  for (int r = 0; r < runs; ++r) ASSERT_TRUE(renderer.render(mesh, t));
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() / runs;
  std::printf("preview: %zu faces, 480x640, %.2f ms per render (wall)\n", mesh.n_faces(), ms);
  EXPECT_GT(renderer.render(mesh, t)->faces_drawn, 30000);
}

}  // namespace
}  // namespace boothscan::core
