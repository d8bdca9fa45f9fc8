// The scan store on real files in a temporary directory: atomic commit,
// abort, crash recovery, retention, free-space refusal, injected storage
// faults, and refusal of paths that leave the store.
#include "daemon/scan_store.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "core/image_io.h"
#include "core/recording.h"
#include "core/scan_json.h"
#include "tests/support/temp_dir.h"

namespace boothscan::daemon {
using core::iso8601_utc;
using core::ScanMeta;
using core::scan_json_text;
using core::write_scan_json;
using core::CameraInfo;
using core::CameraStreamInfo;
namespace {
namespace fs = std::filesystem;
using core::Errc;
using core::Result;
using test::TempDir;

// 2026-12-14 22:30:15 UTC.
std::chrono::system_clock::time_point test_time(int offset_s, int ms = 0) {
  return std::chrono::system_clock::time_point(std::chrono::seconds(1797287415 + offset_s)) +
         std::chrono::milliseconds(ms);
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_text(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

std::string link_target(const fs::path& p) {
  std::error_code ec;
  return fs::read_symlink(p, ec).string();
}

std::set<std::string> dir_names(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
  return names;
}

// Fails one step (optionally only for one target) with an errno, as the
// kernel would.
class StepFault : public FaultInjector {
 public:
  StepFault() = default;
  StepFault(StoreStep step, int err, std::string what = {}) : armed_(true), step_(step), err_(err), what_(std::move(what)) {}
  int before(StoreStep step, std::string_view what) override {
    seen.insert(step);
    if (!armed_ || step != step_ || (!what_.empty() && what != what_)) return 0;
    ++fired;
    return err_;
  }
  void disarm() { armed_ = false; }
  std::set<StoreStep> seen;
  int fired = 0;

 private:
  bool armed_ = false;
  StoreStep step_ = StoreStep::CheckSpace;
  int err_ = 0;
  std::string what_;
};

std::unique_ptr<ScanStore> open_store(const fs::path& dir, int keep_last = 0, FaultInjector* faults = nullptr) {
  StoreParams p;
  p.scans_dir = dir;
  p.min_free_mb = 0;
  p.keep_last = keep_last;
  p.faults = faults;
  auto store = ScanStore::open(p);
  EXPECT_TRUE(store.has_value()) << "open failed: " << (store ? "" : store.error().message);
  return store ? std::move(*store) : nullptr;
}

// What the worker does: begin, write the model and scan.json, commit; on any
// error a failed-scan record.
Result<CommitResult> write_scan(ScanStore& store, const std::string& id, const std::string& payload) {
  auto w = store.begin(id);
  if (!w) {
    (void)store.record_failure(id, w.error());
    return std::unexpected(w.error());
  }
  auto done = [&]() -> Result<CommitResult> {
    auto r = w->write_step(StoreStep::WriteFile, "model.obj", [&](const fs::path& dir) {
      return core::write_file_atomically(dir / "model.obj", std::as_bytes(std::span(payload.data(), payload.size())));
    });
    if (!r) return std::unexpected(r.error());
    ScanMeta meta;
    meta.id = id;
    r = w->write_step(StoreStep::WriteFile, "scan.json",
                      [&](const fs::path& dir) { return write_scan_json(dir, meta); });
    if (!r) return std::unexpected(r.error());
    return w->commit();
  }();
  if (!done) (void)w->fail(done.error());
  return done;
}

std::string must_id(ScanStore& store, int offset_s) {
  auto id = store.new_id(test_time(offset_s));
  EXPECT_TRUE(id.has_value());
  return id ? *id : std::string();
}

TEST(ScanId, IsUtcToTheMillisecondAndSortsByTime) {
  TempDir tmp("store");
  auto store = open_store(tmp.path());
  ASSERT_TRUE(store);
  auto a = store->new_id(test_time(0, 42));
  auto b = store->new_id(test_time(0, 43));
  auto c = store->new_id(test_time(3600));
  ASSERT_TRUE(a && b && c);
  EXPECT_EQ(*a, "20261214-223015-042");
  EXPECT_EQ(ScanStore::id_time(*a), "2026-12-14T22:30:15.042Z");
  EXPECT_LT(*a, *b);
  EXPECT_LT(*b, *c);
}

TEST(ScanId, GetsASuffixOnCollisionThatStillSorts) {
  TempDir tmp("store");
  auto store = open_store(tmp.path());
  ASSERT_TRUE(store);
  auto a = store->new_id(test_time(0, 42));
  ASSERT_TRUE(a);
  ASSERT_TRUE(write_scan(*store, *a, "a"));
  auto b = store->new_id(test_time(0, 42));  // same millisecond, first one on disk
  auto c = store->new_id(test_time(0, 42));  // same millisecond, b only handed out
  ASSERT_TRUE(b && c);
  EXPECT_EQ(*b, "20261214-223015-042-01");
  EXPECT_NE(*c, *b);
  EXPECT_TRUE(ScanStore::is_scan_id(*b) && ScanStore::is_scan_id(*c)) << *b << " " << *c;
  EXPECT_LT(*a, *b);
  EXPECT_LT(*b, "20261214-223015-043") << "a suffixed id must sort before the next millisecond";
}

TEST(ScanId, GrammarRejectsEverythingElse) {
  for (const char* bad : {"", "latest", "..", "20261214-223015-04", "20261214-223015-042-00", "20261214-223015-042-1",
                          "20261214-223015-042.partial", "20261214_223015_042", "../20261214-223015-0",
                          "2026121a-223015-042", "20261214-223015-042/"})
    EXPECT_FALSE(ScanStore::is_scan_id(bad)) << "\"" << bad << "\" was taken for a scan id";
  EXPECT_TRUE(ScanStore::is_scan_id("20261214-223015-042"));
  EXPECT_TRUE(ScanStore::is_scan_id("20261214-223015-042-99"));
}

TEST(ScanStore, CommitMakesACompleteDirAndLatestPointsAtIt) {
  TempDir tmp("store");
  auto store = open_store(tmp.path());
  ASSERT_TRUE(store);
  const std::string id = must_id(*store, 0);
  auto w = store->begin(id);
  ASSERT_TRUE(w) << w.error().message;
  EXPECT_EQ(w->partial_dir(), tmp / (id + ".partial"));
  EXPECT_TRUE(fs::is_directory(w->partial_dir()));
  EXPECT_FALSE(fs::exists(tmp / id)) << "the scan must not be visible before commit";
  write_text(w->partial_dir() / "model.obj", "o x\n");
  auto done = w->commit();
  ASSERT_TRUE(done) << done.error().message;
  EXPECT_TRUE(done->warnings.empty()) << done->warnings.front();
  EXPECT_EQ(done->path, tmp / id);
  EXPECT_EQ(read_text(tmp / id / "model.obj"), "o x\n");
  EXPECT_FALSE(fs::exists(tmp / (id + ".partial")));
  EXPECT_EQ(link_target(tmp / "latest"), id) << "latest must be a relative link to the id";
  auto latest = store->resolve("latest");
  ASSERT_TRUE(latest) << latest.error().message;
  EXPECT_EQ(*latest, tmp / id);
  EXPECT_FALSE(fs::exists(tmp / ".latest.tmp"));
}

TEST(ScanStore, AbortAndDestructionLeaveNothing) {
  TempDir tmp("store");
  auto store = open_store(tmp.path());
  ASSERT_TRUE(store);
  const auto before = dir_names(tmp.path());
  {
    auto w = store->begin(must_id(*store, 0));
    ASSERT_TRUE(w);
    write_text(w->partial_dir() / "model.obj", "o x\n");
    w->abort();
  }
  {
    auto w = store->begin(must_id(*store, 1));
    ASSERT_TRUE(w);
    fs::create_directories(w->partial_dir() / "recording" / "depth");
  }  // destroyed without commit
  EXPECT_EQ(dir_names(tmp.path()), before);
}

TEST(ScanStore, OpenRemovesCrashLeftoversButNothingElse) {
  TempDir tmp("store");
  fs::create_directories(tmp / "20261214-223015-042.partial" / "recording");
  write_text(tmp / "20261214-223015-042.partial" / "model.obj.tmp", "half");
  fs::create_directories(tmp / "20261214-223016-000.removing");
  fs::create_directories(tmp / "holiday.partial");  // not ours: no scan-id stem
  write_text(tmp / "notes.txt", "keep");
  {
    auto store = open_store(tmp.path());
    ASSERT_TRUE(store);
    EXPECT_EQ(store->recovery().partials_removed, 2);
    EXPECT_FALSE(store->recovery().latest_repaired) << "no scan, no latest: nothing to repair";
  }
  EXPECT_EQ(dir_names(tmp.path()), (std::set<std::string>{".lock", "holiday.partial", "notes.txt"}));
}

TEST(ScanStore, OpenRepairsADanglingLatest) {
  TempDir tmp("store");
  fs::create_directories(tmp / "20261214-223015-042");
  fs::create_directories(tmp / "20261214-223017-000");
  fs::create_directories(tmp / "20261214-223018-000.partial");  // newer, but not complete
  fs::create_symlink("20261214-223019-000", tmp / "latest");    // removed scan
  auto store = open_store(tmp.path());
  ASSERT_TRUE(store);
  EXPECT_TRUE(store->recovery().latest_repaired);
  EXPECT_EQ(store->recovery().latest, "20261214-223017-000");
  EXPECT_EQ(link_target(tmp / "latest"), "20261214-223017-000");
}

// A crash between a scan's rename and its `latest` link (the kill tests of
// tests/system/crash_safety_test.cpp) leaves latest one scan behind.
TEST(ScanStore, OpenMovesALatestLeftOnAnOlderScanToTheNewest) {
  TempDir tmp("store");
  fs::create_directories(tmp / "20261214-223015-042");
  fs::create_directories(tmp / "20261214-223017-000");
  fs::create_symlink("20261214-223015-042", tmp / "latest");
  auto store = open_store(tmp.path());
  ASSERT_TRUE(store);
  EXPECT_TRUE(store->recovery().latest_repaired);
  EXPECT_EQ(link_target(tmp / "latest"), "20261214-223017-000") << "latest must name the newest complete scan";
}

TEST(ScanStore, OpenRepairsALatestPointingOutsideAndAMissingOne) {
  {
    TempDir tmp("store");
    fs::create_directories(tmp / "20261214-223015-042");
    fs::create_directory_symlink("/etc", tmp / "latest");
    auto store = open_store(tmp.path());
    ASSERT_TRUE(store);
    EXPECT_EQ(link_target(tmp / "latest"), "20261214-223015-042");
  }
  {
    TempDir tmp("store");
    fs::create_directories(tmp / "20261214-223015-042");
    auto store = open_store(tmp.path());
    ASSERT_TRUE(store);
    EXPECT_TRUE(store->recovery().latest_repaired);
    EXPECT_EQ(link_target(tmp / "latest"), "20261214-223015-042");
  }
}

TEST(ScanStore, ASecondStoreOnTheSameDirectoryIsBusy) {
  TempDir tmp("store");
  auto first = open_store(tmp.path());
  ASSERT_TRUE(first);
  StoreParams p;
  p.scans_dir = tmp.path();
  auto second = ScanStore::open(p);
  ASSERT_FALSE(second) << "two stores must not share a directory (each would delete the other's partials)";
  EXPECT_EQ(second.error().code, Errc::Busy) << second.error().message;
}

TEST(ScanStore, RetentionKeepsExactlyKeepLastAndTouchesNothingElse) {
  TempDir tmp("store");
  auto store = open_store(tmp.path(), 3);
  ASSERT_TRUE(store);
  fs::create_directories(tmp / "operator-notes");
  write_text(tmp / "README", "x");
  std::vector<std::string> ids;
  for (int i = 0; i < 5; ++i) {
    // Another writer's partial, appearing after open(): never removed.
    if (i == 2) fs::create_directories(tmp / "20261214-220000-000.partial");
    ids.push_back(must_id(*store, i));
    auto done = write_scan(*store, ids.back(), "scan " + std::to_string(i));
    ASSERT_TRUE(done) << done.error().message;
    EXPECT_TRUE(done->warnings.empty());
    if (i == 3) {
      EXPECT_EQ(done->removed, std::vector<std::string>{ids[0]});
    }
  }
  auto list = store->list();
  ASSERT_TRUE(list);
  std::vector<std::string> listed;
  for (const auto& s : *list) listed.push_back(s.id);
  EXPECT_EQ(listed, (std::vector<std::string>{ids[4], ids[3], ids[2]}));
  EXPECT_EQ(read_text(tmp / ids[2] / "model.obj"), "scan 2") << "a kept scan must be untouched";
  EXPECT_TRUE(fs::exists(tmp / "operator-notes"));
  EXPECT_TRUE(fs::exists(tmp / "README"));
  EXPECT_TRUE(fs::exists(tmp / "20261214-220000-000.partial"));
}

TEST(ScanStore, RetentionNeverRemovesTheScanJustWritten) {
  TempDir tmp("store");
  auto store = open_store(tmp.path(), 1);
  ASSERT_TRUE(store);
  ASSERT_TRUE(write_scan(*store, must_id(*store, 100), "newer"));
  // The clock went back: the new scan has the smaller id.
  const std::string older_clock = must_id(*store, 0);
  auto done = write_scan(*store, older_clock, "written last");
  ASSERT_TRUE(done);
  EXPECT_TRUE(fs::exists(tmp / older_clock)) << "the scan just written was removed by retention";
  EXPECT_EQ(link_target(tmp / "latest"), older_clock);
}

TEST(ScanStore, FreeSpaceBelowMinFreeMbIsAClearError) {
  TempDir tmp("store");
  StoreParams p;
  p.scans_dir = tmp.path();
  p.min_free_mb = 10000000;  // the schema's maximum, 9.5 TiB
  auto store = ScanStore::open(p);
  ASSERT_TRUE(store);
  auto free = (*store)->free_mb();
  ASSERT_TRUE(free) << free.error().message;
  ASSERT_LT(*free, 10000000u) << "this test needs a filesystem with less than 9.5 TiB free";
  const std::string id = *(*store)->new_id(test_time(0));
  auto w = (*store)->begin(id);
  ASSERT_FALSE(w);
  EXPECT_EQ(w.error().code, Errc::Io);
  const std::string& m = w.error().message;
  EXPECT_NE(m.find("storage.min_free_mb = 10000000"), std::string::npos) << m;
  EXPECT_NE(m.find("only " + std::to_string(*free) + " MiB free"), std::string::npos) << m;
  EXPECT_NE(m.find(tmp.path().string()), std::string::npos) << m;
  EXPECT_FALSE(fs::exists(tmp / (id + ".partial")));
}

struct FaultCase {
  StoreStep step;
  int err;
  const char* what;  // target to fail ("" = any)
};

class StoreFault : public ::testing::TestWithParam<FaultCase> {};

// Every step before the rename: the new scan never appears, a failed-scan
// record names the error, older scans and latest are as they were.
TEST_P(StoreFault, FailedScanLeavesOlderScansIntactAndARecord) {
  const FaultCase c = GetParam();
  TempDir tmp("store");
  StepFault faults;
  auto store = open_store(tmp.path(), 2, &faults);
  ASSERT_TRUE(store);
  const std::string old1 = must_id(*store, 0), old2 = must_id(*store, 1);
  ASSERT_TRUE(write_scan(*store, old1, "old one"));
  ASSERT_TRUE(write_scan(*store, old2, "old two"));
  const auto before = dir_names(tmp.path());

  faults = StepFault(c.step, c.err, c.what);
  const std::string id = must_id(*store, 2);
  auto done = write_scan(*store, id, "new");
  ASSERT_FALSE(done) << "a fault at " << store_step_name(c.step) << " must fail the scan";
  EXPECT_EQ(faults.fired, 1);
  EXPECT_EQ(done.error().code, Errc::Io);
  EXPECT_NE(done.error().message.find(std::strerror(c.err)), std::string::npos) << done.error().message;

  EXPECT_FALSE(fs::exists(tmp / id));
  EXPECT_FALSE(fs::exists(tmp / (id + ".partial")));
  EXPECT_EQ(read_text(tmp / old1 / "model.obj"), "old one");
  EXPECT_EQ(read_text(tmp / old2 / "model.obj"), "old two");
  EXPECT_EQ(link_target(tmp / "latest"), old2);
  auto after = dir_names(tmp.path());
  EXPECT_EQ(after.erase(id + ".failed.json"), 1u) << "no failed-scan record";
  EXPECT_EQ(after, before) << "the failed scan changed other entries";

  auto list = store->list();
  ASSERT_TRUE(list);
  ASSERT_EQ(list->size(), 3u);
  EXPECT_EQ((*list)[0].id, id);
  EXPECT_EQ((*list)[0].state, StoredScan::State::Failed);
  EXPECT_EQ((*list)[0].error, "io");
  EXPECT_EQ((*list)[0].message, done.error().message);
}

INSTANTIATE_TEST_SUITE_P(
    EachStep, StoreFault,
    ::testing::Values(FaultCase{StoreStep::CheckSpace, EIO, ""}, FaultCase{StoreStep::CreateDir, ENOSPC, ""},
                      FaultCase{StoreStep::WriteFile, ENOSPC, "model.obj"},
                      FaultCase{StoreStep::WriteFile, EIO, "scan.json"}, FaultCase{StoreStep::SyncDir, EIO, ""},
                      FaultCase{StoreStep::Rename, ENOSPC, ""}),
    [](const auto& p) {
      return std::string(store_step_name(p.param.step)) + "_" + (p.param.err == EIO ? "EIO" : "ENOSPC") +
             (p.param.what[0] ? std::string("_") + (p.param.what[0] == 'm' ? "model" : "json") : "");
    });

// After the rename the scan is complete: failures are warnings, the scan
// stays, and nothing older is harmed.
class StoreLateFault : public ::testing::TestWithParam<StoreStep> {};

TEST_P(StoreLateFault, CompleteScanStaysAndTheFailureIsAWarning) {
  TempDir tmp("store");
  StepFault faults;
  auto store = open_store(tmp.path(), 2, &faults);
  ASSERT_TRUE(store);
  const std::string old1 = must_id(*store, 0), old2 = must_id(*store, 1);
  ASSERT_TRUE(write_scan(*store, old1, "old one"));
  ASSERT_TRUE(write_scan(*store, old2, "old two"));
  faults = StepFault(GetParam(), EIO);
  const std::string id = must_id(*store, 2);
  auto done = write_scan(*store, id, "new");
  ASSERT_TRUE(done) << done.error().message;
  ASSERT_EQ(done->warnings.size(), 1u);
  EXPECT_EQ(done->warnings[0].rfind(store_step_name(GetParam()), 0), 0u) << done->warnings[0];
  EXPECT_EQ(read_text(tmp / id / "model.obj"), "new");
  EXPECT_EQ(read_text(tmp / old2 / "model.obj"), "old two");
  EXPECT_FALSE(fs::exists(tmp / (id + ".failed.json")));
  if (GetParam() == StoreStep::LinkLatest) {
    EXPECT_EQ(link_target(tmp / "latest"), old2);
  }
  if (GetParam() == StoreStep::Retention) {
    EXPECT_EQ(read_text(tmp / old1 / "model.obj"), "old one");
  }
}

INSTANTIATE_TEST_SUITE_P(AfterRename, StoreLateFault,
                         ::testing::Values(StoreStep::SyncParent, StoreStep::LinkLatest, StoreStep::Retention),
                         [](const auto& p) { return std::string(store_step_name(p.param)); });

TEST(ScanStore, AFailedRecordThatCannotBeWrittenStillRemovesThePartial) {
  TempDir tmp("store");
  StepFault faults;
  auto store = open_store(tmp.path(), 0, &faults);
  ASSERT_TRUE(store);
  const std::string id = must_id(*store, 0);
  auto w = store->begin(id);
  ASSERT_TRUE(w);
  faults = StepFault(StoreStep::WriteFailedRecord, ENOSPC);
  auto r = w->fail(core::Error{Errc::Io, "disk full"});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find(std::strerror(ENOSPC)), std::string::npos) << r.error().message;
  EXPECT_FALSE(fs::exists(w->partial_dir()));
  EXPECT_FALSE(fs::exists(tmp / (id + ".failed.json")));
}

TEST(ScanStore, FaultInjectorIsConsultedAtEveryStep) {
  TempDir tmp("store");
  StepFault faults;
  auto store = open_store(tmp.path(), 1, &faults);
  ASSERT_TRUE(store);
  ASSERT_TRUE(write_scan(*store, must_id(*store, 0), "a"));
  ASSERT_TRUE(write_scan(*store, must_id(*store, 1), "b"));
  auto w = store->begin(must_id(*store, 2));
  ASSERT_TRUE(w);
  (void)w->fail(core::Error{Errc::Cancelled, "test"});
  for (StoreStep s : {StoreStep::CheckSpace, StoreStep::CreateDir, StoreStep::WriteFile, StoreStep::SyncDir,
                      StoreStep::Rename, StoreStep::SyncParent, StoreStep::LinkLatest, StoreStep::Retention,
                      StoreStep::WriteFailedRecord})
    EXPECT_TRUE(faults.seen.count(s)) << store_step_name(s) << " never consulted the fault injector";
}

TEST(ScanStore, ListsNewestFirstWithFilesSizesAndFailures) {
  TempDir tmp("store");
  auto store = open_store(tmp.path());
  ASSERT_TRUE(store);
  const std::string a = must_id(*store, 0), b = must_id(*store, 1), c = must_id(*store, 2);
  ASSERT_TRUE(write_scan(*store, a, "12345"));
  ASSERT_TRUE(store->record_failure(b, core::Error{Errc::Device, "depth camera lost"}));
  ASSERT_TRUE(write_scan(*store, c, "1234567890"));
  fs::create_directory_symlink("/etc", tmp / "20261214-230000-000");  // not a scan: not listed
  auto list = store->list();
  ASSERT_TRUE(list) << list.error().message;
  ASSERT_EQ(list->size(), 3u);
  EXPECT_EQ((*list)[0].id, c);
  EXPECT_EQ((*list)[1].id, b);
  EXPECT_EQ((*list)[2].id, a);
  EXPECT_EQ((*list)[1].state, StoredScan::State::Failed);
  EXPECT_EQ((*list)[1].error, "device");
  EXPECT_EQ((*list)[1].message, "depth camera lost");
  EXPECT_EQ((*list)[0].files, 2);  // model.obj + scan.json
  EXPECT_EQ((*list)[0].size_bytes, 10 + fs::file_size(tmp / c / "scan.json"));
  EXPECT_EQ((*list)[2].time, ScanStore::id_time(a));
}

TEST(ScanStore, ResolveRefusesEverythingButAScanIdOrLatest) {
  TempDir tmp("store");
  auto store = open_store(tmp.path());
  ASSERT_TRUE(store);
  const std::string id = must_id(*store, 0);
  ASSERT_TRUE(write_scan(*store, id, "x"));
  for (const char* bad : {"../../etc/passwd", "..", ".", "", "/etc", "latest/..", "latest/../..", ".lock",
                          ".latest.tmp", "20261214-223015-000/../..", "20261214-223015-000/model.obj",
                          "20261214-223015-000.partial"}) {
    auto r = store->resolve(bad);
    ASSERT_FALSE(r) << "\"" << bad << "\" resolved to " << r->string();
    EXPECT_EQ(r.error().code, Errc::InvalidInput) << bad << ": " << r.error().message;
  }
  auto missing = store->resolve("20261214-230000-000");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, Errc::Io);
  EXPECT_NE(missing.error().message.find("no scan 20261214-230000-000"), std::string::npos) << missing.error().message;
  EXPECT_TRUE(store->resolve(id));
}

TEST(ScanStore, ResolveRefusesSymlinksThatEscapeTheStore) {
  TempDir tmp("store");
  TempDir outside("outside");
  write_text(outside / "secret", "s");
  auto store = open_store(tmp.path());
  ASSERT_TRUE(store);
  const std::string id = must_id(*store, 0);
  ASSERT_TRUE(write_scan(*store, id, "x"));
  // A scan-id name that is a link to somewhere else.
  fs::create_directory_symlink(outside.path(), tmp / "20261214-230000-000");
  auto r = store->resolve("20261214-230000-000");
  ASSERT_FALSE(r) << "a symlinked scan resolved to " << r->string();
  EXPECT_EQ(r.error().code, Errc::InvalidInput) << r.error().message;
  // latest pointing outside, by absolute and by relative path.
  for (const fs::path& target : {fs::path(outside.path()), fs::path("../" + outside.path().filename().string())}) {
    fs::remove(tmp / "latest");
    fs::create_directory_symlink(target, tmp / "latest");
    auto l = store->resolve("latest");
    ASSERT_FALSE(l) << "latest -> " << target << " resolved to " << l->string();
    EXPECT_EQ(l.error().code, Errc::InvalidInput) << l.error().message;
  }
  // latest -> a scan-id link that itself points outside.
  fs::remove(tmp / "latest");
  fs::create_directory_symlink("20261214-230000-000", tmp / "latest");
  EXPECT_FALSE(store->resolve("latest"));
}

TEST(ScanStore, ResolveFileRefusesTraversalAndSymlinksInsideAScan) {
  TempDir tmp("store");
  auto store = open_store(tmp.path());
  ASSERT_TRUE(store);
  const std::string id = must_id(*store, 0);
  ASSERT_TRUE(write_scan(*store, id, "x"));
  fs::create_directories(tmp / id / "recording" / "depth");
  write_text(tmp / id / "recording" / "depth" / "000000.png", "png");
  fs::create_symlink("/etc/passwd", tmp / id / "passwd");
  fs::create_directory_symlink("/etc", tmp / id / "etc");
  auto ok = store->resolve_file(id, "recording/depth/000000.png");
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_EQ(*ok, tmp / id / "recording" / "depth" / "000000.png");
  EXPECT_TRUE(store->resolve_file("latest", "model.obj"));
  for (const char* bad : {"../../../etc/passwd", "/etc/passwd", "passwd", "etc/passwd", "recording/../model.obj",
                          "recording", "", "./model.obj"}) {
    auto r = store->resolve_file(id, bad);
    ASSERT_FALSE(r) << "\"" << bad << "\" resolved to " << r->string();
    EXPECT_EQ(r.error().code, Errc::InvalidInput) << bad << ": " << r.error().message;
  }
  EXPECT_FALSE(store->resolve_file("../x", "model.obj"));
}

TEST(ScanStore, KeepRecordingWritesAReadableRecordingInsideTheScan) {
  TempDir tmp("store");
  auto store = open_store(tmp.path());
  ASSERT_TRUE(store);
  const std::string id = must_id(*store, 0);
  auto w = store->begin(id);
  ASSERT_TRUE(w);
  core::Recording header;
  header.depth_intrinsics = {50, 50, 4, 3, 8, 6, {}};
  header.color_intrinsics = header.depth_intrinsics;
  header.capture_frame = 1;
  core::DepthImage depth(8, 6), background(8, 6);
  core::ColorImage color(8, 6);
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 8; ++x) {
      depth.at(x, y) = static_cast<std::uint16_t>(1000 + 10 * x + y);
      background.at(x, y) = 2500;
      color.at(x, y) = {static_cast<std::uint8_t>(x * 30), static_cast<std::uint8_t>(y * 40), 7};
    }
  std::vector<RecordedFrame> frames = {{0, 0, {}, color.view()}, {1, 33333, depth.view(), color.view()}};
  auto r = w->write_recording(header, frames, background.view());
  ASSERT_TRUE(r) << r.error().message;
  auto done = w->commit();
  ASSERT_TRUE(done);
  auto rec = core::read_recording(tmp / id / "recording");
  ASSERT_TRUE(rec) << rec.error().message;
  EXPECT_EQ(rec->frames.size(), 2u);
  EXPECT_EQ(rec->capture_frame, 1);
  EXPECT_FALSE(rec->background.empty());
  core::DepthImage back;
  ASSERT_TRUE(core::load_depth(*rec, 1, back));
  EXPECT_EQ(back.at(7, 5), depth.at(7, 5));
}

}  // namespace
}  // namespace boothscan::daemon
