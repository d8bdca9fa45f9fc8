// Texture stage figures (printed, nothing asserted): track + texture on the
// pipeline's mesh of each synth texture case (30 frames, 640x480), warm,
// median of repeated runs on one thread; and the preview render.
#include <opencv2/core.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "core/preview.h"
#include "core/reconstructor.h"
#include "core/texture.h"
#include "core/track.h"
#include "tests/support/synth_recordings.h"

namespace {

using namespace boothscan;
using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

double ms(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

}  // namespace

int main() {
  cv::setNumThreads(1);  // "on one core": OpenCV would otherwise spread LK and pyramids over threads
  constexpr int kRepeats = 15;
  const core::Limits limits;
  core::Reconstructor reconstructor(limits);
  core::Tracker tracker(limits);
  core::Texturer texturer(limits);
  core::PreviewRenderer preview;
  std::printf("%-11s %-5s %9s %9s %9s %11s %7s\n", "scenario", "sway", "track_ms", "texture_ms", "stage_ms",
              "preview_ms", "faces");
  for (const test::TextureCase& c : test::kTextureCases) {
    const test::Recording& rec = test::recording(c);
    const core::CaptureView capture = rec.capture();
    auto model = reconstructor.run(capture);
    if (!model) {
      std::printf("%s: %s\n", test::case_name(c).c_str(), model.error().message.c_str());
      return 1;
    }
    core::FrameSequence frames;
    frames.depth_intrinsics = capture.depth_intrinsics;
    frames.color_intrinsics = capture.color_intrinsics;
    frames.registration = capture.registration;
    frames.colors = capture.colors;
    frames.depths = capture.depths;
    frames.capture_index = capture.capture_index;
    std::vector<double> track_ms, texture_ms, stage_ms, preview_ms;
    for (int r = 0; r < kRepeats + 1; ++r) {
      const auto t0 = Clock::now();
      auto tr = tracker.run(*model->mesh, frames, core::TrackParams{});
      const auto t1 = Clock::now();
      auto tx = texturer.run(*model->mesh, frames, tracker);
      const auto t2 = Clock::now();
      auto pv = preview.render(*model->mesh, texturer.texturing());
      const auto t3 = Clock::now();
      if (!tr || !tx || !pv) {
        std::printf("%s: stage failed\n", test::case_name(c).c_str());
        return 1;
      }
      if (r == 0) continue;  // cold
      track_ms.push_back(ms(t0, t1));
      texture_ms.push_back(ms(t1, t2));
      stage_ms.push_back(ms(t0, t2));
      preview_ms.push_back(ms(t2, t3));
    }
    std::printf("%-11s %-5s %9.2f %9.2f %9.2f %11.2f %7d\n", test::case_name(c).c_str(), c.sway ? "yes" : "no",
                median(track_ms), median(texture_ms), median(stage_ms), median(preview_ms), model->stats->faces);
  }
  return 0;
}
