// boothscan capture — triggers a scan in boothscand, as the booth's button does.
#include <cstdio>
#include <span>
#include <string>

#include "tools/commands.h"
#include "tools/control_client.h"

namespace boothscan::tools {

int run_capture(std::span<char*> args) {
  CommonOptions options;
  std::vector<std::string> rest;
  bool wait = false;
  if (auto parsed = parse_common_options(args, 10000, options, rest); !parsed)
    return usage_error("capture", parsed.error());
  for (const auto& arg : rest) {
    if (arg == "--wait")
      wait = true;
    else
      return usage_error("capture", "unexpected argument '" + arg + "'");
  }
  if (options.help) {
    std::printf(
        "usage: boothscan capture [--wait] [--json] [--socket PATH]\n"
        "\n"
        "Triggers a scan: the daemon freezes its last frames and reconstructs them.\n"
        "Without --wait it returns once the daemon has accepted the trigger; with\n"
        "--wait it returns when the scan is written (or has failed) and prints the\n"
        "scan's id and directory.\n"
        "\noptions:\n"
        "  --wait           wait for the scan to finish (default timeout 600 s)\n"
        "%s"
        "\nexit codes: 0 ok, 3 a scan is already running, 4 daemon unreachable,\n"
        "5 the scan failed, 1 other failures\n",
        kCommonOptionsHelp);
    return kExitOk;
  }
  // Waiting covers a whole reconstruction; without --wait the answer is immediate.
  bool timeout_given = false;
  for (std::size_t i = 1; i < args.size(); ++i)
    if (std::string(args[i]).rfind("--timeout", 0) == 0) timeout_given = true;
  if (wait && !timeout_given) options.call.timeout_ms = 600000;

  nlohmann::json request = {{"cmd", "capture"}};
  if (wait) request["wait"] = true;
  auto response = options.json ? call(request, options.call) : call_ok(request, options.call);
  if (!response) return report_error("capture", response.error());
  if (options.json) {
    std::printf("%s\n", response->dump().c_str());
    return (*response)["ok"].get<bool>() ? kExitOk : exit_code_for_error(response->value("error", ""));
  }
  const auto& r = *response;
  const std::string scan = r.value("scan", "");
  if (!wait) {
    std::printf(scan.empty() ? "capture started\n" : "capture started: scan %s\n", scan.c_str());
    return kExitOk;
  }
  double total_ms = 0;
  if (r.contains("timings_ms") && r["timings_ms"].is_object())
    for (const auto& [stage, ms] : r["timings_ms"].items())
      if (ms.is_number()) total_ms += ms.get<double>();
  std::printf("scan %s written to %s", scan.c_str(), r.value("path", "?").c_str());
  if (total_ms > 0) std::printf(" (%.0f ms)", total_ms);
  std::printf("\n");
  return kExitOk;
}

}  // namespace boothscan::tools
