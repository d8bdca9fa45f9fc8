#include "tools/commands.h"

namespace boothscan::tools {

int run_synth(std::span<char*> args);

std::span<const Command> commands() {
  static const Command table[] = {
      {"synth", "write a synthetic booth recording with ground truth", run_synth},
  };
  return table;
}

}  // namespace boothscan::tools
