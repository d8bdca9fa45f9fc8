// core/source_rule.h — how the texture stage chooses the frame a recovered
// face takes its colour from (the choice is a configuration key, so it lives
// apart from the tracker that implements it).
#pragma once

#include <array>
#include <cstdint>

namespace boothscan::core {

enum class SourceRule : std::uint8_t {
  Scout,         // paper §6.1: one source frame per hole, from the scouting point
  Visibility,    // per face: the latest frame whose depth sees it (needs per-frame depth)
  Displacement,  // per hole: the latest frame where the part left its capture footprint (colour only)
};

// Every rule, the default first (the order --help and the config list them).
inline constexpr std::array<SourceRule, 3> kSourceRules{SourceRule::Visibility, SourceRule::Scout,
                                                        SourceRule::Displacement};

// "scout", "visibility", "displacement" (config and scan.json spelling).
const char* source_rule_name(SourceRule rule) noexcept;

}  // namespace boothscan::core
