// tests/system/storage_full_test.cpp — the real boothscand writing its scans
// onto a real, tiny filesystem that fills up: a tmpfs mounted for the test
// (needs root / CAP_SYS_ADMIN; skipped with the reason where mount is not
// permitted). ENOSPC comes from the kernel, nothing is injected; and the
// min_free_mb check refusing a scan before it is written.
#include <sys/mount.h>
#include <sys/statvfs.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>

#include "tests/system/booth.h"

namespace {

using namespace boothscan::system_test;

constexpr const char* kSize = "size=8m,mode=0700";

class StorageFull : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directory(mount_point());
    if (::mount("boothscan-system-test", mount_point().c_str(), "tmpfs", MS_NOSUID | MS_NODEV, kSize) != 0)
      GTEST_SKIP() << "cannot mount an 8 MiB tmpfs on " << mount_point() << ": " << std::strerror(errno)
                   << " (needs root / CAP_SYS_ADMIN)";
    mounted_ = true;
  }
  void TearDown() override {
    if (mounted_) ::umount2(mount_point().c_str(), MNT_DETACH);
  }
  fs::path mount_point() const { return tmp_ / "fs"; }

  // Fills the filesystem until `leave_bytes` are left for unprivileged writers.
  void fill_leaving(std::uint64_t leave_bytes) {
    struct statvfs v {};
    ASSERT_EQ(::statvfs(mount_point().c_str(), &v), 0);
    const std::uint64_t avail = static_cast<std::uint64_t>(v.f_bavail) * v.f_frsize;
    ASSERT_GT(avail, leave_bytes);
    std::ofstream out(mount_point() / "filler", std::ios::binary);
    const std::string block(64 * 1024, 'x');
    std::uint64_t left = avail - leave_bytes;
    while (left > 0 && out) {
      const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(left, block.size()));
      out.write(block.data(), static_cast<std::streamsize>(n));
      left -= n;
    }
    out.close();
  }

  boothscan::test::TempDir tmp_{"storage-full"};
  bool mounted_ = false;
};

TEST_F(StorageFull, ADiskThatFillsUpGivesAClearFailureARecordAndLeavesOlderScansIntact) {
  Booth b(Keys{{"storage.scans_dir", "\"" + (mount_point() / "scans").string() + "\""},
               {"storage.state_dir", "\"" + (mount_point() / "state").string() + "\""}});
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  const json first = capture_wait(b);
  ASSERT_TRUE(first.value("ok", false)) << "the first scan, with room: " << first.dump() << "\nlog:\n" << b.log();
  const std::string old_id = first.value("scan", "");
  const fs::path old_dir = mount_point() / "scans" / old_id;
  const std::string old_json = read_file(old_dir / "scan.json");

  ASSERT_NO_FATAL_FAILURE(fill_leaving(8 * 1024));
  const json r = capture_wait(b);
  ASSERT_TRUE(r.is_object()) << "no answer; log:\n" << b.log();
  EXPECT_FALSE(r.value("ok", true)) << "a scan onto a full disk: " << r.dump();
  const std::string message = r.value("message", "");
  EXPECT_NE(message.find("No space left on device"), std::string::npos) << "the error must say why: " << r.dump();
  EXPECT_NE(b.log().find("No space left on device"), std::string::npos) << b.log();

  // status: back to ready, the failure kept for the operator.
  json s;
  ASSERT_TRUE(wait_for_state(b, "ready", std::chrono::seconds(10), &s)) << s.dump();
  ASSERT_TRUE(s["last_failure"].is_object()) << "status must show the failed scan: " << s.dump();
  EXPECT_NE(s["last_failure"].value("message", "").find("No space left"), std::string::npos) << s.dump();
  EXPECT_EQ(s.value("last_scan", ""), old_id) << s.dump();
  const std::string failed_id = s["last_failure"].value("scan", "");

  // On disk: no partial left, the failure recorded, the older scan as it was.
  EXPECT_TRUE(b.entries(".partial").empty()) << "a partial scan was left on the full disk";
  // The record is written after the partial is removed, so it fits.
  EXPECT_TRUE(fs::exists(mount_point() / "scans" / (failed_id + ".failed.json")))
      << "no failed-scan record " << failed_id << ".failed.json";
  EXPECT_EQ(read_file(old_dir / "scan.json"), old_json) << "the older scan changed";
  EXPECT_TRUE(fs::exists(old_dir / "model.obj"));
  EXPECT_EQ(fs::read_symlink(mount_point() / "scans" / "latest").string(), old_id) << "latest must stay on the old scan";

  // Room again: the next scan is written.
  fs::remove(mount_point() / "filler");
  const json again = capture_wait(b);
  EXPECT_TRUE(again.value("ok", false)) << "a scan after space was freed: " << again.dump() << "\nlog:\n" << b.log();
  EXPECT_EQ(b.stop(), 0) << b.log();
}

TEST_F(StorageFull, MinFreeMbAboveWhatIsFreeRefusesTheScanBeforeWriting) {
  Booth b(Keys{{"storage.scans_dir", "\"" + (mount_point() / "scans").string() + "\""},
               {"storage.min_free_mb", "64"}});  // more than the 8 MiB filesystem has
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  const json r = capture_wait(b);
  EXPECT_FALSE(r.value("ok", true)) << r.dump();
  EXPECT_NE(r.value("message", "").find("min_free_mb"), std::string::npos) << "the error names the key: " << r.dump();
  const json s = b.request(R"({"cmd":"status"})");
  ASSERT_TRUE(s["last_failure"].is_object()) << s.dump();
  EXPECT_TRUE(b.entries(".partial").empty());
  EXPECT_TRUE(b.entries("").empty()) << "nothing written";
  EXPECT_EQ(b.stop(), 0) << b.log();
}

}  // namespace
