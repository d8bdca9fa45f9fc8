#include "tools/synth/scenarios.h"

#include <algorithm>
#include <array>

namespace boothscan::synth {
namespace {

constexpr std::array<ScenarioId, 5> kAll = {ScenarioId::ArmAcross, ScenarioId::BothArms, ScenarioId::HandsOnHips,
                                            ScenarioId::NoOcclusion, ScenarioId::SideStep};
constexpr std::array<std::string_view, 5> kNames = {"arm-across", "both-arms", "hands-on-hips", "no-occlusion",
                                                    "side-step"};

// Arms hanging relaxed beside the body.
constexpr ArmPose kRest{10, 0, 0, 12};
// Forearm across the belly: elbow forward of the flank, forearm turned inward
// and slightly forward so it clears the belly.
constexpr ArmPose kAcrossBelly{8, 28, 72, 95};
// Higher, across the chest (used with kAcrossBelly on the other arm).
constexpr ArmPose kAcrossChest{4, 50, 80, 100};
// Akimbo: upper arm out and down, the forearm folded back in to the hip.
constexpr ArmPose kOnHip{48, 6, 90, 108};

OccluderSpec forearm(bool left) {
  if (left) return {"forearm_left", {Part::ForearmLeft, Part::HandLeft}, Part::UpperArmLeft};
  return {"forearm_right", {Part::ForearmRight, Part::HandRight}, Part::UpperArmRight};
}

double lerp1(double a, double b, double t) { return a + t * (b - a); }
ArmPose lerp_arm(const ArmPose& a, const ArmPose& b, double lift, double turn) {
  return {lerp1(a.abduction_deg, b.abduction_deg, lift), lerp1(a.flexion_deg, b.flexion_deg, lift),
          lerp1(a.rotation_deg, b.rotation_deg, turn), lerp1(a.elbow_deg, b.elbow_deg, lift)};
}

// Smoothstep of s over [from, to]: 0 before, 1 after.
double ease(double s, double from, double to) {
  const double x = std::clamp((s - from) / (to - from), 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

}  // namespace

std::string_view scenario_name(ScenarioId id) noexcept { return kNames[static_cast<std::size_t>(id)]; }

std::optional<ScenarioId> parse_scenario(std::string_view name) noexcept {
  for (std::size_t i = 0; i < kNames.size(); ++i)
    if (kNames[i] == name) return kAll[i];
  return std::nullopt;
}

std::span<const ScenarioId> all_scenarios() noexcept { return kAll; }

Scenario make_scenario(ScenarioId id) {
  Scenario s;
  s.id = id;
  s.start.left = s.start.right = kRest;
  s.end = s.start;
  switch (id) {
    case ScenarioId::ArmAcross:
      s.end.right = kAcrossBelly;
      s.occluders = {forearm(false)};
      break;
    case ScenarioId::BothArms:
      s.end.right = kAcrossBelly;
      s.end.left = kAcrossChest;
      s.occluders = {forearm(false), forearm(true)};
      break;
    case ScenarioId::HandsOnHips:
      s.end.left = s.end.right = kOnHip;
      s.occluders = {forearm(false), forearm(true)};
      break;
    case ScenarioId::NoOcclusion:
      s.end.left = s.end.right = ArmPose{16, 6, 0, 25};
      break;
    case ScenarioId::SideStep:
      s.start.yaw_deg = 24;
      s.end.yaw_deg = 32;
      s.start.root_offset_m = {-0.06, 0, 0};
      s.end.root_offset_m = {0.06, 0, 0};
      s.end.right = kAcrossBelly;
      s.occluders = {forearm(false)};
      break;
  }
  return s;
}

BodyPose pose_at(const Scenario& scenario, double s) {
  const double t = ease(s, 0, 1);
  // The arm first lifts (shoulder and elbow), then turns inward: turning
  // while still low would sweep the hand through the belly.
  const double lift = ease(s, 0, 0.65), turn = ease(s, 0.3, 1);
  const BodyPose& a = scenario.start;
  const BodyPose& b = scenario.end;
  BodyPose p;
  p.root_offset_m = lerp(a.root_offset_m, b.root_offset_m, t);
  p.yaw_deg = lerp1(a.yaw_deg, b.yaw_deg, t);
  p.left = lerp_arm(a.left, b.left, lift, turn);
  p.right = lerp_arm(a.right, b.right, lift, turn);
  return p;
}

}  // namespace boothscan::synth
