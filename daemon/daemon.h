// daemon/daemon.h — boothscand: modules up in order, down in reverse, one
// epoll loop (DESIGN.md §5, after chrony's main.c).
//
// Daemon owns, in member order: the configuration, storage (scan store),
// cameras, button, LED, frame ring + pairer, background, worker, control
// server, notifier and the loop's own fds (epoll, signalfd, watchdog and
// housekeeping timerfds). create() brings them up in that order and fails
// with the first error; destruction takes them down in reverse.
//
// The loop (run()) waits on every fd at once; no handler blocks; the only
// other thread is the worker's. Triggers: the control socket's capture, the
// GPIO button, SIGUSR1 (trigger.signal_usr1). Signals: TERM/INT stop (a scan
// in progress gets daemon.shutdown_grace_ms to finish, then is cancelled and
// its partial output removed), HUP reloads the configuration (kept when the
// new one is invalid, saying why), USR1 captures.
//
// systemd: READY=1 once the cameras were tried and every buffer is
// allocated (also when a camera is missing and the daemon starts degraded,
// so the control socket can say why), STATUS= on every state change,
// WATCHDOG=1 at half of WATCHDOG_USEC, STOPPING=1 on TERM. A socket passed by
// systemd (sd_listen_fds) is used instead of binding control.socket.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "config/config.h"
#include "core/error.h"

namespace boothscan::daemon {

// boothscand's exit codes (also in --help).
enum DaemonExit : int {
  kDaemonExitOk = 0,           // stopped by TERM/INT (or --check-config: the file is valid)
  kDaemonExitFailure = 1,      // start-up failed (storage, socket, button, memory); or an invalid --check-config file
  kDaemonExitUsage = 2,        // bad command line
  kDaemonExitConfig = 3,       // invalid configuration, or a config file group/others may write
  kDaemonExitDevice = 4,       // a camera failed and daemon.exit_on_device_error is set
};

struct DaemonOptions {
  std::filesystem::path config_path;    // re-read on SIGHUP
  std::vector<std::string> overrides;   // --set section.key=value, re-applied on SIGHUP
};

class Daemon {
 public:
  // Brings every module up. Errors: the first module's error, naming it;
  // code Device for a camera failure with daemon.exit_on_device_error.
  static core::Result<std::unique_ptr<Daemon>> create(const config::Config& config, const DaemonOptions& options);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  // Runs the loop until TERM/INT (returns kDaemonExitOk) or a device error
  // with exit_on_device_error (kDaemonExitDevice).
  int run();

  struct Impl;

 private:
  explicit Daemon(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace boothscan::daemon
