// The hole loops of the bridge stage (core/bridge) on whole synth captures.
// Sensor noise alone (the synth seed: same pose, other noise) changes where
// the body's new boundary around an arm breaks into chains, where vertices
// are split, and which chain starts lie near each other; the loops must
// still close, be filled, and go round the whole region an arm hides. The
// seeds below are ones that did not before the changes named in each test
// (measured with `boothscan reconstruct --evaluate`).
#include <gtest/gtest.h>

#include <cstdint>

#include "core/metrics.h"
#include "core/reconstructor.h"
#include "tests/support/synth_recordings.h"
#include "tools/synth/synth.h"
#include "tools/synth/truth.h"

namespace boothscan::core {
namespace {

struct LoopRun {
  ReconstructStats stats;
  double hidden_completeness = 0;
  bool valid = false;
};

// Reconstructs the capture frame (the last of synth's default 30) of
// `scenario` with noise seed `seed`, open booth, and measures it.
LoopRun reconstruct(synth::ScenarioId scenario, std::uint64_t seed) {
  synth::SynthParams params;
  params.scenario = scenario;
  params.seed = seed;
  auto out = synth::render_sequence(params);
  EXPECT_TRUE(out) << out.error().message;
  if (!out) return {};
  Reconstructor reconstructor{Limits{}};
  const ColorView colors[1] = {out->frames.back().color.view()};
  auto model = reconstructor.run(test::capture_frame_only(*out, colors, false));
  EXPECT_TRUE(model) << model.error().message;
  if (!model) return {};
  auto report = evaluate_mesh(*model->mesh, synth::ground_truth(*out));
  EXPECT_TRUE(report) << report.error().message;
  if (!report) return {};
  return {*model->stats, report->hidden_completeness, report->validity.valid()};
}

// Before, a loop could end at a vertex joined to its start by an edge with a
// face on the hole's side (the fill refused the loop: seed 9 left its hole
// open, 14 % complete), and a chain starting at a split copy of where
// another ended was skipped (seed 4 split its hole in two overlapping
// loops, 52 %). The membrane fairing took seeds 3 and 7 from 67-68 % to
// 80-87 %.
TEST(HoleLoops, TheHoleBehindOneForearmIsClosedAndFilledOnTenNoiseSeeds) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const LoopRun r = reconstruct(synth::ScenarioId::ArmAcross, seed);
    EXPECT_GE(r.stats.holes_filled, 1) << "seed " << seed;
    EXPECT_EQ(r.stats.holes_left_open, 0) << "seed " << seed;
    EXPECT_EQ(r.stats.holes_too_long, 0) << "seed " << seed;
    EXPECT_GE(r.hidden_completeness, 0.75) << "seed " << seed << ": hidden-surface completeness";
    EXPECT_TRUE(r.valid) << "seed " << seed;
  }
}

// Two forearms, one across the belly and one across the chest, hide one
// region. The nearest chain start by pixel distance alone was often a
// fragment of the chest showing between them, 7 cm nearer than the flank
// the chain ended on, and the loop left out the upper forearm's far side
// (seeds 6, 10, 13: 36, 69, 64 % complete). Depth now lengthens the
// distance (BridgeParams::bridge_depth_scale_m; eq. 2's small z difference).
TEST(HoleLoops, OneLoopGoesRoundBothForearmsOnNoiseSeedsThatBrokeIt) {
  for (const std::uint64_t seed : {6, 10, 13}) {
    const LoopRun r = reconstruct(synth::ScenarioId::BothArms, seed);
    EXPECT_GE(r.stats.holes_filled, 1) << "seed " << seed;
    EXPECT_GE(r.hidden_completeness, 0.80) << "seed " << seed << ": hidden-surface completeness";
    EXPECT_TRUE(r.valid) << "seed " << seed;
  }
}

// A turned body (side-step): the arm's upper edge is the longest chain, so
// a loop begins there, and when that loop is dropped as a notch its chains
// used to stay taken, leaving the arm's upper edge out of every loop
// (seeds 6, 8, 9: 31, 35, 28 % complete with the depth-weighted linking
// alone). A dropped loop now gives its chains back.
TEST(HoleLoops, ALoopDroppedAsANotchGivesItsChainsBackOnATurnedBody) {
  for (const std::uint64_t seed : {6, 8, 9}) {
    const LoopRun r = reconstruct(synth::ScenarioId::SideStep, seed);
    EXPECT_GE(r.stats.holes_filled, 1) << "seed " << seed;
    EXPECT_GE(r.hidden_completeness, 0.85) << "seed " << seed << ": hidden-surface completeness";
    EXPECT_TRUE(r.valid) << "seed " << seed;
  }
}

}  // namespace
}  // namespace boothscan::core
