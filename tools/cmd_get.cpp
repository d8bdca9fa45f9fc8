// boothscan get — where a scan is, or the scan itself as a tar stream.
#include <unistd.h>

#include <cstdio>
#include <span>
#include <string>

#include "tools/commands.h"
#include "tools/control_client.h"
#include "tools/ustar.h"

namespace boothscan::tools {

int run_get(std::span<char*> args) {
  CommonOptions options;
  std::vector<std::string> rest;
  bool tar = false;
  std::string id;
  if (auto parsed = parse_common_options(args, 10000, options, rest); !parsed)
    return usage_error("get", parsed.error());
  for (const auto& arg : rest) {
    if (arg == "--tar")
      tar = true;
    else if (!arg.empty() && arg[0] == '-')
      return usage_error("get", "unknown option '" + arg + "'");
    else if (id.empty())
      id = arg;
    else
      return usage_error("get", "unexpected argument '" + arg + "'");
  }
  if (options.help) {
    std::printf(
        "usage: boothscan get ID|latest [--tar] [--json] [--socket PATH]\n"
        "\n"
        "Prints the directory of scan ID (or of the newest scan). With --tar, writes\n"
        "the scan directory to stdout as a POSIX tar archive instead, e.g.\n"
        "  ssh booth boothscan get latest --tar > scan.tar\n"
        "Only regular files and directories are archived; a symlink anywhere in the\n"
        "scan is refused before anything is written.\n"
        "\noptions:\n"
        "  --tar            stream the scan as a tar archive on stdout\n"
        "%s",
        kCommonOptionsHelp);
    return kExitOk;
  }
  if (id.empty()) return usage_error("get", "which scan? give an id (see boothscan list) or 'latest'");
  if (tar && options.json) return usage_error("get", "--tar and --json both want stdout");
  if (tar && ::isatty(STDOUT_FILENO))
    return usage_error("get", "stdout is a terminal; redirect the archive: boothscan get " + id + " --tar > scan.tar");

  const nlohmann::json request = {{"cmd", "get"}, {"id", id}};
  auto response = options.json ? call(request, options.call) : call_ok(request, options.call);
  if (!response) return report_error("get", response.error());
  if (options.json) {
    std::printf("%s\n", response->dump().c_str());
    return (*response)["ok"].get<bool>() ? kExitOk : exit_code_for_error(response->value("error", ""));
  }
  const std::string path = response->value("path", "");
  const std::string scan = response->value("scan", id);
  if (path.empty() || path[0] != '/')
    return report_error("get", {kExitFailure, "daemon: no absolute \"path\" in the answer"});
  if (!tar) {
    std::printf("%s\n", path.c_str());
    return kExitOk;
  }
  // The archive's top directory is the scan id, so unpacking several scans
  // side by side never mixes them; an id from the daemon that is not one
  // path component falls back to the directory's own name.
  std::string root = scan;
  if (root.empty() || root.find('/') != std::string::npos || root == "." || root == "..")
    root = std::filesystem::path(path).filename().string();
  auto written = write_directory_tar(path, root, STDOUT_FILENO);
  if (!written) return report_error("get", {kExitFailure, written.error().message});
  return kExitOk;
}

}  // namespace boothscan::tools
