// Bad input to the whole pipeline: each a clear error or a documented result,
// never a crash.
#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "core/reconstructor.h"
#include "tools/synth/synth.h"

namespace boothscan::core {
namespace {

struct Input {
  Intrinsics k{300, 300, 79.5, 59.5, 160, 120};
  DepthImage depth{160, 120};
  CaptureView view() const {
    CaptureView c;
    c.depth_intrinsics = k;
    c.color_intrinsics = k;
    c.depth_mm = depth.view();
    return c;
  }
};

Limits small_limits() {
  Limits l;
  l.max_width = 320;
  l.max_height = 240;
  l.max_samples = 8000;
  l.max_contour_points = 4000;
  l.max_triangles = 30000;
  l.max_loop_vertices = 400;
  return l;
}

void expect_error(const Result<ScanModel>& r, Errc code, const std::string& needle) {
  ASSERT_FALSE(r) << "expected an error mentioning '" << needle << "'";
  EXPECT_EQ(r.error().code, code) << r.error().message;
  EXPECT_NE(r.error().message.find(needle), std::string::npos) << r.error().message;
}

TEST(ReconstructorInput, AllZeroDepthSaysNoPersonFound) {
  Reconstructor r(small_limits());
  Input in;
  expect_error(r.run(in.view()), Errc::InvalidInput, "no person");
}

TEST(ReconstructorInput, OnlyFarBackgroundSaysNoPersonFound) {
  Reconstructor r(small_limits());
  Input in;
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) in.depth.at(x, y) = 3900;
  expect_error(r.run(in.view()), Errc::InvalidInput, "no person");
}

TEST(ReconstructorInput, NanOrZeroIntrinsicsAreRejected) {
  Reconstructor r(small_limits());
  Input in;
  in.k.fx = std::numeric_limits<double>::quiet_NaN();
  expect_error(r.run(in.view()), Errc::InvalidInput, "intrinsics");
  in.k.fx = 0;
  expect_error(r.run(in.view()), Errc::InvalidInput, "intrinsics");
}

TEST(ReconstructorInput, OnePixelImageIsTooSmall) {
  Reconstructor r(small_limits());
  Input in;
  in.k = {1, 1, 0, 0, 1, 1};
  in.depth.allocate(1, 1);
  in.depth.at(0, 0) = 1500;
  expect_error(r.run(in.view()), Errc::InvalidInput, "too small");
}

TEST(ReconstructorInput, ImageOverTheLimitNamesTheConfigKey) {
  Reconstructor r(small_limits());
  Input in;
  in.k = {300, 300, 200, 120, 400, 240};
  in.depth.allocate(400, 240);
  expect_error(r.run(in.view()), Errc::LimitExceeded, "core.limits.max_width");
}

TEST(ReconstructorInput, SizeDisagreeingWithIntrinsicsNamesBoth) {
  Reconstructor r(small_limits());
  Input in;
  in.k.width = 170;
  expect_error(r.run(in.view()), Errc::InvalidInput, "160x120");
}

TEST(ReconstructorInput, WriteWithoutASuccessfulRunIsRefused) {
  Reconstructor r(small_limits());
  auto written = r.write("/nonexistent");
  ASSERT_FALSE(written);
  EXPECT_EQ(written.error().code, Errc::InvalidInput);
}

// The capture of a rendered sequence's last frame (its depth and colour);
// the caller points capture.colors at `color` once the object is in place.
struct LastFrame {
  CaptureView capture;
  ColorView color;
};
LastFrame last_frame_of(const synth::SynthOutput& out) {
  LastFrame f;
  f.capture.depth_intrinsics = f.capture.color_intrinsics = out.intrinsics;
  f.capture.depth_mm = out.frames.back().depth_mm.view();
  f.color = out.frames.back().color.view();
  return f;
}

TEST(ReconstructorInput, SynthPersonIsModelledWithCameraFacingFaces) {
  synth::SynthParams p;
  p.width = 160;
  p.height = 120;
  p.frames = 1;
  auto out = synth::render_sequence(p);
  ASSERT_TRUE(out) << out.error().message;
  Reconstructor r(small_limits());
  LastFrame frame = last_frame_of(*out);
  frame.capture.colors = std::span(&frame.color, 1);
  auto model = r.run(frame.capture);
  ASSERT_TRUE(model) << model.error().message;
  EXPECT_GT(model->stats->faces, 50);
  EXPECT_EQ(model->stats->people_found, 1);
  int facing = 0, total = 0;
  for (auto f : model->mesh->faces()) {
    if (model->mesh->status(f).deleted()) continue;
    ++total;
    facing += model->mesh->normal(f)[2] < 0;
  }
  EXPECT_GT(facing, total * 9 / 10) << "normals point toward the camera (negative z)";
}

// A hole stands for surface the camera did not see, so the fill lies behind
// whatever it saw along the same rays: no filled vertex is nearer than the
// seen depth plus HoleFillParams::min_behind_seen_mm (fairing and smoothing
// over a narrow occluder used to bulge patches through it). "Seen" is the
// nearest raw depth within 2 px, the reach of the filter's 5x5 median, which
// moves an occluder's edge by that much. Measured: without the push-back 2
// of both-arms' 81 filled vertices are 2-3 cm in front at 640x480.
int filled_vertices_in_front(synth::ScenarioId scenario, double min_behind_seen_mm, int& filled) {
  synth::SynthParams p;
  p.scenario = scenario;
  p.frames = 1;
  auto out = synth::render_sequence(p);
  EXPECT_TRUE(out) << out.error().message;
  if (!out) return -1;
  ReconstructParams params;
  params.fill.min_behind_seen_mm = min_behind_seen_mm;
  Reconstructor r(Limits{}, params);
  LastFrame frame = last_frame_of(*out);
  frame.capture.colors = std::span(&frame.color, 1);
  const CaptureView& c = frame.capture;
  auto model = r.run(c);
  EXPECT_TRUE(model) << model.error().message;
  if (!model) return -1;
  const double margin_m = HoleFillParams{}.min_behind_seen_mm * 1e-3;
  const Mesh& mesh = *model->mesh;
  const DepthView raw = c.depth_mm;
  int in_front = 0;
  filled = 0;
  for (auto v : mesh.vertices()) {
    if (mesh.status(v).deleted() || mesh.data(v).kind != VertexKind::Filled) continue;
    ++filled;
    const auto q = mesh.point(v);
    const auto [x, y] = c.depth_intrinsics.nearest_pixel(q[0], q[1], q[2]);
    std::uint16_t seen_mm = 0;
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -2; dx <= 2; ++dx) {
        const int u = x + dx, w = y + dy;
        if (u < 0 || w < 0 || u >= raw.width || w >= raw.height || raw.at(u, w) == 0) continue;
        if (seen_mm == 0 || raw.at(u, w) < seen_mm) seen_mm = raw.at(u, w);
      }
    if (seen_mm != 0 && q[2] < seen_mm * 1e-3 + margin_m - 1e-9) {
      ++in_front;
      ADD_FAILURE() << "filled vertex at pixel (" << x << ", " << y << "): z " << q[2] * 1e3
                    << " mm, the camera saw " << seen_mm << " mm there";
    }
  }
  return in_front;
}

TEST(ReconstructorInput, FilledSurfaceStaysBehindWhatTheCameraSaw) {
  for (const auto scenario : {synth::ScenarioId::ArmAcross, synth::ScenarioId::BothArms}) {
    int filled = 0;
    EXPECT_EQ(filled_vertices_in_front(scenario, HoleFillParams{}.min_behind_seen_mm, filled), 0)
        << "scenario " << static_cast<int>(scenario) << ": of " << filled << " filled vertices";
    EXPECT_GT(filled, 0) << "scenario " << static_cast<int>(scenario) << ": no hole was filled";
  }
}

}  // namespace
}  // namespace boothscan::core
