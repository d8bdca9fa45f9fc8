// The geometry stages (1-10) on synth scenes, measured against the synth
// ground truth with core/metrics, asserting the targets of the geometry
// issue: curtain residue <= 0.1 % of the area, hidden-surface completeness
// >= 95 % and RMS <= 10 mm, visible-surface RMS <= 5 mm, a valid mesh, and on
// no-occlusion no hole filled. Each case also prints its row, so
// `build/tests/quality_tests --gtest_filter='GeometryQuality*'` is the
// measurement behind the README's geometry table.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "core/metrics.h"
#include "core/reconstructor.h"
#include "tests/support/synth_recordings.h"
#include "tools/synth/synth.h"
#include "tools/synth/truth.h"

namespace boothscan::core {
namespace {

struct Case {
  synth::ScenarioId scenario;
  synth::BoothKind booth;
  bool use_background;
};

std::string case_name(const Case& c) {
  std::string s(synth::scenario_name(c.scenario));
  s += "/";
  s += synth::booth_name(c.booth);
  if (c.booth != synth::BoothKind::Open) s += c.use_background ? "+background" : "-no-background";
  return s;
}

using test::GeometryRun;

GeometryRun reconstruct_and_evaluate(const Case& c, std::uint64_t seed = 1) {
  synth::SynthParams params;
  params.scenario = c.scenario;
  params.booth = c.booth;
  params.seed = seed;
  GeometryRun run = test::reconstruct_capture_frame(params, c.use_background);
  EXPECT_TRUE(run.ok) << run.error;
  return run;
}

class GeometryQuality : public ::testing::TestWithParam<Case> {};

TEST_P(GeometryQuality, MeetsTheCurtainCompletenessAccuracyAndValidityTargets) {
  const Case c = GetParam();
  const GeometryRun r = reconstruct_and_evaluate(c);
  const QualityReport& q = r.report;
  std::printf("geometry %-34s residue %6.3f %% (on the surface %5.3f %%)  hidden %6.2f %% RMS %6.2f mm  "
              "visible RMS %5.2f mm  holes %d/%d  valid %s\n",
              case_name(c).c_str(), q.curtain_residue * 100, q.layer_faces_on_surface * 100,
              q.hidden_completeness * 100, q.hidden_rms_mm, q.visible_rms_mm, r.stats.holes_filled, r.stats.holes,
              q.validity.valid() ? "yes" : "no");
  EXPECT_LE(q.curtain_residue, 0.001) << "curtain residue, share of the area";
  EXPECT_GE(q.hidden_completeness, 0.95) << "hidden-surface completeness";
  EXPECT_LE(q.hidden_rms_mm, 10.0) << "hidden-surface RMS";
  EXPECT_LE(q.visible_rms_mm, 5.0) << "visible-surface RMS";
  // The RMS caps each distance at 5 cm, so a vertex 1 m off barely shows in
  // it; counted apart (a stuck pixel beside the outline made one, a streak
  // across the preview).
  EXPECT_EQ(q.visible_spikes, 0) << "visible vertices more than 0.2 m off the seen surface";
  EXPECT_TRUE(q.validity.valid()) << "non-manifold edges " << q.validity.non_manifold_edges << ", vertices "
                                  << q.validity.non_manifold_vertices << ", degenerate "
                                  << q.validity.degenerate_faces << ", duplicate " << q.validity.duplicate_faces
                                  << ", filled crossing the occluder " << q.validity.filled_faces_crossing_occluder;
  if (c.scenario == synth::ScenarioId::NoOcclusion) {
    EXPECT_EQ(r.stats.holes_filled, 0) << "no occlusion, no hole";
  }
}

std::vector<Case> cases() {
  std::vector<Case> out;
  for (auto s : {synth::ScenarioId::ArmAcross, synth::ScenarioId::BothArms, synth::ScenarioId::HandsOnHips,
                 synth::ScenarioId::NoOcclusion}) {
    out.push_back({s, synth::BoothKind::Open, false});
    out.push_back({s, synth::BoothKind::WallFloor, true});
    out.push_back({s, synth::BoothKind::WallFloor, false});
  }
  return out;
}

INSTANTIATE_TEST_SUITE_P(Scenarios, GeometryQuality, ::testing::ValuesIn(cases()),
                         [](const ::testing::TestParamInfo<Case>& param_info) {
                           std::string s = case_name(param_info.param);
                           for (char& ch : s)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return s;
                         });

synth::ScenarioId scenario_of_seed(std::uint64_t seed) {
  return synth::all_scenarios()[seed % synth::all_scenarios().size()];
}

// Seeds 1..count, the scenario by seed, each the capture frame alone through
// its own Reconstructor (the background frame on odd seeds when
// `background_on_odd`). The seeds are independent: one worker per core, so
// that `make test` (QUALITY_MET) takes half as long.
std::vector<GeometryRun> run_seeds(std::uint64_t count, synth::BoothKind booth, bool background_on_odd) {
  std::vector<GeometryRun> runs(count);
  const unsigned workers = std::clamp(std::thread::hardware_concurrency(), 1u, 4u);
  std::vector<std::thread> pool;
  for (unsigned w = 0; w < workers; ++w)
    pool.emplace_back([&runs, count, booth, background_on_odd, w, workers] {
      for (std::uint64_t seed = 1 + w; seed <= count; seed += workers) {
        synth::SynthParams params;
        params.scenario = scenario_of_seed(seed);
        params.booth = booth;
        params.seed = seed;
        runs[seed - 1] = test::reconstruct_capture_frame(params, background_on_odd && seed % 2 == 1);
      }
    });
  for (auto& t : pool) t.join();
  return runs;
}

TEST(GeometryQualitySeeds, TheMeshIsValidOn200RandomSeeds) {
  constexpr std::uint64_t kSeeds = 200;
  const std::vector<GeometryRun> runs = run_seeds(kSeeds, synth::BoothKind::Open, false);
  int invalid = 0;
  for (std::uint64_t seed = 1; seed <= kSeeds; ++seed) {
    const auto scenario = scenario_of_seed(seed);
    const GeometryRun& r = runs[seed - 1];
    EXPECT_TRUE(r.ok) << "seed " << seed << ": " << r.error;
    EXPECT_EQ(r.report.visible_spikes, 0) << "seed " << seed << ": visible vertices more than 0.2 m off the seen surface";
    if (!r.ok || !r.report.validity.valid()) {
      ++invalid;
      const auto& v = r.report.validity;
      std::printf("geometry: seed %3llu %-14s invalid: non-manifold edges %d, vertices %d, degenerate %d, "
                  "duplicate %d, filled crossing the occluder %d\n",
                  static_cast<unsigned long long>(seed), std::string(synth::scenario_name(scenario)).c_str(),
                  v.non_manifold_edges, v.non_manifold_vertices, v.degenerate_faces, v.duplicate_faces,
                  v.filled_faces_crossing_occluder);
    }
  }
  std::printf("geometry: %d of %llu random seeds gave an invalid mesh\n", invalid, static_cast<unsigned long long>(kSeeds));
  EXPECT_EQ(invalid, 0);
}

TEST(GeometryQualitySeeds, TheWallBoothsSilhouetteKeepsNoMixedPixelOn60RandomSeeds) {
  // A wall behind the person turns the sensor's mixed pixels at the body's
  // edge into values between body and wall, which pass the segmentation: a
  // silhouette vertex 0.4-0.8 m behind the body (core/depth_filter's flying
  // rules). Wall and floor in view, every scenario, with the empty-booth
  // background on odd seeds and floor-plane removal on even ones.
  constexpr std::uint64_t kSeeds = 60;
  const std::vector<GeometryRun> runs = run_seeds(kSeeds, synth::BoothKind::WallFloor, true);
  int failing = 0;
  double worst_rms_mm = 0;
  for (std::uint64_t seed = 1; seed <= kSeeds; ++seed) {
    const GeometryRun& r = runs[seed - 1];
    const std::string name(synth::scenario_name(scenario_of_seed(seed)));
    EXPECT_TRUE(r.ok) << "seed " << seed << ": " << r.error;
    if (!r.ok) continue;
    EXPECT_EQ(r.report.visible_spikes, 0) << "seed " << seed << " " << name << ": visible vertices more than 0.2 m off";
    EXPECT_LE(r.report.visible_rms_mm, 5.0) << "seed " << seed << " " << name;
    EXPECT_TRUE(r.report.validity.valid()) << "seed " << seed << " " << name;
    worst_rms_mm = std::max(worst_rms_mm, r.report.visible_rms_mm);
    if (r.report.visible_spikes != 0 || r.report.visible_rms_mm > 5.0 || !r.report.validity.valid()) {
      ++failing;
      std::printf("geometry: wall-floor seed %2llu %-14s spikes %d, visible RMS %.2f mm, valid %d\n",
                  static_cast<unsigned long long>(seed), name.c_str(), r.report.visible_spikes,
                  r.report.visible_rms_mm, r.report.validity.valid() ? 1 : 0);
    }
  }
  std::printf("geometry: wall-floor, %d of %llu random seeds off target; worst visible RMS %.2f mm\n", failing,
              static_cast<unsigned long long>(kSeeds), worst_rms_mm);
}

}  // namespace
}  // namespace boothscan::core
