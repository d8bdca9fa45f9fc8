// A Tracker reused from capture to capture (as the daemon reuses it) gives
// each capture the same result as a fresh one: nothing an earlier capture
// left in its buffers reaches the next.
#include <gtest/gtest.h>

#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "core/reconstructor.h"
#include "core/track.h"
#include "tests/support/synth_recordings.h"

namespace boothscan::core {
namespace {

struct Case {
  test::TextureCase c;
  std::unique_ptr<Mesh> mesh;
  FrameSequence frames;
};

std::vector<Case>& cases() {
  static std::vector<Case> all = [] {
    std::vector<Case> v;
    const Limits limits;
    Reconstructor reconstructor(limits);
    for (const test::TextureCase& c : test::kTextureCases) {
      const test::Recording& rec = test::recording(c);
      const CaptureView capture = rec.capture();
      auto model = reconstructor.run(capture);
      if (!model) {
        ADD_FAILURE() << test::case_name(c) << ": " << model.error().message;
        continue;
      }
      Case k;
      k.c = c;
      k.mesh = std::make_unique<Mesh>(*model->mesh);
      k.frames.depth_intrinsics = capture.depth_intrinsics;
      k.frames.color_intrinsics = capture.color_intrinsics;
      k.frames.registration = capture.registration;
      k.frames.colors = capture.colors;
      k.frames.depths = capture.depths;
      k.frames.capture_index = capture.capture_index;
      v.push_back(std::move(k));
    }
    return v;
  }();
  return all;
}

// Everything a run leaves for the texture stage: each face's source frame,
// and each hole's onset, source and motion into every frame.
struct Outcome {
  std::vector<std::int16_t> face_frame;
  std::vector<int> onsets, sources;
  std::vector<float> motion;
  bool operator==(const Outcome&) const = default;
};

Outcome outcome(Tracker& tracker, const Case& k) {
  Outcome o;
  auto r = tracker.run(*k.mesh, k.frames, TrackParams{});
  EXPECT_TRUE(r.has_value()) << (r ? "" : r.error().message);
  if (!r) return o;
  o.face_frame.assign(tracker.face_frame().begin(), tracker.face_frame().end());
  for (const HoleTrack& h : tracker.holes()) {
    o.onsets.push_back(h.onset_frame);
    o.sources.push_back(h.source_frame);
    for (int f = 0; f < static_cast<int>(k.frames.colors.size()); ++f) {
      const SwayMap& map = tracker.motion(h.hole, f);
      o.motion.insert(o.motion.end(), std::begin(map.m), std::end(map.m));
      o.motion.insert(o.motion.end(), {map.dz[0], map.dz[1], map.z0, map.z_lo, map.z_hi});
    }
  }
  return o;
}

TEST(TrackState, ACaptureAfterAnotherEqualsTheSameCaptureOnAFreshTracker) {
  ASSERT_EQ(cases().size(), test::kTextureCases.size());
  const Limits limits;
  int compared = 0;
  for (const Case& b : cases()) {
    Tracker fresh(limits);
    const Outcome want = outcome(fresh, b);
    ASSERT_FALSE(want.face_frame.empty()) << test::case_name(b.c);
    for (const Case& a : cases()) {
      if (&a == &b) continue;
      Tracker reused(limits);
      outcome(reused, a);
      EXPECT_TRUE(outcome(reused, b) == want)
          << test::case_name(b.c) << (b.c.sway ? " (sway)" : "") << " after " << test::case_name(a.c)
          << (a.c.sway ? " (sway)" : "") << " differs from a fresh tracker's";
      ++compared;
    }
  }
  EXPECT_EQ(compared, 30);
}

}  // namespace
}  // namespace boothscan::core
