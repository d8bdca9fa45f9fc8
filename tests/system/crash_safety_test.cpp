// tests/system/crash_safety_test.cpp — the real boothscand SIGKILLed (a power
// cut, as far as the scan store can tell) at random moments of 100 scans and
// exactly at each commit step around the rename. After every kill the store
// must never show an incomplete scan; after every restart no .partial is
// left, `latest` names a complete scan and every scan's files parse.
#include <gtest/gtest.h>

#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "tests/system/booth.h"
#include "tests/system/scan_check.h"

using namespace boothscan::system_test;

namespace {

// Every entry that looks like a scan (a plain id directory) is complete.
void expect_only_complete_scans(Booth& b, const std::string& when) {
  for (auto& id : b.entries("")) {
    const std::string problem = check_scan_dir(b.scans() / id);
    EXPECT_TRUE(problem.empty()) << when << ": scan " << id << " is visible but broken: " << problem;
  }
}

// After a restart: recovery ran, so no leftovers and a sound `latest`.
void expect_recovered(Booth& b, const std::string& when) {
  EXPECT_TRUE(b.entries(".partial").empty()) << when << ": a .partial survived the restart";
  EXPECT_TRUE(b.entries(".removing").empty()) << when << ": a .removing survived the restart";
  expect_only_complete_scans(b, when);
  const auto ids = b.entries("");
  std::error_code ec;
  const fs::path latest = b.scans() / "latest";
  if (ids.empty()) {
    EXPECT_FALSE(fs::exists(fs::symlink_status(latest, ec))) << when << ": latest exists with no scan";
    return;
  }
  ASSERT_TRUE(fs::is_symlink(latest, ec)) << when << ": " << ids.size() << " scans but no latest link";
  const std::string target = fs::read_symlink(latest, ec).string();
  EXPECT_TRUE(std::find(ids.begin(), ids.end(), target) != ids.end())
      << when << ": latest -> " << target << " is not a complete scan";
  EXPECT_EQ(target, *std::max_element(ids.begin(), ids.end())) << when << ": latest is not the newest scan";
}

unsigned seed() {
  // A failure prints the seed; BOOTHSCAN_CRASH_SEED replays it.
  if (const char* s = std::getenv("BOOTHSCAN_CRASH_SEED")) return static_cast<unsigned>(std::strtoul(s, nullptr, 10));
  return std::random_device{}();
}

TEST(CrashSafety, SigkillAtRandomMomentsOfAHundredScansNeverShowsABrokenScan) {
  const unsigned s = seed();
  SCOPED_TRACE("BOOTHSCAN_CRASH_SEED=" + std::to_string(s));
  std::mt19937 rng(s);
  // keep_last keeps retention (rename to .removing, delete) among the moments hit.
  Booth b(Keys{{"storage.keep_last", "3"}, {"replay.realtime", "false"}});
  ASSERT_NO_FATAL_FAILURE(b.start_ready());

  // One undisturbed scan gives the span the kills are spread over.
  const auto t0 = Clock::now();
  const json first = capture_wait(b);
  ASSERT_TRUE(first.value("ok", false)) << first.dump() << "\nlog:\n" << b.log();
  const auto scan_ms = std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - t0).count();
  std::uniform_int_distribution<long> when_ms(0, scan_ms + scan_ms / 4);

  int killed_mid_scan = 0;
  for (int i = 1; i < 100; ++i) {
    const std::string at = "scan " + std::to_string(i);
    const json r = b.request(R"({"cmd":"capture"})");
    if (r.value("error", "") == "not_ready") {  // ring refilling after a restart
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      --i;
      continue;
    }
    ASSERT_TRUE(r.value("ok", false)) << at << ": " << r.dump() << "\nlog:\n" << b.log();
    std::this_thread::sleep_for(std::chrono::milliseconds(when_ms(rng)));
    const json status = b.request(R"({"cmd":"status"})", std::chrono::milliseconds(2000));
    if (status.value("busy", false)) ++killed_mid_scan;
    b.kill_now();
    expect_only_complete_scans(b, at + ", just killed");
    ASSERT_NO_FATAL_FAILURE(b.start_ready());
    expect_recovered(b, at + ", restarted");
    if (HasFailure()) break;
  }
  // The random moments must really fall inside scans, not only between them.
  EXPECT_GE(killed_mid_scan, 20) << "of 99 kills only " << killed_mid_scan << " hit a scan in progress";
  std::printf("crash safety: 99 kills, %d during a scan (scan %lld ms)\n", killed_mid_scan,
              static_cast<long long>(scan_ms));
  EXPECT_EQ(b.stop(), 0);
}

struct CommitStepCase {
  const char* step;
  int nth;       // the step's n-th occurrence is the second scan's
  bool renamed;  // the second scan was renamed into place before the kill
};

class CrashAtCommitStep : public ::testing::TestWithParam<CommitStepCase> {};

TEST_P(CrashAtCommitStep, RestartShowsTheScanWholeOrNotAtAll) {
  const CommitStepCase c = GetParam();
  Booth b(Keys{{"storage.keep_last", "1"}});
  // The first scan passes every step; the process dies at the second one's.
  b.set_env("BOOTHSCAN_TEST_STORE_FAULT", std::string(c.step) + ":kill@" + std::to_string(c.nth));
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  const json first = capture_wait(b);
  ASSERT_TRUE(first.value("ok", false)) << first.dump() << "\nlog:\n" << b.log();
  // Right after a scan the ring may hold no frame pair yet (not_ready): ask
  // again until the capture is taken.
  json second = b.request(R"({"cmd":"capture","wait":true})");
  for (const auto until = Clock::now() + std::chrono::seconds(10);
       second.is_object() && second.value("error", "") == "not_ready" && Clock::now() < until;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    second = b.request(R"({"cmd":"capture","wait":true})");
  }
  EXPECT_TRUE(second.is_null()) << "the daemon answered although it should have died: " << second.dump();
  int sig = 0;
  const auto end = Clock::now() + kScanTimeout;
  while (b.alive(&sig) && Clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_EQ(sig, SIGKILL) << "boothscand should have died at " << c.step << "; log:\n" << b.log();
  expect_only_complete_scans(b, std::string("killed at ") + c.step);

  b.set_env("BOOTHSCAN_TEST_STORE_FAULT", "");
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  expect_recovered(b, std::string("restarted after a kill at ") + c.step);
  const auto ids = b.entries("");
  const std::string newest = ids.empty() ? "" : *std::max_element(ids.begin(), ids.end());
  if (c.renamed)
    EXPECT_NE(newest, first.value("scan", "")) << "the renamed second scan must survive and be latest";
  else
    EXPECT_EQ(newest, first.value("scan", "")) << "a scan killed before its rename must not appear";
  const json again = capture_wait(b);
  EXPECT_TRUE(again.value("ok", false)) << "capture after the restart: " << again.dump();
  EXPECT_EQ(b.stop(), 0);
}

INSTANTIATE_TEST_SUITE_P(Steps, CrashAtCommitStep,
                         // Retention has nothing to do at the first scan (keep_last = 1): its first
                         // occurrence is the second scan's.
                         ::testing::Values(CommitStepCase{"sync_dir", 2, false}, CommitStepCase{"rename", 2, false},
                                           CommitStepCase{"sync_parent", 2, true},
                                           CommitStepCase{"link_latest", 2, true},
                                           CommitStepCase{"retention", 1, true}),
                         [](const auto& test) { return std::string(test.param.step); });

}  // namespace
