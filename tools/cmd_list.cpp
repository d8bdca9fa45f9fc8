// boothscan list — the complete scans the daemon has stored, oldest first.
#include <cstdio>
#include <span>
#include <string>

#include "tools/commands.h"
#include "tools/control_client.h"

namespace boothscan::tools {

int run_list(std::span<char*> args) {
  CommonOptions options;
  std::vector<std::string> rest;
  if (auto parsed = parse_common_options(args, 10000, options, rest); !parsed)
    return usage_error("list", parsed.error());
  if (options.help) {
    std::printf(
        "usage: boothscan list [--json] [--socket PATH]\n"
        "\n"
        "Prints one line per complete scan, oldest first: id, time (UTC), directory.\n"
        "\noptions:\n%s",
        kCommonOptionsHelp);
    return kExitOk;
  }
  if (!rest.empty()) return usage_error("list", "unexpected argument '" + rest.front() + "'");
  auto response = options.json ? call({{"cmd", "list"}}, options.call) : call_ok({{"cmd", "list"}}, options.call);
  if (!response) return report_error("list", response.error());
  if (options.json) {
    std::printf("%s\n", response->dump().c_str());
    return (*response)["ok"].get<bool>() ? kExitOk : exit_code_for_error(response->value("error", ""));
  }
  const auto scans = response->value("scans", nlohmann::json::array());
  if (!scans.is_array()) return report_error("list", {kExitFailure, "daemon: \"scans\" is not a list"});
  for (const auto& scan : scans) {
    if (!scan.is_object()) continue;
    std::printf("%s  %s  %s\n", scan.value("id", "?").c_str(), scan.value("time", "-").c_str(),
                scan.value("path", "?").c_str());
  }
  return kExitOk;
}

}  // namespace boothscan::tools
