#include "daemon/scan_hook.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

extern char** environ;

namespace boothscan::daemon {
using core::Errc;
using core::fail;

std::string HookExit::describe() const {
  if (exited) return "exit " + std::to_string(exit_code);
  const char* name = ::strsignal(signal);
  return "killed by signal " + std::to_string(signal) + " (" + (name ? name : "?") + ")";
}

core::Result<std::vector<std::string>> hook_argv(std::span<const std::string> argv_template,
                                                 std::string_view scan_path, std::string_view scan_id) {
  if (argv_template.empty()) return fail(Errc::InvalidInput, "storage.on_scan is empty");
  std::vector<std::string> argv;
  argv.reserve(argv_template.size());
  for (std::size_t i = 0; i < argv_template.size(); ++i) {
    const std::string& arg = argv_template[i];
    const std::string where = "storage.on_scan[" + std::to_string(i) + "] = \"" + arg + "\"";
    std::string_view value;
    if (arg == "{path}")
      value = scan_path;
    else if (arg == "{id}")
      value = scan_id;
    else if (arg.find("{path}") != std::string::npos || arg.find("{id}") != std::string::npos)
      return fail(Errc::InvalidInput, where + ": {path} and {id} must be whole arguments");
    else {
      argv.push_back(arg);
      continue;
    }
    if (i == 0) return fail(Errc::InvalidInput, where + ": the program cannot be a placeholder");
    // A value read as an option would change what the hook does; ours never
    // start with '-', so refusing costs nothing and needs no "--" convention
    // (which not every program understands).
    if (value.empty() || value.front() == '-')
      return fail(Errc::InvalidInput, where + ": the value \"" + std::string(value) + "\" would be read as an option");
    argv.emplace_back(value);
  }
  if (argv[0].empty() || argv[0].front() != '/')
    return fail(Errc::InvalidInput, "storage.on_scan[0] = \"" + argv[0] + "\": must be an absolute path");
  return argv;
}

core::Result<HookProcess> spawn_hook(std::span<const std::string> argv_template, std::string_view scan_path,
                                     std::string_view scan_id) {
  auto argv = hook_argv(argv_template, scan_path, scan_id);
  if (!argv) return std::unexpected(argv.error());
  std::vector<char*> cargv;
  cargv.reserve(argv->size() + 1);
  for (std::string& a : *argv) cargv.push_back(a.data());
  cargv.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawnattr_t attr;
  posix_spawn_file_actions_init(&actions);
  posix_spawnattr_init(&attr);
  // stdin from /dev/null (a hook must not read the daemon's stdin); stdout and
  // stderr stay the journal's; every other descriptor closed.
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addclosefrom_np(&actions, 3);
  // The daemon blocks TERM/INT/HUP/CHLD for its signalfd; a child inheriting
  // that mask could not be stopped.
  sigset_t empty, all;
  sigemptyset(&empty);
  sigfillset(&all);
  posix_spawnattr_setsigmask(&attr, &empty);
  posix_spawnattr_setsigdefault(&attr, &all);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, cargv[0], &actions, &attr, cargv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) return fail(Errc::Io, "storage.on_scan: cannot run " + (*argv)[0] + ": " + std::strerror(rc));
  HookProcess process;
  process.pid = pid;
  // The pid cannot be reused before we reap it, so opening the pidfd after
  // the spawn is race-free. ENOSYS (old kernel): the daemon reaps on SIGCHLD.
  // The raw syscall: glibc 2.36's <sys/pidfd.h> lacks extern "C" and does not link from C++.
  process.pidfd = static_cast<int>(::syscall(SYS_pidfd_open, pid, 0));
  if (process.pidfd >= 0) ::fcntl(process.pidfd, F_SETFD, FD_CLOEXEC);
  return process;
}

core::Result<std::optional<HookExit>> reap_hook(HookProcess& process) {
  if (process.pid <= 0) return fail(Errc::Internal, "reap_hook: no process");
  int status = 0;
  pid_t rc;
  do rc = ::waitpid(process.pid, &status, WNOHANG);
  while (rc < 0 && errno == EINTR);
  if (rc < 0)
    return fail(Errc::Internal, "reap_hook: pid " + std::to_string(process.pid) + ": " + std::strerror(errno));
  if (rc == 0) return std::optional<HookExit>{};
  HookExit exit;
  if (WIFEXITED(status)) {
    exit.exited = true;
    exit.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    exit.signal = WTERMSIG(status);
  }
  if (process.pidfd >= 0) ::close(process.pidfd);
  process = HookProcess{};
  return std::optional<HookExit>{exit};
}

}  // namespace boothscan::daemon
