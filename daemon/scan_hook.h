// daemon/scan_hook.h — the post-scan hook (storage.on_scan): argv run without
// a shell once a scan is complete, e.g. ["/usr/bin/rsync", "-a", "{path}",
// "archive:/scans/"].
//
// Substitution: an element exactly "{path}" becomes the scan directory, an
// element exactly "{id}" the scan id — whole arguments only. An element that
// contains a placeholder among other text ("--dir={path}") is refused, so the
// meaning of an argument never depends on a value. A substituted value that
// begins with '-' is refused (it could be read as an option; our values are an
// absolute path and a digit-led id, so this only guards a misconfiguration).
// argv[0] must be an absolute path (no PATH search).
//
// Never blocks the caller: spawn_hook() forks (posix_spawn) and returns at
// once. The daemon puts HookProcess::pidfd in its poll set (readable = the
// child exited) and then calls reap_hook(); where pidfds are unavailable
// (pidfd == -1, kernels before 5.3) it calls reap_hook() on SIGCHLD instead.
// The child gets stdin from /dev/null, inherits stdout/stderr (the journal),
// and an empty signal mask with default dispositions.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <sys/types.h>

#include "core/error.h"

namespace boothscan::daemon {

struct HookProcess {
  pid_t pid = -1;
  int pidfd = -1;   // owned; closed by reap_hook() once the child is reaped
};

struct HookExit {
  bool exited = false;   // true: exit_code valid; false: killed by `signal`
  int exit_code = 0;
  int signal = 0;
  // "exit 0", "exit 3", "killed by signal 9 (Killed)".
  std::string describe() const;
};

// The argv after substitution. Errors: InvalidInput naming the element
// ("storage.on_scan[2] = \"--dir={path}\": ...").
core::Result<std::vector<std::string>> hook_argv(std::span<const std::string> argv_template,
                                                 std::string_view scan_path, std::string_view scan_id);

// Starts the hook. Errors: InvalidInput (empty argv, argv[0] not absolute,
// substitution refused), Io (posix_spawn failed, naming argv[0]).
core::Result<HookProcess> spawn_hook(std::span<const std::string> argv_template,
                                     std::string_view scan_path, std::string_view scan_id);

// Non-blocking: the exit status if the child has exited (it is then reaped
// and the pidfd closed, `process` reset), std::nullopt while it runs.
// Errors: Internal when the pid is not our child.
core::Result<std::optional<HookExit>> reap_hook(HookProcess& process);

}  // namespace boothscan::daemon
