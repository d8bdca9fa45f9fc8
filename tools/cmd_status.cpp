// boothscan status — the daemon's state, background calibration and last scan.
#include <cmath>
#include <cstdio>
#include <span>
#include <string>

#include "tools/commands.h"
#include "tools/control_client.h"

namespace boothscan::tools {
namespace {

// "45 s", "12 min", "3 h 5 min", "2 d 4 h": enough to judge whether a
// background is stale.
std::string age_text(double seconds) {
  const long long s = std::llround(std::max(0.0, seconds));
  if (s < 60) return std::to_string(s) + " s";
  if (s < 3600) return std::to_string(s / 60) + " min";
  if (s < 86400) return std::to_string(s / 3600) + " h " + std::to_string(s % 3600 / 60) + " min";
  return std::to_string(s / 86400) + " d " + std::to_string(s % 86400 / 3600) + " h";
}

}  // namespace

int run_status(std::span<char*> args) {
  CommonOptions options;
  std::vector<std::string> rest;
  if (auto parsed = parse_common_options(args, 10000, options, rest); !parsed)
    return usage_error("status", parsed.error());
  if (options.help) {
    std::printf(
        "usage: boothscan status [--json] [--socket PATH]\n"
        "\n"
        "Asks boothscand for its state (ready, capturing, reconstructing, writing,\n"
        "degraded, ...), whether an empty-booth background is recorded and how old it\n"
        "is, the newest scan and how many are stored.\n"
        "\noptions:\n%s",
        kCommonOptionsHelp);
    return kExitOk;
  }
  if (!rest.empty()) return usage_error("status", "unexpected argument '" + rest.front() + "'");
  auto response = options.json ? call({{"cmd", "status"}}, options.call) : call_ok({{"cmd", "status"}}, options.call);
  if (!response) return report_error("status", response.error());
  if (options.json) {
    std::printf("%s\n", response->dump().c_str());
    return (*response)["ok"].get<bool>() ? kExitOk : exit_code_for_error(response->value("error", ""));
  }
  const auto& r = *response;
  std::printf("state:       %s%s\n", r.value("state", "?").c_str(), r.value("busy", false) ? " (busy)" : "");
  if (r.contains("detail") && r["detail"].is_string()) std::printf("detail:      %s\n", r["detail"].get<std::string>().c_str());
  const auto background = r.value("background", nlohmann::json::object());
  if (background.value("set", false)) {
    if (background.contains("age_s") && background["age_s"].is_number())
      std::printf("background:  set, %s old\n", age_text(background["age_s"].get<double>()).c_str());
    else
      std::printf("background:  set\n");
  } else {
    std::printf("background:  not set (run boothscan calibrate with the booth empty)\n");
  }
  const auto last = r.value("last_scan", nlohmann::json());
  std::printf("last scan:   %s\n", last.is_string() ? last.get<std::string>().c_str() : "none");
  std::printf("scans:       %lld\n", r.value("scans", 0LL));
  const auto failure = r.value("last_failure", nlohmann::json());
  if (failure.is_object())
    std::printf("last failure: scan %s, %s ago: %s\n", failure.value("scan", "?").c_str(),
                age_text(failure.value("age_s", 0.0)).c_str(), failure.value("message", "").c_str());
  const auto faults = r.value("camera_faults", nlohmann::json::array());
  for (const auto& fault : faults)
    if (fault.is_string()) std::printf("camera fault: %s\n", fault.get<std::string>().c_str());
  if (r.contains("uptime_s") && r["uptime_s"].is_number())
    std::printf("uptime:      %s\n", age_text(r["uptime_s"].get<double>()).c_str());
  if (r.contains("version") && r["version"].is_string())
    std::printf("version:     %s\n", r["version"].get<std::string>().c_str());
  return kExitOk;
}

}  // namespace boothscan::tools
