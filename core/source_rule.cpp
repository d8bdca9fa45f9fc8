#include "core/source_rule.h"

namespace boothscan::core {

const char* source_rule_name(SourceRule rule) noexcept {
  switch (rule) {
    case SourceRule::Scout: return "scout";
    case SourceRule::Visibility: return "visibility";
    case SourceRule::Displacement: return "displacement";
  }
  return "unknown";
}

}  // namespace boothscan::core
