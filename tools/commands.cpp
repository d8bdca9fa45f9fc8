#include "tools/commands.h"

namespace boothscan::tools {

int run_synth(std::span<char*> args);
int run_reconstruct(std::span<char*> args);
int run_capture(std::span<char*> args);
int run_calibrate(std::span<char*> args);
int run_status(std::span<char*> args);
int run_list(std::span<char*> args);
int run_get(std::span<char*> args);
int run_hal_probe(std::span<char*> args);

std::span<const Command> commands() {
  static const Command table[] = {
      {"capture", "trigger a scan in boothscand (--wait: until it is written)", run_capture},
      {"calibrate", "record the empty booth's background depth", run_calibrate},
      {"status", "the daemon's state, background and last scan", run_status},
      {"list", "the stored scans", run_list},
      {"get", "a scan's directory, or the scan as a tar stream (--tar)", run_get},
      {"hal-probe", "list the configured cameras, button and LED; stream a few frames", run_hal_probe},
      {"synth", "write a synthetic booth recording with ground truth", run_synth},
      {"reconstruct", "model a recording offline: OBJ + MTL + textures + scan.json", run_reconstruct},
  };
  return table;
}

}  // namespace boothscan::tools
