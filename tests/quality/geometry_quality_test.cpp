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

TEST(GeometryQualitySeeds, TheMeshIsValidOn200RandomSeeds) {
  // The seeds are independent (each its own render and Reconstructor): one
  // worker per core, so that `make test` (QUALITY_MET) takes half as long.
  constexpr std::uint64_t kSeeds = 200;
  std::vector<GeometryRun> runs(kSeeds);
  const unsigned workers = std::clamp(std::thread::hardware_concurrency(), 1u, 4u);
  std::vector<std::thread> pool;
  for (unsigned w = 0; w < workers; ++w)
    pool.emplace_back([&runs, w, workers] {
      for (std::uint64_t seed = 1 + w; seed <= kSeeds; seed += workers) {
        synth::SynthParams params;
        params.scenario = synth::all_scenarios()[seed % synth::all_scenarios().size()];
        params.booth = synth::BoothKind::Open;
        params.seed = seed;
        runs[seed - 1] = test::reconstruct_capture_frame(params, false);
      }
    });
  for (auto& t : pool) t.join();
  int invalid = 0;
  for (std::uint64_t seed = 1; seed <= kSeeds; ++seed) {
    const auto scenario = synth::all_scenarios()[seed % synth::all_scenarios().size()];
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

}  // namespace
}  // namespace boothscan::core
