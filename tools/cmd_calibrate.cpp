// boothscan calibrate — records the empty booth's background depth.
#include <cstdio>
#include <span>
#include <string>

#include "tools/commands.h"
#include "tools/control_client.h"

namespace boothscan::tools {

int run_calibrate(std::span<char*> args) {
  CommonOptions options;
  std::vector<std::string> rest;
  // Averaging takes about a second; a daemon busy with a scan answers busy at once.
  if (auto parsed = parse_common_options(args, 60000, options, rest); !parsed)
    return usage_error("calibrate", parsed.error());
  if (options.help) {
    std::printf(
        "usage: boothscan calibrate [--json] [--socket PATH]\n"
        "\n"
        "With the booth empty, asks the daemon to record the background depth,\n"
        "averaged over about a second of frames. It is kept in the state directory\n"
        "and used to separate the person from the booth in every later scan;\n"
        "boothscan status shows how old it is. Run it again when the booth changes.\n"
        "\noptions:\n%s"
        "\nexit codes: 0 ok, 3 a scan is running, 4 daemon unreachable, 1 other failures\n",
        kCommonOptionsHelp);
    return kExitOk;
  }
  if (!rest.empty()) return usage_error("calibrate", "unexpected argument '" + rest.front() + "'");
  auto response =
      options.json ? call({{"cmd", "calibrate"}}, options.call) : call_ok({{"cmd", "calibrate"}}, options.call);
  if (!response) return report_error("calibrate", response.error());
  if (options.json) {
    std::printf("%s\n", response->dump().c_str());
    return (*response)["ok"].get<bool>() ? kExitOk : exit_code_for_error(response->value("error", ""));
  }
  const auto background = response->value("background", nlohmann::json::object());
  std::printf("background recorded: %d frames over %.1f s, %.0f%% of pixels with depth, kept in %s\n",
              background.value("frames", 0), background.value("duration_s", 0.0),
              100.0 * background.value("valid_fraction", 0.0), background.value("path", "?").c_str());
  return kExitOk;
}

}  // namespace boothscan::tools
