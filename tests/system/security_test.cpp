// tests/system/security_test.cpp — the real boothscand against what an
// unprivileged local user (or a careless config) could try: another uid on
// the control socket, `get` naming paths outside the store or symlinks
// planted inside it, shell syntax in the post-scan hook's arguments, and a
// configuration file others may write. The unit and integration suites test
// each mechanism (scan_store, control_protocol, control_server, scan_hook);
// these prove the assembled daemon applies them.
#include <grp.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <fstream>
#include <string>

#include "tests/system/booth.h"

using namespace boothscan::system_test;

namespace {

TEST(Security, AnotherUidIsRefusedOnTheControlSocket) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to connect as another uid (setuid in a child)";
  // The socket file lets anyone connect: only the daemon's peer check stands.
  Booth b(Keys{{"control.mode", "0o666"}});
  ::chmod(b.dir().c_str(), 0755);
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(fds[0]);
    // nobody/nogroup: neither root, nor the daemon's uid, nor in its group.
    if (::setgroups(0, nullptr) != 0 || ::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(3);
    const std::string reply = b.request(R"({"cmd":"status"})", std::chrono::seconds(10)).dump();
    if (::write(fds[1], reply.data(), reply.size()) != static_cast<ssize_t>(reply.size())) ::_exit(4);
    ::_exit(0);
  }
  ::close(fds[1]);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child status " << status;
  char buf[1024] = {};
  const ssize_t n = ::read(fds[0], buf, sizeof buf - 1);
  ::close(fds[0]);
  const json reply = json::parse(std::string(buf, n > 0 ? static_cast<std::size_t>(n) : 0), nullptr, false);
  EXPECT_EQ(reply.value("error", ""), "permission_denied") << "uid 65534 got: " << buf;
  EXPECT_EQ(b.request(R"({"cmd":"status"})").value("state", ""), "ready") << "root is still served";
  EXPECT_EQ(b.stop(), 0);
}

TEST(Security, GetNeverNamesAPathOutsideTheStore) {
  Booth b;
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  ASSERT_TRUE(capture_wait(b).value("ok", false)) << b.log();
  // Symlinks planted inside the store, named like scans.
  fs::create_directory_symlink("/etc", b.scans() / "20990101-000000-000");
  fs::create_directory_symlink(b.scans() / "latest", b.scans() / "20990101-000000-001");
  for (const char* id : {"../../etc/passwd", "..", ".", "/etc/passwd", "latest/../..", "20990101-000000-000",
                         "20990101-000000-001", "..%2f..%2fetc", "latest\\u0000x"}) {
    const json r = b.request(std::string(R"({"cmd":"get","id":")") + id + "\"}");
    ASSERT_TRUE(r.is_object()) << id << ": no answer";
    EXPECT_FALSE(r.value("ok", true)) << "get " << id << " was served: " << r.dump();
    EXPECT_EQ(r.value("path", ""), "") << "get " << id << " named a path: " << r.dump();
  }
  // The real scan is still served, and `latest` resolves to it, not a link.
  const json latest = b.request(R"({"cmd":"get","id":"latest"})");
  EXPECT_TRUE(latest.value("ok", false)) << latest.dump();
  EXPECT_FALSE(fs::is_symlink(latest.value("path", "/"))) << latest.dump();
  EXPECT_EQ(b.stop(), 0);
}

TEST(Security, HookArgumentsReachTheProgramLiterallyWithoutAShell) {
  boothscan::test::TempDir tmp("hook");
  const fs::path out = tmp / "argv.txt", canary = tmp / "canary", script = tmp / "hook.sh";
  {
    std::ofstream s(script);
    s << "#!/bin/sh\nfor a in \"$@\"; do printf '%s\\n' \"$a\"; done > " << out.string() << "\n";
  }
  fs::permissions(script, fs::perms::owner_all);
  const std::string inject1 = "; touch " + canary.string();
  const std::string inject2 = "$(touch " + canary.string() + ")";
  Booth b(Keys{{"storage.on_scan", "[\"" + script.string() + "\", \"{path}\", \"" + inject1 + "\", \"" + inject2 +
                                       "\", \"{id}\"]"}});
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  const json r = capture_wait(b);
  ASSERT_TRUE(r.value("ok", false)) << r.dump() << "\nlog:\n" << b.log();
  const auto end = Clock::now() + std::chrono::seconds(10);
  while (!fs::exists(out) && Clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(read_file(out), r.value("path", "") + "\n" + inject1 + "\n" + inject2 + "\n" + r.value("scan", "") + "\n")
      << "log:\n" << b.log();
  EXPECT_FALSE(fs::exists(canary)) << "a hook argument was run by a shell";
  EXPECT_EQ(b.stop(), 0);
}

TEST(Security, AConfigGroupOrOthersMayWriteIsRefused) {
  for (const auto perm : {fs::perms::group_write, fs::perms::others_write}) {
    Booth b;
    fs::permissions(b.config_path(), perm, fs::perm_options::add);
    b.start();
    EXPECT_EQ(b.wait_exit(std::chrono::seconds(10)), 3) << b.log();
    EXPECT_FALSE(fs::exists(b.dir() / "control.sock")) << "the daemon served with a writable config";
  }
}

}  // namespace
