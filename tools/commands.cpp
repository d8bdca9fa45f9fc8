#include "tools/commands.h"

namespace boothscan::tools {

int run_synth(std::span<char*> args);
int run_reconstruct(std::span<char*> args);

std::span<const Command> commands() {
  static const Command table[] = {
      {"synth", "write a synthetic booth recording with ground truth", run_synth},
      {"reconstruct", "model a recording offline: OBJ + MTL + textures + scan.json", run_reconstruct},
  };
  return table;
}

}  // namespace boothscan::tools
