#include "tools/synth/synth.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <vector>

#include "core/image_io.h"
#include "core/recording.h"
#include "tests/support/temp_dir.h"
#include "tools/synth/true_motion.h"
#include "tools/synth/writer.h"

namespace boothscan::synth {
namespace {

namespace fs = std::filesystem;

// Small and short: most properties do not need 640x480 or 30 frames.
SynthParams small(ScenarioId scenario, BoothKind booth = BoothKind::Open, bool ideal = true) {
  SynthParams p;
  p.scenario = scenario;
  p.booth = booth;
  p.width = 160;
  p.height = 120;
  p.frames = 8;
  if (ideal) p.sensor = SensorParams::ideal();
  return p;
}

// One ideal frame of `scenario` at width x height.
SynthParams single_frame(ScenarioId scenario, int width, int height) {
  SynthParams p = small(scenario);
  p.frames = 1;
  p.width = width;
  p.height = height;
  return p;
}

SynthOutput render_ok(const SynthParams& p) {
  auto out = render_sequence(p);
  EXPECT_TRUE(out.has_value()) << (out ? "" : out.error().message);
  return out ? std::move(*out) : SynthOutput{};
}

template <class Pixel>
bool same_bytes(const core::Image<Pixel>& a, const core::Image<Pixel>& b) {
  return a.width() == b.width() && a.height() == b.height() &&
         std::memcmp(a.data(), b.data(), a.capacity() * sizeof(Pixel)) == 0;
}

bool in_parts(std::uint8_t label, const std::vector<Part>& parts) {
  return std::find(parts.begin(), parts.end(), static_cast<Part>(label)) != parts.end();
}

TEST(Synth, LabelsAgreeWithDepthInTheOpenBooth) {
  for (ScenarioId id : all_scenarios()) {
    const SynthOutput out = render_ok(small(id));
    const SynthTruth& t = out.truth;
    int person = 0;
    for (int y = 0; y < t.labels.height(); ++y)
      for (int x = 0; x < t.labels.width(); ++x) {
        const bool labelled = t.labels.at(x, y) != 0;
        person += labelled;
        ASSERT_EQ(labelled, t.visible_depth_mm.at(x, y) != 0)
            << scenario_name(id) << " pixel " << x << "," << y << ": label " << int(t.labels.at(x, y))
            << " but depth " << t.visible_depth_mm.at(x, y);
      }
    EXPECT_GT(person, 500) << scenario_name(id) << ": expected a person in view";
    // With every sensor effect off, the recorded capture frame is the truth.
    EXPECT_TRUE(same_bytes(out.frames.back().depth_mm, t.visible_depth_mm)) << scenario_name(id);
  }
}

TEST(Synth, HiddenRenderEqualsNormalRenderWhereNoOccluderCovers) {
  for (ScenarioId id : {ScenarioId::ArmAcross, ScenarioId::BothArms, ScenarioId::SideStep}) {
    const SynthOutput out = render_ok(small(id, BoothKind::Wall));
    const SynthTruth& t = out.truth;
    std::vector<Part> occluding;
    for (const OccluderTruth& o : t.occluders) occluding.insert(occluding.end(), o.parts.begin(), o.parts.end());
    int covered_deeper = 0;
    for (int y = 0; y < t.labels.height(); ++y)
      for (int x = 0; x < t.labels.width(); ++x) {
        if (in_parts(t.labels.at(x, y), occluding)) {
          covered_deeper += t.hidden_depth_mm.at(x, y) > t.visible_depth_mm.at(x, y);
          continue;
        }
        ASSERT_EQ(t.hidden_depth_mm.at(x, y), t.visible_depth_mm.at(x, y)) << scenario_name(id) << " " << x << "," << y;
        ASSERT_EQ(t.hidden_color.at(x, y), t.visible_color.at(x, y)) << scenario_name(id) << " " << x << "," << y;
        ASSERT_EQ(t.hidden_labels.at(x, y), t.labels.at(x, y)) << scenario_name(id) << " " << x << "," << y;
      }
    EXPECT_GT(covered_deeper, 20) << scenario_name(id) << ": behind the occluders the hidden surface must be farther";
  }
}

TEST(Synth, SameSeedGivesSameBytesAndAnotherSeedDiffers) {
  SynthParams p = small(ScenarioId::ArmAcross, BoothKind::WallFloor, false);
  p.sway = true;
  p.sensor.exposure_jitter = true;
  p.seed = 7;
  const SynthOutput a = render_ok(p), b = render_ok(p);
  p.seed = 8;
  const SynthOutput c = render_ok(p);
  ASSERT_EQ(a.frames.size(), b.frames.size());
  bool depth_differs = false, color_differs = false;
  for (std::size_t i = 0; i < a.frames.size(); ++i) {
    EXPECT_TRUE(same_bytes(a.frames[i].depth_mm, b.frames[i].depth_mm)) << "frame " << i;
    EXPECT_TRUE(same_bytes(a.frames[i].color, b.frames[i].color)) << "frame " << i;
    depth_differs |= !same_bytes(a.frames[i].depth_mm, c.frames[i].depth_mm);
    color_differs |= !same_bytes(a.frames[i].color, c.frames[i].color);
  }
  EXPECT_TRUE(same_bytes(a.background_mm, b.background_mm));
  EXPECT_TRUE(depth_differs) << "seed 8 gave the same depth as seed 7";
  EXPECT_TRUE(color_differs) << "seed 8 gave the same colour as seed 7";
}

TEST(Synth, CaptureFrameAloneIsTheLastFrameOfTheWholeSequence) {
  SynthParams p = small(ScenarioId::BothArms, BoothKind::WallFloor, false);
  p.sway = true;
  p.sensor.depth_8bit = true;
  const SynthOutput whole = render_ok(p);
  p.capture_frame_only = true;
  const SynthOutput alone = render_ok(p);
  ASSERT_EQ(alone.frames.size(), 1u);
  const SynthFrame &a = alone.frames[0], &w = whole.frames.back();
  EXPECT_EQ(a.index, w.index);
  EXPECT_EQ(a.t_us, w.t_us);
  EXPECT_EQ(a.pose.root_offset_m.x, w.pose.root_offset_m.x);
  EXPECT_TRUE(same_bytes(a.depth_mm, w.depth_mm));
  EXPECT_TRUE(same_bytes(a.color, w.color));
  ASSERT_EQ(alone.depth8.size(), 1u);
  EXPECT_TRUE(same_bytes(alone.depth8[0], whole.depth8.back()));
  EXPECT_TRUE(same_bytes(alone.background_mm, whole.background_mm));
  EXPECT_EQ(alone.truth.capture_frame, whole.truth.capture_frame);
  EXPECT_TRUE(same_bytes(alone.truth.labels, whole.truth.labels));
  EXPECT_TRUE(same_bytes(alone.truth.visible_depth_mm, whole.truth.visible_depth_mm));
  EXPECT_TRUE(same_bytes(alone.truth.hidden_depth_mm, whole.truth.hidden_depth_mm));
  EXPECT_TRUE(same_bytes(alone.truth.hidden_color, whole.truth.hidden_color));
  ASSERT_EQ(alone.truth.occluders.size(), whole.truth.occluders.size());
  for (std::size_t o = 0; o < alone.truth.occluders.size(); ++o)
    EXPECT_EQ(alone.truth.occluders[o].hidden_body_pixels, whole.truth.occluders[o].hidden_body_pixels);

  test::TempDir dir("synth-alone");
  auto written = write_synth_output(p, alone, dir.path());
  ASSERT_FALSE(written.has_value()) << "a single-frame render is not a recording of the sequence";
  EXPECT_NE(written.error().message.find("capture_frame_only"), std::string::npos) << written.error().message;
  EXPECT_FALSE(fs::exists(dir / "recording.json"));
}

TEST(SynthTrueMotion, APointCarriedToAnotherFrameLiesOnThatFramesSurface) {
  SynthParams p = small(ScenarioId::ArmAcross);
  p.width = 320;
  p.height = 240;
  p.sway = true;
  p.sway_m = 0.1;  // a large drift, so that the point does move
  const SynthOutput out = render_ok(p);
  auto motion = TrueMotion::make(p, out);
  ASSERT_TRUE(motion.has_value()) << motion.error().message;
  const int capture = out.truth.capture_frame;
  const core::Intrinsics& k = out.intrinsics;
  Scene first;
  first.primitives = build_body(p.body, out.frames[0].pose, Placement{p.distance_m, p.camera_height_m});
  int checked = 0, moved = 0;
  long colour_moved = 0, colour_unmoved = 0;
  for (int y = 0; y < p.height; y += 3)
    for (int x = 0; x < p.width; x += 3) {
      const auto here = motion->pixel_in_frame(x, y, capture);
      ASSERT_EQ(here.has_value(), out.truth.hidden_labels.at(x, y) != 0) << x << "," << y;
      if (!here) continue;
      EXPECT_NEAR(here->pixel[0], x, 1e-6);
      EXPECT_NEAR(here->pixel[1], y, 1e-6);
      EXPECT_EQ(static_cast<int>(here->part), out.truth.hidden_labels.at(x, y));
      // Torso points away from every limb: frame 0 sees them at the moved
      // pixel, at the moved depth.
      const auto there = motion->pixel_in_frame(x, y, 0);
      ASSERT_TRUE(there.has_value());
      if (there->part != Part::Torso) continue;
      const int u = static_cast<int>(std::lround(there->pixel[0])), v = static_cast<int>(std::lround(there->pixel[1]));
      if (u < 0 || v < 0 || u >= p.width || v >= p.height) continue;
      const Hit seen = cast_pixel(first, k, u, v, 0);
      if (seen.id >= first.primitives.size() || first.primitives[seen.id].part != Part::Torso) continue;
      ++checked;
      moved += std::hypot(there->pixel[0] - x, there->pixel[1] - y) > 2;
      // Within the depth change of the half pixel the rounding moves it.
      EXPECT_NEAR(seen.z_m, there->z_m, 0.02) << "capture pixel " << x << "," << y << " -> frame 0 " << u << "," << v;
      // The shirt's stripes move with the point: frame 0's colour there is the
      // capture frame's, which it is not at the unmoved pixel.
      if (out.truth.labels.at(x, y) != static_cast<std::uint8_t>(Part::Torso)) continue;
      auto l1 = [](core::Bgr8 a, core::Bgr8 b) { return std::abs(a.b - b.b) + std::abs(a.g - b.g) + std::abs(a.r - b.r); };
      const core::Bgr8 c = out.frames[static_cast<std::size_t>(capture)].color.at(x, y);
      colour_moved += l1(out.frames[0].color.at(u, v), c);
      colour_unmoved += l1(out.frames[0].color.at(x, y), c);
    }
  EXPECT_GT(checked, 80);
  EXPECT_GT(moved, checked / 2) << "a 10-cm drift moves the torso by pixels";
  EXPECT_LT(colour_moved, colour_unmoved / 2) << "frame 0 shows the same stripes at the moved pixels";

  p.capture_frame_only = true;
  EXPECT_FALSE(TrueMotion::make(p, render_ok(p)).has_value()) << "one frame is no sequence";
}

TEST(Synth, OcclusionOnsetIsInsideTheSequenceAndTheOccluderCoversTheTorso) {
  for (ScenarioId id : {ScenarioId::ArmAcross, ScenarioId::BothArms, ScenarioId::SideStep}) {
    SynthParams p = small(id);
    p.width = 320;
    p.height = 240;
    p.frames = 16;
    const SynthOutput out = render_ok(p);
    ASSERT_FALSE(out.truth.occluders.empty()) << scenario_name(id);
    for (const OccluderTruth& o : out.truth.occluders) {
      EXPECT_GT(o.onset_frame, 0) << scenario_name(id) << " " << o.name << ": the motion must start unoccluded";
      EXPECT_LE(o.onset_frame, out.truth.capture_frame) << scenario_name(id) << " " << o.name;
      ASSERT_EQ(o.hidden_pixels_per_frame.size(), 16u);
      EXPECT_LT(o.hidden_pixels_per_frame[0], p.onset_min_pixels) << scenario_name(id) << " " << o.name;
      EXPECT_GE(o.hidden_pixels_per_frame[static_cast<std::size_t>(o.onset_frame)], p.onset_min_pixels);
      // Overlap with the torso, measured from the images themselves.
      int overlap = 0;
      for (int y = 0; y < p.height; ++y)
        for (int x = 0; x < p.width; ++x)
          overlap += in_parts(out.truth.labels.at(x, y), o.parts) &&
                     static_cast<Part>(out.truth.hidden_labels.at(x, y)) == Part::Torso;
      EXPECT_GE(overlap, p.onset_min_pixels) << scenario_name(id) << " " << o.name << ": no torso behind it";
      // With one occluder, what it hides alone is what the hidden render shows.
      if (out.truth.occluders.size() == 1) {
        EXPECT_GE(o.hidden_torso_pixels, overlap) << scenario_name(id);
      }
    }
  }
}

TEST(Synth, NoOcclusionScenarioHasNoOccluderAndHiddenEqualsVisible) {
  const SynthOutput out = render_ok(small(ScenarioId::NoOcclusion));
  EXPECT_TRUE(out.truth.occluders.empty());
  EXPECT_TRUE(same_bytes(out.truth.hidden_depth_mm, out.truth.visible_depth_mm));
}

// A camera pixel integrates light over its area: where a stripe edge of the
// shirt's check crosses a pixel, the pixel is a blend of the two colours. The
// shading scales every channel alike, so a pixel of one pure albedo has its
// green-to-red ratio; a point-sampled render has nothing else (aliased edges,
// which no resampling at sub-pixel positions can match).
TEST(Synth, ShirtStripeEdgesBlendOverThePixelArea) {
  const SynthOutput out = render_ok(single_frame(ScenarioId::NoOcclusion, 640, 480));
  const core::ColorImage& color = out.frames.back().color;
  const core::GreyImage& labels = out.truth.labels;
  // Green / red of the three albedos of the check (tools/synth/shading.cpp).
  const double pure[3] = {0.92 / 0.95, 0.35 / 0.85, 0.08 / 0.60};
  int torso = 0, blended = 0, outside = 0;
  for (int y = 2; y < labels.height() - 2; ++y)
    for (int x = 2; x < labels.width() - 2; ++x) {
      bool inner = true;
      for (int dy = -2; dy <= 2 && inner; ++dy)
        for (int dx = -2; dx <= 2 && inner; ++dx) inner = labels.at(x + dx, y + dy) == static_cast<std::uint8_t>(Part::Torso);
      if (!inner) continue;
      const core::Bgr8 c = color.at(x, y);
      if (c.r < 40) continue;  // too dark for an exact ratio
      ++torso;
      const double ratio = static_cast<double>(c.g) / c.r;
      double nearest = 1;
      for (double q : pure) nearest = std::min(nearest, std::fabs(ratio - q));
      blended += nearest > 0.05;
      outside += ratio < pure[2] - 0.02 || ratio > pure[0] + 0.02;
    }
  ASSERT_GT(torso, 2000);
  EXPECT_GT(blended, torso / 10) << blended << " of " << torso << " torso pixels are blends of two check colours";
  EXPECT_EQ(outside, 0) << "a blend of the check's colours lies between them";
}

TEST(Synth, HandsOnHipsShowsBackgroundThroughTheElbowGaps) {
  const SynthOutput out = render_ok(small(ScenarioId::HandsOnHips));
  const core::GreyImage& labels = out.truth.labels;
  const int w = labels.width(), h = labels.height();
  // Background pixels not reachable from the image border are enclosed by the body.
  std::vector<char> seen(static_cast<std::size_t>(w) * h, 0);
  std::vector<int> stack;
  for (int x = 0; x < w; ++x) stack.insert(stack.end(), {x, (h - 1) * w + x});
  for (int y = 0; y < h; ++y) stack.insert(stack.end(), {y * w, y * w + w - 1});
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    if (seen[static_cast<std::size_t>(i)] || labels.data()[i] != 0) continue;
    seen[static_cast<std::size_t>(i)] = 1;
    const int x = i % w, y = i / w;
    if (x > 0) stack.push_back(i - 1);
    if (x < w - 1) stack.push_back(i + 1);
    if (y > 0) stack.push_back(i - w);
    if (y < h - 1) stack.push_back(i + w);
  }
  int enclosed = 0;
  for (int i = 0; i < w * h; ++i) enclosed += labels.data()[i] == 0 && !seen[static_cast<std::size_t>(i)];
  EXPECT_GE(enclosed, 10) << "expected background enclosed between arms and waist";
}

TEST(Synth, WallFloorBackgroundHasNoPersonInIt) {
  const SynthParams p = small(ScenarioId::ArmAcross, BoothKind::WallFloor);
  const SynthOutput out = render_ok(p);
  ASSERT_FALSE(out.background_mm.empty());
  const core::Intrinsics& k = out.intrinsics;
  const double wall_mm = (p.distance_m + p.wall_gap_m) * 1000;
  int floor_pixels = 0;
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u) {
      // The empty booth analytically: the wall, or the floor where it is nearer.
      double expect = wall_mm;
      const double dy = (v - k.cy) / k.fy;
      if (dy > 0 && p.camera_height_m / dy * 1000 < expect) {
        expect = p.camera_height_m / dy * 1000;
        ++floor_pixels;
      }
      ASSERT_NEAR(out.background_mm.at(u, v), expect, 1.0) << "background pixel " << u << "," << v;
      if (out.truth.labels.at(u, v) != 0) {
        ASSERT_GE(out.background_mm.at(u, v) + 1, out.truth.visible_depth_mm.at(u, v)) << u << "," << v;
      }
    }
  EXPECT_GT(floor_pixels, 0) << "the floor must be in view";
  EXPECT_TRUE(render_ok(small(ScenarioId::ArmAcross)).background_mm.empty()) << "the open booth has no background";
}

TEST(Synth, SizesUpTo1280x720WorkAndLargerAreRejected) {
  SynthParams p = single_frame(ScenarioId::ArmAcross, 1280, 720);
  const SynthOutput big = render_ok(p);
  EXPECT_EQ(big.truth.labels.width(), 1280);
  EXPECT_EQ(big.frames[0].color.height(), 720);
  for (auto [w, h] : {std::pair{1281, 720}, std::pair{1280, 721}, std::pair{1920, 1080}}) {
    p.width = w;
    p.height = h;
    auto r = render_sequence(p);
    ASSERT_FALSE(r.has_value()) << w << "x" << h << " must be rejected";
    EXPECT_EQ(r.error().code, core::Errc::LimitExceeded);
    EXPECT_NE(r.error().message.find("1280x720"), std::string::npos) << r.error().message;
  }
  p.width = 8;
  p.height = 8;
  auto tiny = render_sequence(p);
  ASSERT_FALSE(tiny.has_value());
  EXPECT_EQ(tiny.error().code, core::Errc::InvalidInput);
}

TEST(Synth, RejectsOutOfRangeParameters) {
  SynthParams p = small(ScenarioId::ArmAcross);
  p.distance_m = 3.0;
  EXPECT_FALSE(validate(p).has_value());
  p = small(ScenarioId::ArmAcross);
  p.frames = 0;
  EXPECT_FALSE(validate(p).has_value());
  p = small(ScenarioId::ArmAcross);
  p.sensor.dropout_fraction = 1.5;
  auto r = validate(p);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("dropout_fraction"), std::string::npos) << r.error().message;
}

TEST(Synth, WholeBodyStaysInViewFromNearToFar) {
  for (double d : {1.5, 2.5})
    for (ScenarioId id : all_scenarios()) {
      SynthParams p = small(id);
      p.distance_m = d;
      p.frames = 3;
      p.sway = true;
      const SynthOutput out = render_ok(p);
      const core::GreyImage& l = out.truth.labels;
      for (int x = 0; x < l.width(); ++x)
        ASSERT_TRUE(l.at(x, 0) == 0 && l.at(x, l.height() - 1) == 0) << scenario_name(id) << " at " << d << " m";
      for (int y = 0; y < l.height(); ++y)
        ASSERT_TRUE(l.at(0, y) == 0 && l.at(l.width() - 1, y) == 0) << scenario_name(id) << " at " << d << " m";
      bool has[kPartCount] = {};
      for (int i = 0; i < l.width() * l.height(); ++i) has[l.data()[i]] = true;
      EXPECT_TRUE(has[static_cast<int>(Part::Head)] && has[static_cast<int>(Part::FootLeft)] &&
                  has[static_cast<int>(Part::Torso)])
          << scenario_name(id) << " at " << d << " m";
    }
}

TEST(SynthSensor, DepthNoiseSigmaGrowsWithTheSquareOfDepth) {
  SynthParams p = small(ScenarioId::NoOcclusion, BoothKind::Wall);
  p.width = 320;
  p.height = 240;
  p.frames = 1;
  p.sensor.depth_noise = true;
  const SynthOutput out = render_ok(p);
  const SynthTruth& t = out.truth;
  double sum2[2] = {0, 0};
  double expect2[2] = {0, 0};
  int n[2] = {0, 0};
  for (int y = 0; y < p.height; ++y)
    for (int x = 0; x < p.width; ++x) {
      const int c = t.labels.at(x, y) == static_cast<int>(Part::Torso) ? 0 : t.labels.at(x, y) == 0 ? 1 : -1;
      if (c < 0) continue;
      const double clean = t.visible_depth_mm.at(x, y), noisy = out.frames[0].depth_mm.at(x, y);
      const double sigma = p.sensor.noise_sigma_mm_at_1m * (clean / 1000) * (clean / 1000);
      sum2[c] += (noisy - clean) * (noisy - clean);
      expect2[c] += sigma * sigma + 1.0 / 12;  // plus rounding to whole mm
      ++n[c];
    }
  ASSERT_GT(n[0], 200);
  ASSERT_GT(n[1], 200);
  for (int c = 0; c < 2; ++c) {
    const double ratio = std::sqrt(sum2[c] / expect2[c]);
    EXPECT_GT(ratio, 0.85) << (c ? "wall" : "torso") << ": measured/expected sigma";
    EXPECT_LT(ratio, 1.15) << (c ? "wall" : "torso") << ": measured/expected sigma";
  }
  EXPECT_GT(sum2[1] / n[1], 2 * sum2[0] / n[0]) << "the wall (farther) must be noisier than the torso";
}

TEST(SynthSensor, EdgeEffectsLoseAndMixPixelsOnlyAtDiscontinuities) {
  SynthParams p = small(ScenarioId::ArmAcross, BoothKind::Wall);
  p.width = 320;
  p.height = 240;
  p.frames = 1;
  p.sensor.edge_loss = p.sensor.flying_pixels = true;
  const SynthOutput out = render_ok(p);
  const core::DepthImage& clean = out.truth.visible_depth_mm;
  const core::DepthImage& got = out.frames[0].depth_mm;
  int lost = 0, mixed = 0;
  for (int y = 1; y < p.height - 1; ++y)
    for (int x = 1; x < p.width - 1; ++x) {
      if (got.at(x, y) == clean.at(x, y)) continue;
      int lo = clean.at(x, y), hi = lo;
      for (auto [dx, dy] : {std::pair{-1, 0}, std::pair{1, 0}, std::pair{0, -1}, std::pair{0, 1}}) {
        lo = std::min<int>(lo, clean.at(x + dx, y + dy));
        hi = std::max<int>(hi, clean.at(x + dx, y + dy));
      }
      ASSERT_GE(hi - lo, 40) << "pixel " << x << "," << y << " changed away from any discontinuity";
      if (got.at(x, y) == 0) {
        ++lost;
      } else {
        ++mixed;
        ASSERT_TRUE(got.at(x, y) >= lo && got.at(x, y) <= hi) << "a flying pixel outside its two surfaces";
      }
    }
  EXPECT_GT(lost, 10);
  EXPECT_GT(mixed, 10);
}

TEST(SynthSensor, EightBitDepthUsesStepsAndNearIsBright) {
  SynthParams p = small(ScenarioId::ArmAcross, BoothKind::Wall);
  p.frames = 2;
  p.sensor.depth_8bit = true;
  const SynthOutput out = render_ok(p);
  ASSERT_EQ(out.depth8.size(), 2u);
  const core::DepthImage& d = out.frames[1].depth_mm;
  const double step = p.sensor.depth8_step_mm;
  int near_code = -1, far_code = -1;
  for (int y = 0; y < p.height; ++y)
    for (int x = 0; x < p.width; ++x) {
      const int mm = d.at(x, y), g = out.depth8[1].at(x, y);
      ASSERT_EQ(std::fmod(mm, step), 0.0) << mm << " mm is not a multiple of the step";
      ASSERT_EQ(g, mm == 0 ? 0 : 256 - static_cast<int>(mm / step));
      if (out.truth.labels.at(x, y) == static_cast<int>(Part::Torso)) near_code = g;
      if (out.truth.labels.at(x, y) == 0 && mm) far_code = g;
    }
  EXPECT_GT(near_code, far_code) << "near must be brighter than far";
}

TEST(SynthWriter, WritesARecordingAndTruthThatReadBack) {
  test::TempDir dir("synth");
  SynthParams p = small(ScenarioId::BothArms, BoothKind::WallFloor, false);
  p.frames = 4;
  p.sensor.depth_8bit = true;
  ASSERT_TRUE(write_synth_recording(p, dir.path()).has_value());
  const SynthOutput out = render_ok(p);

  auto rec = core::read_recording(dir.path());
  ASSERT_TRUE(rec.has_value()) << rec.error().message;
  EXPECT_EQ(rec->capture_frame, 3);
  EXPECT_EQ(rec->frames.size(), 4u);
  EXPECT_EQ(rec->frames[2].t_us, 66667);
  EXPECT_EQ(rec->depth_scale_mm, p.sensor.depth8_step_mm);
  EXPECT_EQ(rec->depth_intrinsics.fx, out.intrinsics.fx);
  EXPECT_FALSE(rec->background.empty());
  core::DepthImage depth, background;
  ASSERT_TRUE(core::load_depth(*rec, 3, depth).has_value());
  EXPECT_TRUE(same_bytes(depth, out.frames[3].depth_mm)) << "the recording's scale must map back to mm";
  ASSERT_TRUE(core::load_background(*rec, background).has_value());
  EXPECT_TRUE(same_bytes(background, out.background_mm));

  core::GreyImage labels;
  core::DepthImage hidden;
  ASSERT_TRUE(core::read_png8(dir / "truth/labels.png", labels).has_value());
  ASSERT_TRUE(core::read_png16(dir / "truth/hidden_depth.png", hidden).has_value());
  EXPECT_TRUE(same_bytes(labels, out.truth.labels));
  EXPECT_TRUE(same_bytes(hidden, out.truth.hidden_depth_mm));
  for (const char* f : {"visible_depth.png", "visible_color.png", "hidden_color.png", "hidden_labels.png",
                        "depth8/000003.png"})
    EXPECT_TRUE(fs::exists(dir / "truth" / f)) << f;

  std::ifstream in(dir / "truth/truth.json");
  const auto j = nlohmann::json::parse(in, nullptr, false);
  ASSERT_FALSE(j.is_discarded());
  EXPECT_EQ(j["capture_frame"], 3);
  EXPECT_EQ(j["params"]["scenario"], "both-arms");
  EXPECT_EQ(j["labels"][8]["name"], "forearm_right");
  ASSERT_EQ(j["occluders"].size(), 2u);
  EXPECT_EQ(j["occluders"][0]["onset_frame"], out.truth.occluders[0].onset_frame);
  EXPECT_EQ(j["depth_encoding"]["recording_scale_mm"], p.sensor.depth8_step_mm);
  EXPECT_EQ(j["frames"].size(), 4u);
}

}  // namespace
}  // namespace boothscan::synth
