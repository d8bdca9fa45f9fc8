// boothscan — the command-line tool: offline jobs (synth, reconstruct) and the
// operator's client of boothscand.
#include <cstdio>
#include <cstring>
#include <span>

#include "tools/commands.h"

namespace {

void print_help() {
  std::printf("usage: boothscan COMMAND [ARGS]   (boothscan COMMAND --help for details)\n\ncommands:\n");
  for (const auto& command : boothscan::tools::commands())
    std::printf("  %-12s %s\n", command.name, command.summary);
  std::printf(
      "\nexit codes: 0 ok, 1 failure, 2 usage, 3 daemon busy, 4 daemon unreachable, 5 scan failed\n");
}

}  // namespace

int main(int argc, char** argv) {
  using namespace boothscan::tools;
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    print_help();
    return argc < 2 ? kExitUsage : kExitOk;
  }
  if (!std::strcmp(argv[1], "--version")) {
    std::printf("boothscan %s\n", BOOTHSCAN_VERSION);
    return kExitOk;
  }
  for (const auto& command : commands())
    if (!std::strcmp(argv[1], command.name)) return command.run(std::span<char*>(argv + 1, argc - 1));
  std::fprintf(stderr, "boothscan: unknown command '%s' (try boothscan --help)\n", argv[1]);
  return kExitUsage;
}
