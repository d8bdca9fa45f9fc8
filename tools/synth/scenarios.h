// tools/synth/scenarios.h — named motions: a start pose, an end pose (the
// capture pose), and which parts are the occluders whose hidden surface the
// truth describes.
//
//   arm-across     the right forearm swings from beside the body across the belly
//   both-arms      right forearm across the belly, left forearm across the chest
//   hands-on-hips  both hands go to the hips; background shows through the elbow gaps
//   no-occlusion   the arms move a little beside the body, never in front of it
//   side-step      the body is turned ~30 deg and steps sideways while the right
//                  forearm comes across
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "tools/synth/body_model.h"

namespace boothscan::synth {

enum class ScenarioId { ArmAcross, BothArms, HandsOnHips, NoOcclusion, SideStep };

std::string_view scenario_name(ScenarioId id) noexcept;
std::optional<ScenarioId> parse_scenario(std::string_view name) noexcept;
// All scenarios, in the order above.
std::span<const ScenarioId> all_scenarios() noexcept;

struct OccluderSpec {
  std::string name;          // "forearm_right", ...
  std::vector<Part> parts;   // the parts left out of the hidden-surface render
  Part attached_to = Part::Background;  // the part it joins (its upper arm): overlap there is no occlusion
};

struct Scenario {
  ScenarioId id = ScenarioId::ArmAcross;
  BodyPose start, end;                  // end = the capture pose
  std::vector<OccluderSpec> occluders;  // empty for no-occlusion
};

Scenario make_scenario(ScenarioId id);

// The pose at progress `s` in [0, 1], eased so the motion starts and stops
// gently: yaw and offset over the whole span, shoulder abduction/flexion and
// elbow over [0, 0.65], the inward rotation over [0.3, 1].
BodyPose pose_at(const Scenario& scenario, double s);

}  // namespace boothscan::synth
