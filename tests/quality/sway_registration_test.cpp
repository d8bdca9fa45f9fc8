// The sway map's registration against the ground truth of the motion
// (tools/synth/true_motion.h), apart from the colour it gives. At every
// ground-truth hidden pixel of the trunk (an occluder in front, torso or
// pelvis behind it, away from label edges) that the recovery takes from an
// earlier frame (Tracker::recovered_pixel), the distance between the pixel it
// reads in that frame and where that surface point really is. The trunk is
// what the map models: a limb behind an arm (its own upper arm) moves on its
// own. Asserted: median <= 0.25 px and 90th percentile <= 0.5 px on every
// texture case (without the map, a swaying body's median is about 3 px).
//
// Printed beside it, over those pixels where the true hidden colour and the
// occluder's differ (TextureMetricsParams::distinct_l1): the share of texels
// nearer the occluder's colour when the source frame is read where the
// tracker maps, and when it is read at the true position. The second is what
// no better registration could go below: the source frame resampled
// (bilinear) at a sub-pixel offset blends the shirt's stripes.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/reconstructor.h"
#include "core/texture_metrics.h"
#include "tests/support/synth_recordings.h"
#include "tools/synth/true_motion.h"
#include "tools/synth/truth.h"

namespace boothscan::core {
namespace {

using test::TextureCase;

bool near_label_edge(const synth::SynthTruth& t, int x, int y, int w, int h) {
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const int u = std::clamp(x + dx, 0, w - 1), v = std::clamp(y + dy, 0, h - 1);
      if (t.labels.at(u, v) != t.labels.at(x, y) || t.hidden_labels.at(u, v) != t.hidden_labels.at(x, y)) return true;
    }
  return false;
}

// Bilinear, clamped at the border, as a viewer samples a texture.
std::array<double, 3> sample(ColorView img, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const double ax = x - x0, ay = y - y0;
  std::array<double, 3> c{};
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      const Bgr8 q = img.at(std::clamp(x0 + i, 0, img.width - 1), std::clamp(y0 + j, 0, img.height - 1));
      const double w = (i ? ax : 1 - ax) * (j ? ay : 1 - ay);
      c[0] += w * q.b, c[1] += w * q.g, c[2] += w * q.r;
    }
  return c;
}

double l1(const std::array<double, 3>& c, Bgr8 q) {
  return std::abs(c[0] - q.b) + std::abs(c[1] - q.g) + std::abs(c[2] - q.r);
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  auto it = v.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), it, v.end());
  return *it;
}

class SwayRegistration : public ::testing::TestWithParam<TextureCase> {};

TEST_P(SwayRegistration, TheTrunkBehindTheArmIsReadWithinAPixelOfWhereItIs) {
  const TextureCase c = GetParam();
  const test::Recording& rec = test::recording(c);
  static Reconstructor reconstructor{Limits{}};
  auto model = reconstructor.run(rec.capture());
  ASSERT_TRUE(model.has_value()) << model.error().message;
  auto motion = synth::TrueMotion::make(rec.params, rec.out);
  ASSERT_TRUE(motion.has_value()) << motion.error().message;
  const Tracker& track = *model->track;
  const synth::SynthTruth& t = rec.out.truth;
  const int w = rec.out.intrinsics.width, h = rec.out.intrinsics.height, capture = t.capture_frame;
  const std::uint64_t occluders = synth::occluder_label_mask(t);
  const int distinct_l1 = TextureMetricsParams{}.distinct_l1;
  std::vector<double> error_px, unmapped_px;
  int distinct = 0, like_ours = 0, like_true = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const auto label = t.labels.at(x, y), behind = t.hidden_labels.at(x, y);
      if (label >= 64 || !((occluders >> label) & 1u)) continue;
      if (behind != static_cast<std::uint8_t>(synth::Part::Torso) &&
          behind != static_cast<std::uint8_t>(synth::Part::Pelvis))
        continue;
      if (near_label_edge(t, x, y, w, h)) continue;
      int frame = -1;
      float fx = 0, fy = 0;
      if (!track.recovered_pixel(x, y, frame, fx, fy) || frame < 0 || frame == capture) continue;
      const auto truth = motion->pixel_in_frame(x, y, frame);
      if (!truth) continue;
      error_px.push_back(std::hypot(fx - truth->pixel[0], fy - truth->pixel[1]));
      unmapped_px.push_back(std::hypot(x - truth->pixel[0], y - truth->pixel[1]));
      const Bgr8 hidden = t.hidden_color.at(x, y), occluder = t.visible_color.at(x, y);
      if (std::abs(hidden.b - occluder.b) + std::abs(hidden.g - occluder.g) + std::abs(hidden.r - occluder.r) <=
          distinct_l1)
        continue;
      ++distinct;
      const ColorView source = rec.colors[static_cast<std::size_t>(frame)];
      const auto ours = sample(source, fx, fy), exact = sample(source, truth->pixel[0], truth->pixel[1]);
      like_ours += l1(ours, occluder) < l1(ours, hidden);
      like_true += l1(exact, occluder) < l1(exact, hidden);
    }
  const std::string name = test::case_name(c) + (c.sway ? " with sway" : "");
  const double median = quantile(error_px, 0.5), p90 = quantile(error_px, 0.9);
  std::printf("sway registration %-21s %4zu trunk pixels: error median %.2f px, 90th %.2f px (unmapped %.2f px); "
              "occluder-like over %d: %.2f %% as mapped, %.2f %% at the true position\n",
              name.c_str(), error_px.size(), median, p90, quantile(unmapped_px, 0.5), distinct,
              distinct ? 100.0 * like_ours / distinct : 0.0, distinct ? 100.0 * like_true / distinct : 0.0);
  ASSERT_GT(error_px.size(), 100u) << name << ": too few trunk pixels taken from earlier frames to measure";
  EXPECT_LE(median, 0.25) << name;
  EXPECT_LE(p90, 0.5) << name;
}

INSTANTIATE_TEST_SUITE_P(Synth, SwayRegistration, ::testing::ValuesIn(test::kTextureCases),
                         [](const ::testing::TestParamInfo<TextureCase>& p) { return test::case_param_name(p.param); });

}  // namespace
}  // namespace boothscan::core
