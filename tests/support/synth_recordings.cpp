#include "tests/support/synth_recordings.h"

#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>

#include "tools/synth/truth.h"

namespace boothscan::test {

std::string case_name(const TextureCase& c) { return std::string(synth::scenario_name(c.scenario)); }

std::string case_param_name(const TextureCase& c) {
  std::string n = case_name(c) + (c.sway ? "_sway" : "");
  for (char& ch : n)
    if (ch == '-') ch = '_';
  return n;
}

core::CaptureView Recording::capture() const {
  core::CaptureView v;
  v.depth_intrinsics = v.color_intrinsics = out.intrinsics;
  v.depth_mm = depths.empty() ? core::DepthView{} : depths.back();
  v.background_mm = out.background_mm.view();
  v.colors = colors;
  v.depths = depths;
  v.t_us = t_us;
  v.capture_index = out.truth.capture_frame;
  return v;
}

GeometryRun reconstruct_capture_frame(const synth::SynthParams& params, bool use_background) {
  GeometryRun run;
  // The geometry stages read the capture frame only: the 29 frames before it
  // would be most of a seed's time (synth_test checks the frame is the same).
  synth::SynthParams capture_only = params;
  capture_only.capture_frame_only = true;
  auto out = synth::render_sequence(capture_only);
  if (!out) {
    run.error = "synth: " + out.error().message;
    return run;
  }
  core::CaptureView capture;
  capture.depth_intrinsics = capture.color_intrinsics = out->intrinsics;
  capture.registration.registered = true;
  const synth::SynthFrame& frame = out->frames.back();
  capture.depth_mm = frame.depth_mm.view();
  if (use_background) capture.background_mm = out->background_mm.view();
  const core::ColorView colors[1] = {frame.color.view()};
  capture.colors = colors;
  core::Reconstructor reconstructor{core::Limits{}};
  auto model = reconstructor.run(capture);
  if (!model) {
    run.error = "reconstruct: " + model.error().message;
    return run;
  }
  run.stats = *model->stats;
  auto report = core::evaluate_mesh(*model->mesh, synth::ground_truth(*out));
  if (!report) {
    run.error = "evaluate: " + report.error().message;
    return run;
  }
  run.report = *report;
  run.ok = true;
  return run;
}

core::TextureTruth Recording::truth() const {
  core::TextureTruth t;
  t.intrinsics = out.intrinsics;
  t.visible_color = out.truth.visible_color.view();
  t.hidden_color = out.truth.hidden_color.view();
  t.labels = out.truth.labels.view();
  t.hidden_labels = out.truth.hidden_labels.view();
  t.occluder_labels = synth::occluder_label_mask(out.truth);
  t.occluder_parts = occluder_parts;
  t.onset_frames = onsets;
  return t;
}

core::Reconstructor& reconstructor() {
  static core::Reconstructor shared{core::Limits{}};
  return shared;
}

const Recording& recording(const TextureCase& c) {
  static std::map<std::pair<int, bool>, std::unique_ptr<Recording>> cache;
  auto& slot = cache[{static_cast<int>(c.scenario), c.sway}];
  if (slot) return *slot;
  slot = std::make_unique<Recording>();
  synth::SynthParams p;
  p.scenario = c.scenario;
  p.sway = c.sway;
  auto out = synth::render_sequence(p);
  if (!out) {
    std::fprintf(stderr, "synth %s: %s\n", case_name(c).c_str(), out.error().message.c_str());
    return *slot;
  }
  slot->params = p;
  slot->out = std::move(*out);
  for (const auto& f : slot->out.frames) {
    slot->colors.push_back(f.color.view());
    slot->depths.push_back(f.depth_mm.view());
    slot->t_us.push_back(f.t_us);
  }
  (void)synth::texture_truth(slot->out, slot->occluder_parts, slot->onsets);
  return *slot;
}

}  // namespace boothscan::test
