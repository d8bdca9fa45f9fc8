#include "daemon/worker.h"

#include <gtest/gtest.h>

#include "config/config.h"
#include "core/reconstructor.h"

namespace boothscan::daemon {
namespace {

// The booth runs what the quality figures measure: `boothscan reconstruct`
// and the quality tests use core::ReconstructParams{}; the daemon maps its
// configuration onto the same struct. With the default configuration the two
// must agree on every field the configuration sets.
TEST(WorkerParams, TheDefaultConfigurationGivesTheCoreDefaults) {
  const core::ReconstructParams core_defaults;
  const core::ReconstructParams p = reconstruct_params(config::Config{});
  EXPECT_EQ(p.filter.near_mm, core_defaults.filter.near_mm);
  EXPECT_EQ(p.filter.far_mm, core_defaults.filter.far_mm);
  EXPECT_EQ(p.segment.far_mm, core_defaults.segment.far_mm);
  EXPECT_EQ(p.segment.bg_tol_min_mm, core_defaults.segment.bg_tol_min_mm);
  EXPECT_EQ(p.sample.min_block_px, core_defaults.sample.min_block_px);
  EXPECT_EQ(p.sample.max_block_px, core_defaults.sample.max_block_px);
  EXPECT_EQ(p.sample.depth_tol_mm, core_defaults.sample.depth_tol_mm);
  EXPECT_EQ(p.silhouette.step_px, core_defaults.silhouette.step_px);
  EXPECT_EQ(p.smooth.iterations, core_defaults.smooth.iterations);
  EXPECT_EQ(p.smooth.lambda, core_defaults.smooth.lambda);
  EXPECT_EQ(p.smooth.mu, core_defaults.smooth.mu);
  EXPECT_EQ(p.track.rule, core_defaults.track.rule);
}

TEST(WorkerParams, EachKeyReachesItsStage) {
  config::Config c;
  c.core.filter.near_mm = 400;
  c.core.filter.far_mm = 3500;
  c.core.segment.far_mm = 2800;
  c.core.segment.background_tolerance_mm = 44;
  c.core.sample.depth_tolerance_mm = 12;
  c.core.silhouette.resample_px = 6;
  c.core.track.source_rule = core::SourceRule::Scout;
  const core::ReconstructParams p = reconstruct_params(c);
  EXPECT_EQ(p.filter.near_mm, 400);
  EXPECT_EQ(p.filter.far_mm, 3500);
  EXPECT_EQ(p.segment.far_mm, 2800) << "core.segment.far_mm, not core.filter.far_mm";
  EXPECT_EQ(p.segment.bg_tol_min_mm, 44);
  EXPECT_EQ(p.sample.depth_tol_mm, 12);
  EXPECT_EQ(p.silhouette.step_px, 6);
  EXPECT_EQ(p.track.rule, core::SourceRule::Scout);
}

}  // namespace
}  // namespace boothscan::daemon
