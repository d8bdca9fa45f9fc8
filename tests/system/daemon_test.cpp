// tests/system/daemon_test.cpp — the real boothscand, started as a process on
// a temporary state directory, replaying a small synthetic recording, spoken
// to over its real control socket. Every wait has a timeout, so a hung daemon
// fails a test instead of hanging it.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "tests/system/booth.h"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace boothscan::test::booth;

namespace {

// ---------------------------------------------------------------- tests

TEST(Daemon, CaptureBySocketWritesACompleteScanAndLatest) {
  Booth b;
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  const json r = capture_wait(b);
  ASSERT_TRUE(r.is_object()) << "no answer to capture; log:\n" << b.log();
  ASSERT_TRUE(r.value("ok", false)) << "capture failed: " << r.dump() << "\nlog:\n" << b.log();
  const fs::path path = r.value("path", "");
  EXPECT_TRUE(fs::exists(path / "model.obj")) << path << " has no model.obj";
  EXPECT_TRUE(fs::exists(path / "scan.json")) << path << " has no scan.json";
  const json meta = json::parse(read_file(path / "scan.json"), nullptr, false);
  EXPECT_EQ(meta.value("id", ""), r.value("scan", "")) << "scan.json id vs the reply's scan id";
  EXPECT_EQ(fs::read_symlink(b.scans() / "latest").string(), r.value("scan", "")) << "latest must name the new scan";
  EXPECT_TRUE(r["timings_ms"].contains("filter")) << r.dump();
  EXPECT_EQ(b.stop(), 0) << b.log();
}

TEST(Daemon, Sigusr1TriggersAScan) {
  Booth b;
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  ::kill(b.pid(), SIGUSR1);
  const auto end = Clock::now() + kScanTimeout;
  json s;
  while (Clock::now() < end) {
    s = b.request(R"({"cmd":"status"})");
    if (s.is_object() && s.value("scans", 0) >= 1 && s.value("state", "") == "ready") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(s.value("scans", 0), 1) << "expected one scan after SIGUSR1, status " << s.dump() << "\nlog:\n" << b.log();
  EXPECT_EQ(b.entries("").size(), 1u);
  EXPECT_EQ(b.stop(), 0);
}

TEST(Daemon, SecondTriggerDuringAScanIsBusyWithAReason) {
  // A one-second countdown keeps the first scan in progress for certain.
  Booth b(Keys{{"trigger.countdown_s", "1"}});
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  const json first = b.request(R"({"cmd":"capture"})");
  ASSERT_TRUE(first.value("ok", false)) << first.dump() << "\nlog:\n" << b.log();
  EXPECT_TRUE(first.value("accepted", false)) << first.dump();
  const json status = b.request(R"({"cmd":"status"})");
  EXPECT_TRUE(status.value("busy", false)) << "status during the countdown: " << status.dump();
  EXPECT_EQ(status.value("state", ""), "capturing") << status.dump();
  const json second = b.request(R"({"cmd":"capture"})");
  EXPECT_FALSE(second.value("ok", true)) << "second trigger: " << second.dump();
  EXPECT_EQ(second.value("error", ""), "busy") << second.dump();
  EXPECT_NE(second.value("message", "").find(first.value("scan", "?")), std::string::npos)
      << "the busy message should name the scan in progress: " << second.dump();
  // The busy state covers reconstructing/writing too: poll until it ends, seeing a worker state on the way or not.
  std::string current = first.value("scan", "");
  std::set<std::string> seen;
  const auto end = Clock::now() + kScanTimeout;
  while (Clock::now() < end) {
    const json s = b.request(R"({"cmd":"status"})");
    seen.insert(s.value("state", ""));
    if (s.value("state", "") == "ready") break;
    if (s.value("busy", false)) {
      const json again = b.request(R"({"cmd":"capture"})");
      if (again.value("ok", false)) {
        // The scan can finish between the status answer and this trigger;
        // then the trigger is rightly accepted — and the earlier scan must be
        // complete by now.
        const json done = b.request(R"({"cmd":"get","id":")" + current + R"("})");
        EXPECT_TRUE(done.value("ok", false))
            << "a trigger was accepted while scan " << current << " was not complete: " << done.dump();
        current = again.value("scan", current);
      } else {
        EXPECT_EQ(again.value("error", ""), "busy") << "trigger in state " << s.value("state", "") << ": "
                                                    << again.dump();
      }
    }
  }
  EXPECT_TRUE(seen.count("ready")) << "the scan never finished; log:\n" << b.log();
  EXPECT_EQ(b.stop(), 0);
}

TEST(Daemon, StatusReportsStateBackgroundScansAndVersion) {
  Booth b;
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  const json s = b.request(R"({"cmd":"status"})");
  EXPECT_EQ(s.value("state", ""), "ready") << s.dump();
  EXPECT_FALSE(s.value("busy", true)) << s.dump();
  ASSERT_TRUE(s.contains("background")) << s.dump();
  EXPECT_FALSE(s["background"].value("set", true)) << "a fresh state dir has no background: " << s.dump();
  EXPECT_EQ(s.value("scans", -1), 0) << s.dump();
  EXPECT_TRUE(s["last_scan"].is_null()) << s.dump();
  EXPECT_FALSE(s.value("version", "").empty()) << s.dump();
  EXPECT_EQ(b.stop(), 0);
}

TEST(Daemon, SigtermDuringScanLeavesNoPartialScan) {
  for (const char* grace : {"0", "10000"}) {
    SCOPED_TRACE(std::string("daemon.shutdown_grace_ms = ") + grace);
    Booth b(Keys{{"daemon.shutdown_grace_ms", grace}});
    ASSERT_NO_FATAL_FAILURE(b.start_ready());
    const json r = b.request(R"({"cmd":"capture"})");
    ASSERT_TRUE(r.value("ok", false)) << r.dump();
    EXPECT_EQ(b.stop(SIGTERM), 0) << "exit code after SIGTERM during a scan; log:\n" << b.log();
    EXPECT_TRUE(b.entries(".partial").empty()) << "a .partial directory was left behind";
    std::error_code ec;
    if (fs::is_symlink(b.scans() / "latest", ec)) {
      EXPECT_TRUE(fs::is_directory(b.scans() / "latest")) << "latest dangles";
    }
    for (auto& id : b.entries("")) EXPECT_TRUE(fs::exists(b.scans() / id / "scan.json")) << id << " is incomplete";
  }
}

TEST(Daemon, SighupWithABadConfigKeepsTheOldOne) {
  Booth b;
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  {
    std::ofstream out(b.config_path(), std::ios::app);
    out << "[ring]\nframes = 0\n";  // invalid (and a duplicate table)
  }
  ::kill(b.pid(), SIGHUP);
  const auto end = Clock::now() + std::chrono::seconds(10);
  while (Clock::now() < end && b.log().find("keeping the running configuration") == std::string::npos)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_NE(b.log().find("keeping the running configuration"), std::string::npos) << b.log();
  const json s = b.request(R"({"cmd":"status"})");
  EXPECT_EQ(s.value("state", ""), "ready") << "after a bad reload: " << s.dump();
  const json r = capture_wait(b);
  EXPECT_TRUE(r.value("ok", false)) << "capture after a bad reload: " << r.dump();
  EXPECT_EQ(b.stop(), 0);
}

TEST(Daemon, NotifiesReadyWatchdogAndStopping) {
  Booth b;
  b.listen_notify();
  ASSERT_NO_FATAL_FAILURE(b.start_ready({}, 200'000));
  auto notes = b.notifications(std::chrono::milliseconds(600));
  auto has = [&](const std::string& s) { return std::find(notes.begin(), notes.end(), s) != notes.end(); };
  EXPECT_TRUE(has("READY=1")) << "no READY=1 on NOTIFY_SOCKET";
  EXPECT_TRUE(has("WATCHDOG=1")) << "no WATCHDOG=1 within 0.6 s at WATCHDOG_USEC = 200 ms";
  EXPECT_TRUE(std::any_of(notes.begin(), notes.end(), [](auto& n) { return n.starts_with("STATUS=ready"); }));
  EXPECT_EQ(b.stop(), 0);
  notes = b.notifications(std::chrono::milliseconds(100));
  EXPECT_TRUE(has("STOPPING=1")) << "no STOPPING=1 after SIGTERM";
}

TEST(Daemon, RetentionKeepsExactlyKeepLast) {
  Booth b(Keys{{"storage.keep_last", "2"}});
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  std::vector<std::string> ids;
  for (int i = 0; i < 4; ++i) {
    const json r = capture_wait(b);
    ASSERT_TRUE(r.value("ok", false)) << "capture " << i << ": " << r.dump();
    ids.push_back(r.value("scan", ""));
  }
  auto kept = b.entries("");
  std::sort(kept.begin(), kept.end());
  EXPECT_EQ(kept, (std::vector<std::string>{ids[2], ids[3]})) << "keep_last = 2 keeps the two newest";
  const json list = b.request(R"({"cmd":"list"})");
  EXPECT_EQ(list["scans"].size(), 2u) << list.dump();
  EXPECT_EQ(b.request(R"({"cmd":"status"})").value("scans", -1), 2);
  EXPECT_EQ(b.stop(), 0);
}

TEST(Daemon, CalibrateSetsABackgroundThatSurvivesARestart) {
  Booth b;
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  const json r = b.request(R"({"cmd":"calibrate"})", std::chrono::seconds(20));
  ASSERT_TRUE(r.value("ok", false)) << r.dump() << "\nlog:\n" << b.log();
  EXPECT_GT(r["background"].value("frames", 0), 0) << r.dump();
  EXPECT_TRUE(fs::exists(b.dir() / "state" / "background.png"));
  json s = b.request(R"({"cmd":"status"})");
  EXPECT_TRUE(s["background"].value("set", false)) << s.dump();
  EXPECT_GE(s["background"].value("age_s", -1.0), 0.0) << s.dump();
  EXPECT_EQ(b.stop(), 0);
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  s = b.request(R"({"cmd":"status"})");
  EXPECT_TRUE(s["background"].value("set", false)) << "background not loaded at start: " << s.dump();
  EXPECT_EQ(b.stop(), 0);
}

TEST(Daemon, RefusesAConfigFileOthersMayWrite) {
  Booth b;
  fs::permissions(b.config_path(), fs::perms::group_write | fs::perms::others_write, fs::perm_options::add);
  b.start();
  EXPECT_EQ(b.wait_exit(std::chrono::seconds(10)), 3) << b.log();
  EXPECT_NE(b.log().find("chmod go-w"), std::string::npos) << b.log();
}

TEST(Daemon, CheckConfigPrintsTheEffectiveConfigOrFails) {
  Booth b;
  const std::string cmd = daemon_bin().string() + " --check-config " + b.config_path().string() +
                          " --set ring.frames=25 > " + (b.dir() / "out").string() + " 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 0) << read_file(b.dir() / "out");
  EXPECT_NE(read_file(b.dir() / "out").find("frames = 25"), std::string::npos) << read_file(b.dir() / "out");
  const std::string bad = daemon_bin().string() + " --check-config " + b.config_path().string() +
                          " --set ring.frames=0 > " + (b.dir() / "out").string() + " 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(bad.c_str())), 1) << read_file(b.dir() / "out");
  EXPECT_NE(read_file(b.dir() / "out").find("ring.frames"), std::string::npos) << read_file(b.dir() / "out");
}

}  // namespace
