// tests/system/storage_fault_test.cpp — ENOSPC and EIO injected into each
// write step of the real boothscand's scan store
// (BOOTHSCAN_TEST_STORE_FAULT, daemon/store_fault_hook.h). A fault before the
// rename fails that scan with a reason and a <id>.failed.json record; a
// fault after it leaves the scan complete (a warning in the log). Either way
// the older scan stays intact and the next capture succeeds.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "tests/system/booth.h"
#include "tests/system/scan_check.h"

using namespace boothscan::system_test;

namespace {

struct FaultCase {
  const char* rule;  // STEP[/WHAT]:ERRNO, applied to the second scan (@2)
  bool scan_fails;   // the step is before the rename
};

class StorageFault : public ::testing::TestWithParam<FaultCase> {};

TEST_P(StorageFault, FailsOrWarnsKeepsOlderScansAndKeepsServing) {
  const FaultCase c = GetParam();
  Booth b;
  b.set_env("BOOTHSCAN_TEST_STORE_FAULT", std::string(c.rule) + "@2");
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  const json first = capture_wait(b);
  ASSERT_TRUE(first.value("ok", false)) << first.dump() << "\nlog:\n" << b.log();
  const std::string first_id = first.value("scan", "");

  const json second = capture_wait(b);
  ASSERT_TRUE(second.is_object()) << "no answer for the faulted scan; log:\n" << b.log();
  if (c.scan_fails) {
    EXPECT_FALSE(second.value("ok", true)) << c.rule << ": " << second.dump();
    EXPECT_FALSE(second.value("message", "").empty()) << "a failed scan must say why: " << second.dump();
    const auto records = b.entries(".failed.json");
    ASSERT_EQ(records.size(), 1u) << c.rule << ": expected one failed-scan record; reply " << second.dump();
    const std::string failed_id = records[0].substr(0, records[0].size() - std::string(".failed.json").size());
    EXPECT_FALSE(fs::exists(b.scans() / failed_id)) << c.rule << ": the failed scan is visible";
    const json record = json::parse(read_file(b.scans() / records[0]), nullptr, false);
    EXPECT_EQ(record.value("id", ""), failed_id) << records[0] << ": " << record.dump();
    EXPECT_FALSE(record.value("message", "").empty()) << records[0] << " must say why: " << record.dump();
  } else {
    EXPECT_TRUE(second.value("ok", false)) << c.rule << " comes after the rename: " << second.dump();
    EXPECT_EQ(check_scan_dir(b.scans() / second.value("scan", "?")), "") << c.rule;
  }
  EXPECT_TRUE(b.entries(".partial").empty()) << c.rule << ": a .partial was left";
  EXPECT_EQ(check_scan_dir(b.scans() / first_id), "") << c.rule << ": the older scan was harmed";

  const json s = b.request(R"({"cmd":"status"})");
  EXPECT_EQ(s.value("state", ""), "ready") << "after " << c.rule << ": " << s.dump();
  const json third = capture_wait(b);
  EXPECT_TRUE(third.value("ok", false)) << "capture after " << c.rule << ": " << third.dump() << "\nlog:\n" << b.log();
  EXPECT_EQ(check_scan_dir(b.scans() / third.value("scan", "?")), "");
  EXPECT_EQ(b.stop(), 0) << b.log();
}

INSTANTIATE_TEST_SUITE_P(
    Steps, StorageFault,
    ::testing::Values(FaultCase{"check_space:ENOSPC", true}, FaultCase{"check_space:EIO", true},
                      FaultCase{"create_dir:ENOSPC", true}, FaultCase{"create_dir:EIO", true},
                      FaultCase{"write_file/model:ENOSPC", true}, FaultCase{"write_file/model:EIO", true},
                      FaultCase{"write_file/scan.json:ENOSPC", true}, FaultCase{"write_file/scan.json:EIO", true},
                      FaultCase{"sync_dir:ENOSPC", true}, FaultCase{"sync_dir:EIO", true},
                      FaultCase{"rename:ENOSPC", true}, FaultCase{"rename:EIO", true},
                      FaultCase{"sync_parent:EIO", false}, FaultCase{"link_latest:ENOSPC", false},
                      FaultCase{"link_latest:EIO", false}),
    [](const auto& test) {
      std::string n = test.param.rule;
      for (char& ch : n)
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      return n;
    });

// The failed-scan record itself cannot be written either (the disk is gone):
// the scan fails, nothing partial stays and the daemon still serves.
TEST(StorageFault, AFailedRecordThatCannotBeWrittenStillLeavesTheDaemonServing) {
  Booth b;
  b.set_env("BOOTHSCAN_TEST_STORE_FAULT", "write_file/model:EIO@1,write_failed_record:EIO@1");
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  const json r = capture_wait(b);
  EXPECT_FALSE(r.value("ok", true)) << r.dump();
  EXPECT_TRUE(b.entries(".partial").empty());
  EXPECT_TRUE(b.entries("").empty()) << "the failed scan is visible";
  const json again = capture_wait(b);
  EXPECT_TRUE(again.value("ok", false)) << again.dump() << "\nlog:\n" << b.log();
  EXPECT_EQ(b.stop(), 0);
}

TEST(StorageFault, AMalformedFaultRuleStopsTheDaemonAtStart) {
  Booth b;
  b.set_env("BOOTHSCAN_TEST_STORE_FAULT", "renam:EIO");
  b.start();
  EXPECT_NE(b.wait_exit(std::chrono::seconds(10)), 0);
  EXPECT_NE(b.log().find("renam"), std::string::npos) << b.log();
}

}  // namespace
