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
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "core/reconstructor.h"
#include "core/texture_metrics.h"
#include "tests/support/synth_recordings.h"
#include "tools/synth/true_motion.h"

namespace boothscan::core {
namespace {

using test::TextureCase;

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
  auto model = test::reconstructor().run(rec.capture());
  ASSERT_TRUE(model.has_value()) << model.error().message;
  auto motion = synth::TrueMotion::make(rec.params, rec.out);
  ASSERT_TRUE(motion.has_value()) << motion.error().message;
  const synth::SynthTruth& t = rec.out.truth;
  const int capture = t.capture_frame;
  const TextureTruth truth = rec.truth();
  // The pixels measured: ground-truth hidden pixels (evaluate_recovery's)
  // with the trunk behind, taken from an earlier frame, the true motion known.
  auto on_trunk = [&](int x, int y, int frame) -> std::optional<synth::TrueMotion::Moved> {
    const auto behind = static_cast<synth::Part>(t.hidden_labels.at(x, y));
    if ((behind != synth::Part::Torso && behind != synth::Part::Pelvis) || frame == capture) return std::nullopt;
    return motion->pixel_in_frame(x, y, frame);
  };
  std::vector<double> error_px, unmapped_px;
  const RecoveryPoint measured = [&](int x, int y, int frame, float& fx, float& fy) {
    const auto moved = on_trunk(x, y, frame);
    if (!moved) return false;
    error_px.push_back(std::hypot(fx - moved->pixel[0], fy - moved->pixel[1]));
    unmapped_px.push_back(std::hypot(x - moved->pixel[0], y - moved->pixel[1]));
    return true;
  };
  const RecoveryPoint true_position = [&](int x, int y, int frame, float& fx, float& fy) {
    const auto moved = on_trunk(x, y, frame);
    if (!moved) return false;
    fx = static_cast<float>(moved->pixel[0]);
    fy = static_cast<float>(moved->pixel[1]);
    return true;
  };
  auto as_mapped = evaluate_recovery(*model->track, rec.colors, truth, {}, measured);
  auto at_truth = evaluate_recovery(*model->track, rec.colors, truth, {}, true_position);
  ASSERT_TRUE(as_mapped.has_value() && at_truth.has_value());
  const std::string name = test::case_name(c) + (c.sway ? " with sway" : "");
  const double median = quantile(error_px, 0.5), p90 = quantile(error_px, 0.9);
  std::printf("sway registration %-21s %4zu trunk pixels: error median %.2f px, 90th %.2f px (unmapped %.2f px); "
              "occluder-like over %d: %.2f %% as mapped, %.2f %% at the true position\n",
              name.c_str(), error_px.size(), median, p90, quantile(unmapped_px, 0.5), as_mapped->distinct_px,
              100 * as_mapped->occluder_like_fraction, 100 * at_truth->occluder_like_fraction);
  ASSERT_GT(error_px.size(), 100u) << name << ": too few trunk pixels taken from earlier frames to measure";
  EXPECT_LE(median, 0.25) << name;
  EXPECT_LE(p90, 0.5) << name;
}

INSTANTIATE_TEST_SUITE_P(Synth, SwayRegistration, ::testing::ValuesIn(test::kTextureCases),
                         [](const ::testing::TestParamInfo<TextureCase>& p) { return test::case_param_name(p.param); });

}  // namespace
}  // namespace boothscan::core
