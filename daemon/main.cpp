// boothscand — the booth daemon's command line (daemon/daemon.h does the work).
#include <sys/stat.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "config/load.h"
#include "config/print.h"
#include "daemon/daemon.h"
#include "daemon/log.h"

namespace {

using namespace boothscan;

constexpr const char* kDefaultConfig = "/etc/boothscan/boothscan.toml";

void print_help() {
  std::printf(
      "usage: boothscand [--config FILE] [--set section.key=value]...\n"
      "       boothscand --check-config FILE [--set section.key=value]...\n"
      "\n"
      "The 3D-scanning booth daemon: frames from the cameras into a ring, a scan on\n"
      "each trigger (button, `boothscan capture`, SIGUSR1), scans under storage.scans_dir.\n"
      "\n"
      "options:\n"
      "  --config FILE        configuration file (default %s)\n"
      "  --check-config FILE  validate FILE, print the effective configuration, exit\n"
      "  --set KEY=VALUE      override one key (TOML value), e.g. --set ring.frames=120;\n"
      "                       repeatable, applied after the file and again on SIGHUP\n"
      "  --help, --version\n"
      "\n"
      "signals: TERM/INT stop (a scan in progress gets daemon.shutdown_grace_ms),\n"
      "         HUP reloads the configuration (kept if the new one is invalid),\n"
      "         USR1 captures (trigger.signal_usr1)\n"
      "\n"
      "exit codes:\n"
      "  0  stopped by TERM/INT; --check-config: the configuration is valid\n"
      "  1  start-up failed (storage, control socket, button, ...); --check-config: invalid\n"
      "  2  bad command line\n"
      "  3  invalid configuration, or a configuration file group/others may write\n"
      "  4  a camera failed and daemon.exit_on_device_error is set (for systemd to restart)\n",
      kDefaultConfig);
}

int usage(const char* message, const char* arg) {
  std::fprintf(stderr, "boothscand: %s%s%s (try boothscand --help)\n", message, arg ? ": " : "", arg ? arg : "");
  return daemon::kDaemonExitUsage;
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_path = kDefaultConfig;
  std::string check_path;
  std::vector<std::string> overrides;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) return nullptr;
      (void)name;
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      print_help();
      return 0;
    } else if (a == "--version") {
      std::printf("boothscand %s\n", BOOTHSCAN_VERSION);
      return 0;
    } else if (a == "--config") {
      const char* v = value("--config");
      if (!v) return usage("--config needs a file", nullptr);
      config_path = v;
    } else if (a.starts_with("--config=")) {
      config_path = std::string(a.substr(9));
    } else if (a == "--check-config") {
      const char* v = value("--check-config");
      if (!v) return usage("--check-config needs a file", nullptr);
      check_path = v;
    } else if (a.starts_with("--check-config=")) {
      check_path = std::string(a.substr(15));
    } else if (a == "--set") {
      const char* v = value("--set");
      if (!v) return usage("--set needs section.key=value", nullptr);
      overrides.emplace_back(v);
    } else if (a.starts_with("--set=")) {
      overrides.emplace_back(a.substr(6));
    } else {
      return usage("unknown argument", argv[i]);
    }
  }

  const bool checking = !check_path.empty();
  const std::string& path = checking ? check_path : config_path;
  auto config = config::load_config(path);
  core::Result<void> ok = config ? config::apply_overrides(*config, overrides)
                                 : core::Result<void>(std::unexpected(config.error()));
  if (ok) ok = config::check_config_permissions(path);
  if (checking) {
    if (!ok) {
      std::fprintf(stderr, "boothscand: %s\n", ok.error().message.c_str());
      return daemon::kDaemonExitFailure;
    }
    std::fputs(config::print_config(*config).c_str(), stdout);
    return daemon::kDaemonExitOk;
  }
  if (!ok) {
    daemon::log_printf(daemon::Priority::Err, "config", "%s; refusing to start", ok.error().message.c_str());
    return daemon::kDaemonExitConfig;
  }

  // Files we create (scans, the background) are for the service's group, not the world.
  ::umask(027);
  auto d = daemon::Daemon::create(*config, {path, overrides});
  if (!d) {
    daemon::log_printf(daemon::Priority::Err, "boothscand", "start-up failed: %s", d.error().message.c_str());
    return d.error().code == core::Errc::Device ? daemon::kDaemonExitDevice : daemon::kDaemonExitFailure;
  }
  return (*d)->run();
}
