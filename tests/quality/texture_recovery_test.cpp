// Texture recovery (stages 11-12, paper §6) on the whole pipeline's output:
// synth recordings (30 frames, 640x480, default noise) of arm-across,
// both-arms and side-step, each with and without body sway, measured against
// the synth ground truth. The targets of the issue are asserted here; the
// figures are printed. In the quality suite (`make quality`), not in make
// test, while the targets are not met.
//
// Recovered-region colour error (core/texture_metrics.h evaluate_recovery): at
// every ground-truth hidden pixel (an occluder in front of body in the truth,
// away from label edges) the colour the recovery rule gives there (source
// frame, sway-mapped pixel), against the true hidden colour — so it measures
// the texture recovery, not how much of the hole the geometry filled. How
// many of those pixels the model's recovered faces cover is printed beside.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <iterator>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/reconstructor.h"
#include "core/texture_metrics.h"
#include "tests/support/synth_recordings.h"

namespace boothscan::core {
namespace {

using test::TextureCase;

struct Measured {
  TextureQuality quality;
  ReconstructStats stats;
  // Per truth occluder: the onset of its largest region (-2 = no region).
  std::vector<int> onset_found;
  std::vector<int> onset_truth;
  int faces_covered_px = 0;  // ground-truth hidden pixels a recovered face of the model covers
};

Measured measure(const TextureCase& c) {
  const test::Recording& rec = test::recording(c);
  Measured m;
  auto model = test::reconstructor().run(rec.capture());
  EXPECT_TRUE(model.has_value()) << (model ? "" : model.error().message);
  if (!model) return m;
  m.stats = *model->stats;
  const TextureTruth truth = rec.truth();
  auto q = evaluate_texture(*model->mesh, model->texturing, truth);
  EXPECT_TRUE(q.has_value()) << (q ? "" : q.error().message);
  auto recovered = evaluate_recovery(*model->track, rec.colors, truth);
  EXPECT_TRUE(recovered.has_value()) << (recovered ? "" : recovered.error().message);
  if (q && recovered) {
    m.quality = *recovered;
    m.faces_covered_px = q->recovered_px;
    std::copy(std::begin(q->visible_mae), std::end(q->visible_mae), std::begin(m.quality.visible_mae));
    m.quality.visible_mae_mean = q->visible_mae_mean;
    m.quality.visible_px = q->visible_px;
  }
  m.onset_truth.assign(truth.onset_frames.begin(), truth.onset_frames.end());
  m.onset_found = onsets_per_truth_occluder(*model->mesh, *model->track, truth);
  std::printf("%-11s sway=%d rule=%-10s rec_mae=%5.2f occ_like=%5.2f%% vis_mae=%4.2f recovered=%d/%d px (faces cover %d) "
              "textures=%d track=%.2f ms texture=%.2f ms |",
              test::case_name(c).c_str(), c.sway, source_rule_name(m.stats.texture.rule_used),
              m.quality.recovered_mae_mean, 100 * m.quality.occluder_like_fraction, m.quality.visible_mae_mean,
              m.quality.recovered_px, m.quality.hidden_truth_px, m.faces_covered_px, m.stats.texture.materials,
              m.stats.timings[Stage::Track], m.stats.timings[Stage::Texture]);
  for (std::size_t o = 0; o < m.onset_truth.size(); ++o)
    std::printf(" occluder %zu onset %d (truth %d);", o, m.onset_found[o], m.onset_truth[o]);
  for (const OcclusionRegion& r : model->occlusion)
    std::printf(" region %d: %d faces, src %d, onset %d (parts %d: %d, %d), sway %.1f px;", r.region, r.faces,
                r.source_frame, r.onset_frame, r.parts, r.part_onset_frame[0], r.part_onset_frame[1], r.sway_px);
  std::printf("\n");
  return m;
}

class TextureRecovery : public ::testing::TestWithParam<TextureCase> {};

TEST_P(TextureRecovery, MeetsTheColourAndOnsetTargets) {
  const TextureCase c = GetParam();
  const Measured m = measure(c);
  const std::string name = test::case_name(c) + (c.sway ? " with sway" : "");
  EXPECT_TRUE(m.stats.texture.recovered) << name << ": nothing recovered (" << m.stats.texture.note << ")";
  ASSERT_GT(m.quality.recovered_px, m.quality.hidden_truth_px / 2)
      << name << ": the recovery gave a colour to " << m.quality.recovered_px << " of "
      << m.quality.hidden_truth_px << " ground-truth hidden pixels, expected most";
  EXPECT_LE(m.quality.recovered_mae_mean, 10.0)
      << name << ": recovered-region colour error, expected <= 10/255, got " << m.quality.recovered_mae_mean;
  EXPECT_LT(m.quality.occluder_like_fraction, 0.02)
      << name << ": recovered texels nearer the occluder's colour, expected < 2%, got "
      << 100 * m.quality.occluder_like_fraction << "%";
  EXPECT_LE(m.quality.visible_mae_mean, 6.0)
      << name << ": visible-region colour error, expected <= 6/255, got " << m.quality.visible_mae_mean;
  for (std::size_t o = 0; o < m.onset_truth.size(); ++o) {
    if (m.onset_truth[o] < 0) continue;
    EXPECT_NE(m.onset_found[o], -2) << name << ": occluder " << o << " has no hidden region in the model";
    if (m.onset_found[o] == -2) continue;
    EXPECT_NEAR(m.onset_found[o], m.onset_truth[o], 1)
        << name << ": occluder " << o << " onset expected " << m.onset_truth[o] << " +-1, got " << m.onset_found[o];
  }
}

INSTANTIATE_TEST_SUITE_P(Synth, TextureRecovery, ::testing::ValuesIn(test::kTextureCases),
                         [](const ::testing::TestParamInfo<TextureCase>& p) { return test::case_param_name(p.param); });

}  // namespace
}  // namespace boothscan::core
