// The hole loops of the bridge stage (core/bridge) on whole synth captures.
// Sensor noise alone (the synth seed: same pose, other noise) changes where
// the body's new boundary around an arm breaks into chains, where vertices
// are split, and which chain starts lie near each other; the loops must
// still close, be filled, and go round the whole region an arm hides. The
// seeds below are ones that did not before the changes named in each test
// (measured with `boothscan reconstruct --evaluate`).
#include <gtest/gtest.h>

#include <cstdint>

#include "tests/support/synth_recordings.h"

namespace boothscan::core {
namespace {

// The capture frame of `scenario` with noise seed `seed` (open booth,
// synth's default 30 frames), reconstructed and measured; every hole filled
// is checked to leave a valid mesh at least `min_completeness` complete.
test::GeometryRun expect_filled(synth::ScenarioId scenario, std::uint64_t seed, double min_completeness) {
  synth::SynthParams params;
  params.scenario = scenario;
  params.seed = seed;
  const test::GeometryRun r = test::reconstruct_capture_frame(params, false);
  EXPECT_TRUE(r.ok) << "seed " << seed << ": " << r.error;
  EXPECT_GE(r.stats.holes_filled, 1) << "seed " << seed;
  EXPECT_GE(r.report.hidden_completeness, min_completeness) << "seed " << seed << ": hidden-surface completeness";
  EXPECT_TRUE(r.report.validity.valid()) << "seed " << seed;
  return r;
}

// Before, a loop could end at a vertex joined to its start by an edge with a
// face on the hole's side (the fill refused the loop: seed 9 left its hole
// open, 14 % complete), and a chain starting at a split copy of where
// another ended was skipped (seed 4 split its hole in two overlapping
// loops, 52 %). The membrane fairing took seeds 3 and 7 from 67-68 % to
// 80-87 %.
TEST(HoleLoops, TheHoleBehindOneForearmIsClosedAndFilledOnTenNoiseSeeds) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const test::GeometryRun r = expect_filled(synth::ScenarioId::ArmAcross, seed, 0.75);
    EXPECT_EQ(r.stats.holes_left_open, 0) << "seed " << seed;
    EXPECT_EQ(r.stats.holes_too_long, 0) << "seed " << seed;
  }
}

// Two forearms, one across the belly and one across the chest, hide one
// region. The nearest chain start by pixel distance alone was often a
// fragment of the chest showing between them, 7 cm nearer than the flank
// the chain ended on, and the loop left out the upper forearm's far side
// (seeds 6, 10, 13: 36, 69, 64 % complete). Depth now lengthens the
// distance (BridgeParams::bridge_depth_scale_m; eq. 2's small z difference).
TEST(HoleLoops, OneLoopGoesRoundBothForearmsOnNoiseSeedsThatBrokeIt) {
  for (const std::uint64_t seed : {6, 10, 13}) expect_filled(synth::ScenarioId::BothArms, seed, 0.80);
}

// A turned body (side-step): the arm's upper edge is the longest chain, so
// a loop begins there, and when that loop is dropped as a notch its chains
// used to stay taken, leaving the arm's upper edge out of every loop
// (seeds 6, 8, 9: 31, 35, 28 % complete with the depth-weighted linking
// alone). A dropped loop now gives its chains back.
TEST(HoleLoops, ALoopDroppedAsANotchGivesItsChainsBackOnATurnedBody) {
  for (const std::uint64_t seed : {6, 8, 9}) expect_filled(synth::ScenarioId::SideStep, seed, 0.85);
}

// Where a forearm crosses the torso's flank, the sensor loses the outline's
// pixels next to the arm, and the straight bridge between the last outline
// vertices above and below it left the flank behind the arm unfilled
// (arm-across seed 1: 90.2 %, both-arms seed 1: 87.4 %). The bridge now
// follows the outline seen beyond its ends (core/loop_outline): 95.1 and
// 89.9 %.
TEST(HoleLoops, TheHoleReachesTheFlankBehindAForearmThatCrossesIt) {
  const test::GeometryRun one = expect_filled(synth::ScenarioId::ArmAcross, 1, 0.93);
  EXPECT_GT(one.stats.outline_vertices_added, 0);
  const test::GeometryRun two = expect_filled(synth::ScenarioId::BothArms, 1, 0.89);
  EXPECT_GT(two.stats.outline_vertices_added, 0);
}

// The 5x5 median reads the rims around a hole (the flank's outline, the rim
// of the pixels lost along the forearm's edge) 10-40 mm too near, and the
// fill's faces from them started in front of the surface that turns away
// behind the arm (arm-across seeds 10, 16, 17: 91.0, 90.7, 91.1 %; both-arms
// seed 10: 91.4 %). After the fill the rim's silhouette vertices now take
// the unfiltered depth around them (core/rim_depth): 95.3, 94.2, 94.7 and
// 94.7 %.
TEST(HoleLoops, TheRimAroundAFilledHoleTakesTheDepthTheSensorSaw) {
  for (const std::uint64_t seed : {10, 16, 17}) {
    const test::GeometryRun r = expect_filled(synth::ScenarioId::ArmAcross, seed, 0.935);
    EXPECT_GT(r.stats.rim_vertices_deepened, 0) << "seed " << seed;
  }
  const test::GeometryRun r = expect_filled(synth::ScenarioId::BothArms, 10, 0.935);
  EXPECT_GT(r.stats.rim_vertices_deepened, 0);
}

}  // namespace
}  // namespace boothscan::core
