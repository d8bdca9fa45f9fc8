// The scan store on a real, really full filesystem: a 4 MiB tmpfs mounted in
// a temporary directory (needs CAP_SYS_ADMIN; skipped with a message where
// mount is not permitted). No injected faults: ENOSPC comes from the kernel.
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <span>
#include <string>
#include <vector>

#include "core/image_io.h"
#include "daemon/scan_json.h"
#include "daemon/scan_store.h"
#include "tests/support/temp_dir.h"

namespace boothscan::daemon {
namespace {
namespace fs = std::filesystem;

class TinyFs : public ::testing::Test {
 protected:
  void SetUp() override {
    mount_point_ = tmp_ / "mnt";
    fs::create_directory(mount_point_);
    if (::mount("boothscan-test", mount_point_.c_str(), "tmpfs", MS_NOSUID | MS_NODEV, "size=4m,mode=0700") != 0)
      GTEST_SKIP() << "cannot mount a 4 MiB tmpfs on " << mount_point_ << ": " << std::strerror(errno)
                   << " (needs root / CAP_SYS_ADMIN); the disk-full behaviour is covered by injected faults "
                      "in the unit tests";
    mounted_ = true;
  }
  void TearDown() override {
    if (mounted_ && ::umount2(mount_point_.c_str(), MNT_DETACH) != 0)
      ADD_FAILURE() << "umount " << mount_point_ << ": " << std::strerror(errno);
  }
  test::TempDir tmp_{"tinyfs"};
  fs::path mount_point_;
  bool mounted_ = false;
};

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

core::Result<void> write_bytes(const fs::path& p, std::size_t n, char fill) {
  const std::string data(n, fill);
  return core::write_file_atomically(p, std::as_bytes(std::span(data.data(), data.size())));
}

TEST_F(TinyFs, DiskFullIsAClearErrorAndOlderScansStayIntact) {
  const fs::path scans = mount_point_ / "scans";
  StoreParams params;
  params.scans_dir = scans;
  params.min_free_mb = 0;
  auto opened = ScanStore::open(params);
  ASSERT_TRUE(opened) << opened.error().message;
  ScanStore& store = **opened;

  // One complete older scan.
  const std::string old_id = *store.new_id();
  {
    auto w = store.begin(old_id);
    ASSERT_TRUE(w) << w.error().message;
    ASSERT_TRUE(w->write_step(StoreStep::WriteFile, "model.obj",
                              [](const fs::path& d) { return write_bytes(d / "model.obj", 100000, 'o'); }));
    ScanMeta meta;
    meta.id = old_id;
    ASSERT_TRUE(write_scan_json(w->partial_dir(), meta));
    auto done = w->commit();
    ASSERT_TRUE(done) << done.error().message;
  }
  const std::string old_model = read_text(scans / old_id / "model.obj");

  // Fill the filesystem with 64 KiB files until the kernel says ENOSPC, then
  // free one: room for a failed-scan record, not for a scan.
  std::vector<fs::path> filler;
  for (int i = 0;; ++i) {
    const fs::path f = mount_point_ / ("fill-" + std::to_string(i));
    auto r = write_bytes(f, 64 * 1024, 'x');
    if (!r) {
      ASSERT_NE(r.error().message.find(std::strerror(ENOSPC)), std::string::npos)
          << "filling stopped with something other than ENOSPC: " << r.error().message;
      break;
    }
    filler.push_back(f);
    ASSERT_LT(i, 1000) << "a 4 MiB tmpfs took more than 64 MiB";
  }
  ASSERT_FALSE(filler.empty());
  fs::remove(filler.back());
  auto free = store.free_mb();
  ASSERT_TRUE(free);
  std::printf("tiny tmpfs: %zu filler files of 64 KiB, %llu MiB free after freeing one\n", filler.size(),
              static_cast<unsigned long long>(*free));

  // A scan with a 1 MiB model: the write itself hits ENOSPC.
  const std::string id = *store.new_id();
  auto w = store.begin(id);
  ASSERT_TRUE(w) << w.error().message;
  auto r = w->write_step(StoreStep::WriteFile, "model.obj",
                         [](const fs::path& d) { return write_bytes(d / "model.obj", 1 << 20, 'n'); });
  ASSERT_FALSE(r) << "1 MiB fitted into a full 4 MiB filesystem";
  EXPECT_EQ(r.error().code, core::Errc::Io);
  EXPECT_NE(r.error().message.find("model.obj"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find(std::strerror(ENOSPC)), std::string::npos) << r.error().message;
  std::printf("disk full error: %s\n", r.error().message.c_str());
  auto recorded = w->fail(r.error());
  EXPECT_TRUE(recorded) << "failed-scan record: " << recorded.error().message;

  EXPECT_FALSE(fs::exists(scans / id));
  EXPECT_FALSE(fs::exists(scans / (id + ".partial")));
  EXPECT_TRUE(fs::exists(scans / (id + ".failed.json")));
  EXPECT_EQ(read_text(scans / old_id / "model.obj"), old_model) << "the older scan changed";
  EXPECT_EQ(fs::read_symlink(scans / "latest"), old_id);

  // With min_free_mb = 1 the same full disk is refused before writing.
  params.min_free_mb = 1;
  opened->reset();
  auto strict = ScanStore::open(params);
  ASSERT_TRUE(strict) << strict.error().message;
  auto refused = (*strict)->begin(*(*strict)->new_id());
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("storage.min_free_mb = 1"), std::string::npos) << refused.error().message;
  std::printf("refused: %s\n", refused.error().message.c_str());
}

}  // namespace
}  // namespace boothscan::daemon
