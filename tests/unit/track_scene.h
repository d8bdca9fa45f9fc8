// tests/unit/track_scene.h — a small moving-occluder sequence shared by the
// track and texture unit tests (defined in track_test.cpp).
#pragma once

#include <cstdint>
#include <vector>

#include "core/frame.h"
#include "core/mesh.h"
#include "core/track.h"

namespace boothscan::core::test_scene {

inline constexpr int kW = 160, kH = 120, kBodyX0 = 40, kBarW = 16, kBarY0 = 45, kBarH = 30;

struct MovingBar {
  Intrinsics intrinsics;
  std::vector<ColorImage> colors;
  std::vector<DepthImage> depths;
  std::vector<ColorView> color_views;
  std::vector<DepthView> depth_views;
  Mesh mesh;
  int onset = -1;   // first frame where the bar overlaps the body
  int bar_x0 = 0;   // bar's left column in the capture frame
  FrameSequence frames() const;
};

// Variations of the scene (the defaults give the plain moving bar).
struct SceneLook {
  std::uint16_t bar_depth_mm = 1800;
  bool plain_bar = false;  // one colour instead of a checker
  // Body columns [recess_x0, recess_x1) (capture-frame coordinates), rows of
  // the bar: the body lies recess_mm deep there in every frame, and the mesh
  // has no hidden face there (the surface behind the part only).
  int recess_x0 = 0, recess_x1 = 0;
  std::uint16_t recess_mm = 2000;
  // The body drifts this much further per frame (px, toward +x in later
  // frames; 0 in the capture frame), its colour averaged over each pixel's
  // width as a camera sees it: a fraction of a pixel puts the check's edges
  // between pixel centres.
  double body_drift_px = 0;
  // The depth the mesh's hidden layer (the filled patch) is lifted to; the
  // body itself lies at 2000 mm.
  std::uint16_t patch_mm = 2000;
};

MovingBar make_moving_bar(int frames, int sway_px, int bar_step_px, const SceneLook& look = {});

}  // namespace boothscan::core::test_scene
