// Placeholder until tools/synth lands (replaced in the same series of commits).
#include <cstdio>
#include <span>

namespace boothscan::tools {
int run_synth(std::span<char*>) {
  std::fprintf(stderr, "boothscan synth: not built yet\n");
  return 1;
}
}  // namespace boothscan::tools
