// tools/commands.h — the boothscan CLI's subcommands.
//
// Each subcommand lives in its own tools/cmd_<name>.cpp and has the shape
// int run_<name>(std::span<char*> args), args[0] being the subcommand's name.
// Exit codes are shared by all subcommands (documented in the README).
#pragma once

#include <span>

namespace boothscan::tools {

enum ExitCode : int {
  kExitOk = 0,
  kExitFailure = 1,      // the job failed (message on stderr)
  kExitUsage = 2,        // bad command line
  kExitBusy = 3,         // the daemon is busy with another scan
  kExitUnreachable = 4,  // the daemon's control socket cannot be reached
  kExitScanFailed = 5,   // the daemon ran the scan and it failed
};

struct Command {
  const char* name;
  const char* summary;
  int (*run)(std::span<char*> args);
};

// All subcommands, in the order `boothscan --help` lists them.
std::span<const Command> commands();

}  // namespace boothscan::tools
