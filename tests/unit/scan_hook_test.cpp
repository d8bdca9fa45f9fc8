// The post-scan hook: argv substitution rules, no shell, non-blocking spawn
// and reaping through the pidfd.
#include "daemon/scan_hook.h"

#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "tests/support/temp_dir.h"

namespace boothscan::daemon {
namespace {
namespace fs = std::filesystem;
using core::Errc;
using test::TempDir;

// Waits for the child (pidfd readable) and reaps it.
HookExit wait_for(HookProcess& p) {
  if (p.pidfd >= 0) {
    pollfd pfd{p.pidfd, POLLIN, 0};
    EXPECT_EQ(::poll(&pfd, 1, 10000), 1) << "the hook did not exit within 10 s";
  }
  for (;;) {
    auto r = reap_hook(p);
    EXPECT_TRUE(r) << r.error().message;
    if (!r) return {};
    if (*r) return **r;
    ::usleep(1000);  // no pidfd: poll the status
  }
}

fs::path write_script(const TempDir& dir, const std::string& body) {
  const fs::path p = dir / "hook.sh";
  std::ofstream(p) << "#!/bin/sh\n" << body;
  fs::permissions(p, fs::perms::owner_all);
  return p;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(ScanHook, SubstitutesWholeArgumentsOnly) {
  const std::vector<std::string> t = {"/usr/bin/rsync", "-a", "{path}", "host:/scans/{id}x", "{id}"};
  auto bad = hook_argv(t, "/var/lib/boothscan/scans/20261214-223015-042", "20261214-223015-042");
  ASSERT_FALSE(bad) << "a placeholder inside a longer argument was accepted";
  EXPECT_EQ(bad.error().code, Errc::InvalidInput);
  EXPECT_NE(bad.error().message.find("storage.on_scan[3]"), std::string::npos) << bad.error().message;

  const std::vector<std::string> ok = {"/usr/bin/rsync", "-a", "{path}", "host:/scans/", "{id}"};
  auto argv = hook_argv(ok, "/s/20261214-223015-042", "20261214-223015-042");
  ASSERT_TRUE(argv) << argv.error().message;
  EXPECT_EQ(*argv, (std::vector<std::string>{"/usr/bin/rsync", "-a", "/s/20261214-223015-042", "host:/scans/",
                                             "20261214-223015-042"}));
}

TEST(ScanHook, RefusesAValueThatWouldReadAsAnOptionAndARelativeProgram) {
  const std::vector<std::string> t = {"/bin/echo", "{path}"};
  auto dash = hook_argv(t, "-rf", "x");
  ASSERT_FALSE(dash);
  EXPECT_NE(dash.error().message.find("option"), std::string::npos) << dash.error().message;
  const std::vector<std::string> rel = {"upload", "{path}"};
  auto r = hook_argv(rel, "/s/x", "x");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("absolute"), std::string::npos) << r.error().message;
  EXPECT_FALSE(hook_argv(std::vector<std::string>{"{path}"}, "/bin/sh", "x"));
  EXPECT_FALSE(hook_argv(std::vector<std::string>{}, "/s", "x"));
}

TEST(ScanHook, RunsWithoutAShellSoMetacharactersStayLiteral) {
  TempDir tmp("hook");
  const fs::path out = tmp / "argv.txt";
  const fs::path canary = tmp / "canary";
  const fs::path script = write_script(tmp, "for a in \"$@\"; do printf '%s\\n' \"$a\"; done > \"$1\"\n");
  const std::string inject1 = "; touch " + canary.string();
  const std::string inject2 = "$(touch " + canary.string() + ")";
  const std::string inject3 = "`touch " + canary.string() + "` && rm -rf " + tmp.path().string();
  const std::vector<std::string> t = {script.string(), out.string(), "{path}", inject1, inject2, inject3, "{id}"};
  auto p = spawn_hook(t, "/scans/20261214-223015-042", "20261214-223015-042");
  ASSERT_TRUE(p) << p.error().message;
  const HookExit e = wait_for(*p);
  EXPECT_TRUE(e.exited && e.exit_code == 0) << e.describe();
  EXPECT_EQ(read_text(out), out.string() + "\n/scans/20261214-223015-042\n" + inject1 + "\n" + inject2 + "\n" + inject3 +
                                "\n20261214-223015-042\n");
  EXPECT_FALSE(fs::exists(canary)) << "an argument was run by a shell";
}

TEST(ScanHook, ReturnsAtOnceAndReapsTheExitStatusLater) {
  TempDir tmp("hook");
  const fs::path gate = tmp / "gate";
  // Exits 3 once the test creates the gate file: spawn_hook cannot have
  // waited for it.
  const fs::path script = write_script(tmp, "while [ ! -e \"$1\" ]; do sleep 0.01; done\nexit 3\n");
  auto p = spawn_hook(std::vector<std::string>{script.string(), gate.string()}, "/s", "x");
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_GT(p->pid, 0);
  EXPECT_GE(p->pidfd, 0) << "pidfd_open failed (kernel before 5.3?)";
  auto early = reap_hook(*p);
  ASSERT_TRUE(early);
  EXPECT_FALSE(early->has_value()) << "the hook exited before it was allowed to";
  std::ofstream(gate) << "go";
  const HookExit e = wait_for(*p);
  EXPECT_TRUE(e.exited);
  EXPECT_EQ(e.exit_code, 3);
  EXPECT_EQ(e.describe(), "exit 3");
  EXPECT_EQ(p->pid, -1) << "a reaped process must be reset";
  EXPECT_EQ(p->pidfd, -1);
}

TEST(ScanHook, ReportsAKillingSignal) {
  TempDir tmp("hook");
  const fs::path script = write_script(tmp, "kill -9 $$\n");
  auto p = spawn_hook(std::vector<std::string>{script.string()}, "/s", "x");
  ASSERT_TRUE(p) << p.error().message;
  const HookExit e = wait_for(*p);
  EXPECT_FALSE(e.exited);
  EXPECT_EQ(e.signal, SIGKILL);
  EXPECT_EQ(e.describe().rfind("killed by signal 9", 0), 0u) << e.describe();
}

TEST(ScanHook, AMissingProgramIsAClearError) {
  auto p = spawn_hook(std::vector<std::string>{"/nonexistent/upload", "{path}"}, "/s", "x");
  if (p) {
    // glibc's posix_spawn reports exec failure as exit 127 on some paths.
    const HookExit e = wait_for(*p);
    EXPECT_EQ(e.exit_code, 127) << e.describe();
    return;
  }
  EXPECT_EQ(p.error().code, Errc::Io);
  EXPECT_NE(p.error().message.find("/nonexistent/upload"), std::string::npos) << p.error().message;
}

}  // namespace
}  // namespace boothscan::daemon
