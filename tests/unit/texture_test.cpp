#include "core/texture.h"

#include <gtest/gtest.h>

#include "tests/unit/track_scene.h"

namespace boothscan::core {
namespace {

Limits scene_limits() {
  Limits l;
  l.max_width = test_scene::kW;
  l.max_height = test_scene::kH;
  l.max_frames = 16;
  l.max_triangles = 20000;
  l.max_samples = 12000;
  l.max_holes = 4;
  return l;
}

void expect_valid(const Mesh& mesh, const MeshTexturing& t) {
  ASSERT_GE(t.face_material.size(), mesh.n_faces());
  for (auto fh : mesh.faces()) {
    const auto fi = static_cast<std::size_t>(fh.idx());
    ASSERT_LT(t.face_material[fi], t.materials.size());
    EXPECT_FALSE(t.materials[t.face_material[fi]].texture.empty());
    for (const auto& uv : t.face_uv[fi].uv) {
      EXPECT_GE(uv[0], 0.f);
      EXPECT_LE(uv[0], 1.f);
      EXPECT_GE(uv[1], 0.f);
      EXPECT_LE(uv[1], 1.f);
    }
  }
}

TEST(Texture, VisibleFacesUseTheCaptureFrameAndRecoveredOnesTheirSourceFrame) {
  auto s = test_scene::make_moving_bar(12, 0, 6);
  Tracker tracker(scene_limits());
  Texturer texturer(scene_limits());
  ASSERT_TRUE(tracker.run(s.mesh, s.frames(), {}));
  auto stats = texturer.run(s.mesh, s.frames(), tracker);
  ASSERT_TRUE(stats) << stats.error().message;
  const MeshTexturing t = texturer.texturing();
  expect_valid(s.mesh, t);
  EXPECT_EQ(texturer.material_frame(0), 11);
  EXPECT_EQ(t.materials[0].texture_file, "texture_0.png");
  EXPECT_GE(stats->materials, 2);
  for (auto fh : s.mesh.faces()) {
    const auto fi = static_cast<std::size_t>(fh.idx());
    const int frame = texturer.material_frame(t.face_material[fi]);
    if (s.mesh.data(fh).hole == 0) {
      EXPECT_EQ(t.face_material[fi], 0);
      const auto vh = *s.mesh.fv_range(fh).begin();
      const auto px = s.mesh.data(vh).pixel;
      const auto uv = pixel_to_uv(px[0], px[1], test_scene::kW, test_scene::kH);
      EXPECT_NEAR(t.face_uv[fi].uv[0][0], uv[0], 1e-4);
      EXPECT_NEAR(t.face_uv[fi].uv[0][1], uv[1], 1e-4);
    } else {
      EXPECT_EQ(frame, tracker.face_frame()[fi]);
    }
  }
}

TEST(Texture, UnseenFacesTakeBodyColourNeverTheOccluders) {
  auto s = test_scene::make_moving_bar(12, 0, 6);
  FrameSequence f = s.frames();
  f.colors = f.colors.subspan(f.colors.size() - 1);
  f.depths = f.depths.subspan(f.depths.size() - 1);
  f.capture_index = 0;
  Tracker tracker(scene_limits());
  Texturer texturer(scene_limits());
  ASSERT_TRUE(tracker.run(s.mesh, f, {}));
  auto stats = texturer.run(s.mesh, f, tracker);
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_GT(stats->unseen_faces, 0);
  EXPECT_EQ(stats->unseen_unresolved, 0);
  const MeshTexturing t = texturer.texturing();
  expect_valid(s.mesh, t);
  const ColorView cap = s.color_views.back();
  for (auto fh : s.mesh.faces()) {
    if (s.mesh.data(fh).hole == 0) continue;
    const auto& uv = texturer.texturing().face_uv[static_cast<std::size_t>(fh.idx())].uv[0];
    const int x = static_cast<int>(uv[0] * cap.width), y = static_cast<int>((1 - uv[1]) * cap.height);
    EXPECT_TRUE(x < s.bar_x0 - 2 || x > s.bar_x0 + test_scene::kBarW + 1 || y < test_scene::kBarY0 - 2 ||
                y > test_scene::kBarY0 + test_scene::kBarH + 1)
        << "unseen face points at " << x << "," << y << " on the bar";
  }
}

TEST(Texture, MissingCaptureColourGivesAGreyPlaceholder) {
  auto s = test_scene::make_moving_bar(12, 0, 6);
  std::vector<ColorView> colors = s.color_views;
  colors.back() = ColorView{};
  FrameSequence f = s.frames();
  f.colors = colors;
  Tracker tracker(scene_limits());
  Texturer texturer(scene_limits());
  auto ts = tracker.run(s.mesh, f, {});
  ASSERT_TRUE(ts);
  EXPECT_TRUE(ts->warnings & kTrackNoCaptureColor);
  auto stats = texturer.run(s.mesh, f, tracker);
  ASSERT_TRUE(stats);
  EXPECT_TRUE(stats->capture_color_missing);
  expect_valid(s.mesh, texturer.texturing());
}

}  // namespace
}  // namespace boothscan::core
