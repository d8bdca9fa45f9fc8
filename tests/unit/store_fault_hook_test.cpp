// The BOOTHSCAN_TEST_STORE_FAULT grammar: which step, which target, which
// occurrence fails, and malformed rules refused with the rule named.
#include "daemon/store_fault_hook.h"

#include <gtest/gtest.h>

#include <cerrno>

namespace boothscan::daemon {
namespace {

TEST(StoreFaultHook, FailsOnlyTheNamedStepTargetAndOccurrence) {
  auto f = parse_store_faults("write_file/scan.json:ENOSPC@2,rename:EIO");
  ASSERT_TRUE(f) << f.error().message;
  ASSERT_TRUE(*f);
  FaultInjector& in = **f;
  EXPECT_EQ(in.before(StoreStep::WriteFile, "model"), 0) << "another target";
  EXPECT_EQ(in.before(StoreStep::WriteFile, "scan.json"), 0) << "first occurrence, @2 waits";
  EXPECT_EQ(in.before(StoreStep::WriteFile, "scan.json"), ENOSPC) << "second occurrence";
  EXPECT_EQ(in.before(StoreStep::WriteFile, "scan.json"), 0) << "@2 acts once";
  EXPECT_EQ(in.before(StoreStep::Rename, "x"), EIO);
  EXPECT_EQ(in.before(StoreStep::Rename, "y"), EIO) << "without @N on every one";
  EXPECT_EQ(in.before(StoreStep::SyncDir, "x"), 0);
}

TEST(StoreFaultHook, EmptySpecMeansNoInjector) {
  auto f = parse_store_faults("");
  ASSERT_TRUE(f);
  EXPECT_FALSE(*f);
}

TEST(StoreFaultHook, MalformedRulesAreRefusedNamingTheRule) {
  for (const char* bad : {"rename", "renam:EIO", "rename:EWHAT", "rename:EIO@0", "rename:EIO@x", "write_file/:EIO",
                          "rename:EIO,"}) {
    auto f = parse_store_faults(bad);
    if (std::string(bad) == "rename:EIO,") {
      EXPECT_TRUE(f) << "a trailing comma is harmless";
      continue;
    }
    ASSERT_FALSE(f) << bad << " was accepted";
    EXPECT_EQ(f.error().code, core::Errc::InvalidInput);
    EXPECT_NE(f.error().message.find(std::string(bad).substr(0, 4)), std::string::npos) << f.error().message;
  }
}

}  // namespace
}  // namespace boothscan::daemon
