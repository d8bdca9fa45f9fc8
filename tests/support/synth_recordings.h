// tests/support/synth_recordings.h — synth recordings rendered in memory once
// per process, as CaptureViews for the pipeline and TextureTruth for
// core/texture_metrics: the texture-recovery cases of the integration tests
// and the texture benchmark.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/metrics.h"
#include "core/reconstructor.h"
#include "core/texture_metrics.h"
#include "tools/synth/synth.h"

namespace boothscan::test {

struct TextureCase {
  synth::ScenarioId scenario = synth::ScenarioId::ArmAcross;
  bool sway = false;
};

// arm-across, both-arms, side-step, each without and with sway.
inline constexpr std::array<TextureCase, 6> kTextureCases{{{synth::ScenarioId::ArmAcross, false},
                                                          {synth::ScenarioId::ArmAcross, true},
                                                          {synth::ScenarioId::BothArms, false},
                                                          {synth::ScenarioId::BothArms, true},
                                                          {synth::ScenarioId::SideStep, false},
                                                          {synth::ScenarioId::SideStep, true}}};

std::string case_name(const TextureCase& c);  // "arm-across"
std::string case_param_name(const TextureCase& c);  // "arm_across_sway": a gtest parameter name

struct Recording {
  synth::SynthParams params;  // what `out` was rendered from
  synth::SynthOutput out;
  std::vector<core::ColorView> colors;
  std::vector<core::DepthView> depths;
  std::vector<std::int64_t> t_us;
  std::vector<std::uint64_t> occluder_parts;
  std::vector<int> onsets;
  core::CaptureView capture() const;  // every frame, the last is the capture frame
  core::TextureTruth truth() const;
};

// A geometry case: `params` rendered (the capture frame is the last of the
// sequence: its pose depends on the length of the motion), that frame alone
// reconstructed (registered; with the empty-booth background when
// `use_background`) with the default Limits, and measured against synth's
// ground truth. `ok` false and `error` say which step failed (the callers
// assert on it: this file is linked into the benchmarks too, without gtest).
struct GeometryRun {
  bool ok = false;
  std::string error;
  core::ReconstructStats stats;
  core::QualityReport report;
};
GeometryRun reconstruct_capture_frame(const synth::SynthParams& params, bool use_background);

// One Reconstructor with the default Limits for the process (a few hundred
// MB of fixed buffers: the texture cases share it). Not for threads.
core::Reconstructor& reconstructor();

// Rendered on first use (30 frames, 640x480, default noise, seed 1), then
// cached for the life of the process. Aborts the test (ADD_FAILURE) and
// returns an empty recording if synth fails.
const Recording& recording(const TextureCase& c);

}  // namespace boothscan::test
