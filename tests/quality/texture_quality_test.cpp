// Stages 11-12 (track, texture) on synth sequences, measured against the
// synth ground truth. Meshes: built from the synth truth (the capture frame's
// noise-free visible depth as a grid, plus the hidden surface behind each
// occluder as hole k), not from the pipeline, so these figures isolate
// tracking and texturing from the geometry stages.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <vector>

#include "core/preview.h"
#include "core/texture.h"
#include "core/texture_metrics.h"
#include "core/track.h"
#include "tools/synth/synth.h"

namespace boothscan::core {
namespace {

using synth::Part;
using synth::ScenarioId;
using synth::SynthOutput;
using synth::SynthParams;

bool in_parts(std::uint8_t label, const std::vector<Part>& parts) {
  return std::find(parts.begin(), parts.end(), static_cast<Part>(label)) != parts.end();
}

// The occluder (index) whose part covers `label`, or -1.
int occluder_of(const synth::SynthTruth& t, std::uint8_t label) {
  for (std::size_t o = 0; o < t.occluders.size(); ++o)
    if (in_parts(label, t.occluders[o].parts)) return static_cast<int>(o);
  return -1;
}

// Grid mesh of the truth: visible layer (hole 0, occluder ids on occluder
// pixels) and, behind each occluder o, the hidden body as hole o+1.
void truth_mesh(const SynthOutput& out, int step, Mesh& mesh) {
  const synth::SynthTruth& t = out.truth;
  const Intrinsics& k = out.intrinsics;
  const int w = k.width, h = k.height;
  mesh.clean_keep_reservation();
  std::vector<Mesh::VertexHandle> vis(static_cast<std::size_t>(w * h)), hid(static_cast<std::size_t>(w * h));
  std::vector<int> hid_occ(static_cast<std::size_t>(w * h), -1);
  auto lift = [&](int u, int v, std::uint16_t d) {
    const double z = d / 1000.0;
    auto vh = mesh.add_vertex(Mesh::Point((u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z));
    mesh.data(vh).pixel = OpenMesh::Vec2f(static_cast<float>(u), static_cast<float>(v));
    return vh;
  };
  for (int v = 0; v < h; v += step)
    for (int u = 0; u < w; u += step) {
      const std::size_t i = static_cast<std::size_t>(v * w + u);
      const std::uint8_t label = t.labels.at(u, v);
      if (label != 0 && t.visible_depth_mm.at(u, v) != 0) {
        vis[i] = lift(u, v, t.visible_depth_mm.at(u, v));
        const int o = occluder_of(t, label);
        if (o >= 0) mesh.data(vis[i]).occluder = static_cast<std::uint8_t>(o + 1);
      }
      const int o = occluder_of(t, label);
      const std::uint8_t behind = t.hidden_labels.at(u, v);
      if (o >= 0 && behind != 0 && occluder_of(t, behind) < 0 &&
          behind != static_cast<std::uint8_t>(t.occluders[static_cast<std::size_t>(o)].attached_to) &&
          t.hidden_depth_mm.at(u, v) != 0) {
        hid[i] = lift(u, v, t.hidden_depth_mm.at(u, v));
        mesh.data(hid[i]).kind = VertexKind::Filled;
        hid_occ[i] = o;
      }
    }
  auto layer = [&](std::vector<Mesh::VertexHandle>& at, bool hidden) {
    for (int v = 0; v + step < h; v += step)
      for (int u = 0; u + step < w; u += step) {
        const std::size_t ia = static_cast<std::size_t>(v * w + u), ib = ia + static_cast<std::size_t>(step),
                          ic = ia + static_cast<std::size_t>(step * w), id = ic + static_cast<std::size_t>(step);
        auto a = at[ia], b = at[ib], c = at[ic], d = at[id];
        if (!(a.is_valid() && b.is_valid() && c.is_valid() && d.is_valid())) continue;
        // No face across a depth step (arm edge against the body).
        double zmin = 1e9, zmax = 0;
        for (auto x : {a, b, c, d}) zmin = std::min(zmin, mesh.point(x)[2]), zmax = std::max(zmax, mesh.point(x)[2]);
        if (zmax - zmin > 0.04) continue;
        const int hole = hidden ? hid_occ[ia] + 1 : 0;
        for (auto f : {mesh.add_face(a, c, b), mesh.add_face(b, c, d)})
          if (f.is_valid()) mesh.data(f).hole = static_cast<std::uint16_t>(hole);
      }
  };
  layer(vis, false);
  layer(hid, true);
}

struct Case {
  ScenarioId scenario;
  bool sway;
};

struct Sequence {
  SynthOutput out;
  std::vector<ColorView> colors;
  std::vector<DepthView> depths;
  Mesh mesh;
  FrameSequence frames() const {
    FrameSequence f;
    f.depth_intrinsics = f.color_intrinsics = out.intrinsics;
    f.colors = colors;
    f.depths = depths;
    f.capture_index = out.truth.capture_frame;
    return f;
  }
  TextureTruth truth() const {
    TextureTruth t;
    t.intrinsics = out.intrinsics;
    t.visible_color = out.truth.visible_color.view();
    t.hidden_color = out.truth.hidden_color.view();
    t.labels = out.truth.labels.view();
    t.hidden_labels = out.truth.hidden_labels.view();
    for (const auto& o : out.truth.occluders)
      for (Part p : o.parts) t.occluder_labels |= std::uint64_t{1} << static_cast<int>(p);
    return t;
  }
};

const Sequence& sequence(Case c) {
  static std::map<std::pair<int, bool>, std::unique_ptr<Sequence>> cache;
  auto& slot = cache[{static_cast<int>(c.scenario), c.sway}];
  if (!slot) {
    SynthParams p;
    p.scenario = c.scenario;
    p.sway = c.sway;
    auto out = synth::render_sequence(p);
    EXPECT_TRUE(out.has_value()) << (out ? "" : out.error().message);
    slot = std::make_unique<Sequence>();
    if (out) slot->out = std::move(*out);
    for (const auto& f : slot->out.frames) {
      slot->colors.push_back(f.color.view());
      slot->depths.push_back(f.depth_mm.view());
    }
    reserve_mesh(slot->mesh, Limits{});
    truth_mesh(slot->out, 3, slot->mesh);
  }
  return *slot;
}

struct Outcome {
  TrackStats track;
  TextureStats texture;
  TextureQuality quality;
  std::vector<HoleTrack> holes;
  double median_ms = 0;
};

Outcome run_case(Case c, SourceRule rule, bool sway_comp = true, int repeats = 3,
                 SwayModel model = TrackParams{}.sway_model) {
  const Sequence& s = sequence(c);
  static Tracker tracker{Limits{}};
  static Texturer texturer{Limits{}};
  TrackParams tp;
  tp.rule = rule;
  tp.compensate_sway = sway_comp;
  tp.sway_model = model;
  Outcome o;
  std::vector<double> ms;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    auto ts = tracker.run(s.mesh, s.frames(), tp);
    EXPECT_TRUE(ts.has_value()) << (ts ? "" : ts.error().message);
    if (!ts) return o;
    auto xs = texturer.run(s.mesh, s.frames(), tracker);
    EXPECT_TRUE(xs.has_value()) << (xs ? "" : xs.error().message);
    if (!xs) return o;
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    o.track = *ts;
    o.texture = *xs;
  }
  std::sort(ms.begin(), ms.end());
  o.median_ms = ms[ms.size() / 2];
  o.holes.assign(tracker.holes().begin(), tracker.holes().end());
  auto q = evaluate_texture(s.mesh, texturer.texturing(), s.truth());
  EXPECT_TRUE(q.has_value()) << (q ? "" : q.error().message);
  if (q) o.quality = *q;
  return o;
}

const char* rule_name(SourceRule r) {
  switch (r) {
    case SourceRule::Scout: return "scout";
    case SourceRule::Visibility: return "visibility";
    case SourceRule::Displacement: return "displacement";
  }
  return "?";
}

constexpr Case kCases[] = {{ScenarioId::ArmAcross, false}, {ScenarioId::ArmAcross, true},
                           {ScenarioId::BothArms, false},  {ScenarioId::BothArms, true},
                           {ScenarioId::SideStep, false},  {ScenarioId::SideStep, true}};

void print_row(Case c, SourceRule rule, const char* note, const Outcome& o) {
  const Sequence& s = sequence(c);
  std::printf("%-10s sway=%d %-12s %-8s rec_mae=%5.2f occ_like=%5.2f%% vis_mae=%4.2f unseen=%4d/%4d mats=%d %5.2f ms |",
              std::string(synth::scenario_name(c.scenario)).c_str(), c.sway, rule_name(rule), note,
              o.quality.recovered_mae_mean, 100 * o.quality.occluder_like_fraction, o.quality.visible_mae_mean,
              o.track.unseen_faces, o.track.unseen_faces + o.track.recovered_faces, o.texture.materials, o.median_ms);
  for (const HoleTrack& h : o.holes) {
    const int truth = h.hole - 1 < static_cast<int>(s.out.truth.occluders.size())
                          ? s.out.truth.occluders[static_cast<std::size_t>(h.hole - 1)].onset_frame
                          : -1;
    std::printf(" hole %d: onset %d (truth %d) src %d feat %d/%d border %d sway %.1fpx;", h.hole, h.onset_frame,
                truth, h.source_frame, h.features_alive, h.features, h.border_features, h.sway_px);
  }
  std::printf("\n");
}

TEST(TextureQuality, ComparesSourceRulesOnSynthScenarios) {
  for (const Case& c : kCases)
    for (SourceRule rule : {SourceRule::Scout, SourceRule::Visibility, SourceRule::Displacement}) {
      print_row(c, rule, "", run_case(c, rule));
      if (rule != SourceRule::Displacement && c.sway) {
        print_row(c, rule, "no-comp", run_case(c, rule, false));
        print_row(c, rule, "simil", run_case(c, rule, true, 3, SwayModel::Similarity));
        print_row(c, rule, "affine", run_case(c, rule, true, 3, SwayModel::Affine));
      }
    }
}

// Targets of the default rule (TrackParams{}), default noise, 30 frames.
TEST(TextureQuality, DefaultRuleMeetsTheColourTargets) {
  for (const Case& c : kCases) {
    const Outcome o = run_case(c, TrackParams{}.rule);
    print_row(c, TrackParams{}.rule, "default", o);
    const char* name = synth::scenario_name(c.scenario).data();
    EXPECT_LE(o.quality.recovered_mae_mean, 10.0) << name << " sway " << c.sway << ": recovered colour error";
    EXPECT_LT(o.quality.occluder_like_fraction, 0.02) << name << " sway " << c.sway << ": texels like the occluder";
    EXPECT_LE(o.quality.visible_mae_mean, 6.0) << name << " sway " << c.sway << ": visible colour error";
    EXPECT_GT(o.quality.recovered_px, 0) << name << ": no recovered pixel measured";
  }
}

// The paper's rule: the onset it finds against the synth truth.
TEST(TextureQuality, ScoutOnsetIsWithinAFrameOfTheTruth) {
  for (const Case& c : kCases) {
    const Outcome o = run_case(c, SourceRule::Scout, true, 1);
    const Sequence& s = sequence(c);
    for (const HoleTrack& h : o.holes) {
      const int truth = s.out.truth.occluders[static_cast<std::size_t>(h.hole - 1)].onset_frame;
      EXPECT_NEAR(h.onset_frame, truth, 1) << synth::scenario_name(c.scenario) << " sway " << c.sway << " hole "
                                           << h.hole << ": onset " << h.onset_frame << ", truth " << truth;
    }
  }
}

}  // namespace
}  // namespace boothscan::core
