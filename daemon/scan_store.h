// daemon/scan_store.h — the scan directory store (DESIGN.md §2 scan
// directory, §5 storage): ids, atomic scan directories, the `latest` link,
// retention, failed-scan records, listing and safe lookup.
//
// Layout of <scans_dir>:
//   20261214-223015-042/          a complete scan (only ever appears whole)
//   20261214-223015-042.partial/  a scan being written (removed on start: crash leftover)
//   20261214-223015-042.failed.json  {"id","time","error","message"} of a failed scan
//   20261214-223015-042.removing/ a scan being deleted by retention (removed on start)
//   latest -> 20261214-223015-042 relative symlink to the newest complete scan
//   .lock                         flock()ed by the one store that owns the directory
//
// Scan ids: "YYYYMMDD-HHMMSS-mmm" (UTC, milliseconds), plus "-NN" (01..99)
// when that name is taken; lexicographic order = time order. Only names of
// exactly this grammar are scans: nothing else in the directory is ever
// listed, resolved or deleted.
//
// Writing a scan (the worker thread):
//   auto w = store.begin(store.new_id());      // free-space check, mkdir <id>.partial/
//   w->write_step(StoreStep::WriteFile, "model", [&](auto& dir) { return r.write(dir); });
//   write_scan_json(w->partial_dir(), meta);    // daemon/scan_json.h
//   auto done = w->commit();                    // fsync, rename, fsync parent, latest, retention
//   // on any error: w->fail(error) -> partial removed, <id>.failed.json written
// A ScanWriter destroyed without commit() or fail() aborts (removes the partial).
//
// Thread-safety: ScanStore's methods may be called from several threads (the
// worker writes while the event loop lists and resolves). A ScanWriter is
// used by one thread. The store must outlive its writers.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.h"
#include "core/frame.h"
#include "core/recording.h"

namespace boothscan::daemon {

// Every step of writing a scan that can fail on a full or broken disk; the
// FaultInjector is consulted before each one.
enum class StoreStep {
  CheckSpace,         // statvfs against min_free_mb
  CreateDir,          // mkdir <id>.partial/
  WriteFile,          // a file written into the partial dir (scan.json, model, recording)
  SyncDir,            // fsync <id>.partial/
  Rename,             // <id>.partial -> <id>
  SyncParent,         // fsync <scans_dir>
  LinkLatest,         // latest.tmp symlink + rename over latest
  Retention,          // removing an old scan beyond keep_last
  WriteFailedRecord,  // <id>.failed.json
};
const char* store_step_name(StoreStep step) noexcept;  // "check_space", "create_dir", ...

// Test hook for storage faults; null in production. before() returns 0 to let
// the step run, or an errno (ENOSPC, EIO, ...) to make it fail exactly as if
// the system call had returned it. `what` names the step's target (a file
// name, a scan id).
class FaultInjector {
 public:
  virtual ~FaultInjector() = default;
  virtual int before(StoreStep step, std::string_view what) = 0;
};

struct StoreParams {
  std::filesystem::path scans_dir = "/var/lib/boothscan/scans";  // storage.scans_dir; created if missing
  int min_free_mb = 200;   // storage.min_free_mb: begin() refuses below this many MiB free
  int keep_last = 0;       // storage.keep_last: 0 = keep all complete scans (and failed records)
  FaultInjector* faults = nullptr;  // not owned; must outlive the store
};

// What open() found and cleaned up (for one log line at start).
struct RecoveryReport {
  int partials_removed = 0;   // <id>.partial/ and <id>.removing/ leftovers of a crash
  bool latest_repaired = false;
  std::string latest;         // id `latest` points at after recovery, "" = no scan
};

struct StoredScan {
  enum class State { Complete, Failed };
  std::string id;
  State state = State::Complete;
  std::string time;                 // ISO 8601 UTC from the id, "2026-12-14T22:30:15.042Z"
  std::filesystem::path path;       // scan directory, or the .failed.json record
  int files = 0;                    // regular files in the scan, recursively (0 for failed)
  std::uint64_t size_bytes = 0;     // their total size (the record's size for failed)
  std::string error;                // failed only: errc_name of the error
  std::string message;              // failed only: the error message
};

struct CommitResult {
  std::filesystem::path path;            // <scans_dir>/<id>
  std::vector<std::string> removed;      // ids deleted by retention, oldest first
  // Failures after the rename (the scan is complete and visible, but the
  // parent fsync, the latest link or retention failed): one message each,
  // for the daemon to log as warnings.
  std::vector<std::string> warnings;
};

// One frame for write_recording(): views onto caller-owned images.
struct RecordedFrame {
  int index = 0;
  std::int64_t t_us = 0;
  core::DepthView depth_mm;   // may be empty (no depth for this frame)
  core::ColorView color;      // may be empty
};

class ScanStore;

// A scan being written into <id>.partial/. Move-only. Destroying it without
// commit() or fail() removes the partial directory (abort).
class ScanWriter {
 public:
  ScanWriter(ScanWriter&& other) noexcept;
  ScanWriter& operator=(ScanWriter&& other) noexcept;
  ScanWriter(const ScanWriter&) = delete;
  ScanWriter& operator=(const ScanWriter&) = delete;
  ~ScanWriter();

  const std::string& id() const noexcept { return id_; }
  const std::filesystem::path& partial_dir() const noexcept { return partial_; }
  // Where the scan will be once committed: <scans_dir>/<id>.
  std::filesystem::path final_dir() const;

  // Runs `write(partial_dir())` after consulting the fault injector for
  // `step` (named `what`); the caller's writers fsync each file themselves.
  // Returns the writer's error, or Io "<partial>/<what>: <strerror>" for an
  // injected fault.
  core::Result<void> write_step(StoreStep step, std::string_view what,
                                const std::function<core::Result<void>(const std::filesystem::path&)>& write);

  // keep_recording: writes frames as a recording directory under
  // <partial>/recording/ with core::RecordingWriter. `header` gives the
  // intrinsics, scale, registration and capture_frame (its frames are
  // ignored); `background_mm` may be empty. Errors: those of RecordingWriter.
  core::Result<void> write_recording(const core::Recording& header, std::span<const RecordedFrame> frames,
                                     core::DepthView background_mm = {});

  // fsync the partial dir, rename it to <id>/, fsync the parent, point
  // `latest` at it (symlink to a temporary name + rename), then retention.
  // An error before the rename leaves nothing visible (the caller then calls
  // fail()); after the rename the scan is complete and failures are warnings.
  // Errors: Io naming the step and the path. Afterwards the writer is done.
  core::Result<CommitResult> commit();

  // The scan failed: removes the partial dir and writes <id>.failed.json
  // ({"id","time","error": errc_name, "message"}). Older scans are untouched.
  // Returns an Io error if the record could not be written (the partial is
  // removed regardless). Afterwards the writer is done.
  core::Result<void> fail(const core::Error& error);

  // Removes the partial dir without a record (e.g. a cancelled scan).
  void abort() noexcept;

 private:
  friend class ScanStore;
  ScanWriter(ScanStore* store, std::string id, std::filesystem::path partial);
  ScanStore* store_ = nullptr;  // null once done
  std::string id_;
  std::filesystem::path partial_;
};

class ScanStore {
 public:
  // Creates scans_dir if missing, takes an exclusive flock on <scans_dir>/.lock
  // (a second store on the same directory: Busy), removes stale .partial and
  // .removing directories, and repairs `latest` when it is missing, dangling
  // or not a scan (-> newest complete scan, or removed when there is none).
  // Errors: InvalidInput (min_free_mb/keep_last negative), Io, Busy.
  static core::Result<std::unique_ptr<ScanStore>> open(const StoreParams& params);
  ~ScanStore();
  ScanStore(const ScanStore&) = delete;
  ScanStore& operator=(const ScanStore&) = delete;

  const StoreParams& params() const noexcept { return params_; }
  const RecoveryReport& recovery() const noexcept { return recovery_; }

  // A fresh id for `now`, unique among complete, partial and failed entries
  // and among ids handed out before by this store. Errors: Busy when 99
  // suffixes of the same millisecond are taken.
  core::Result<std::string> new_id(std::chrono::system_clock::time_point now = std::chrono::system_clock::now());

  // Free MiB for unprivileged writers on the store's filesystem, or an Io
  // error. check_space(): Io "…: only 12 MiB free on <scans_dir>, below
  // storage.min_free_mb = 200; scan refused, older scans kept".
  core::Result<std::uint64_t> free_mb() const;
  core::Result<void> check_space() const;

  // check_space(), then mkdir <id>.partial/. `id` must be a scan id.
  // Errors: InvalidInput (not an id), Io (no space, mkdir), Busy (id exists).
  core::Result<ScanWriter> begin(const std::string& id);

  // Writes <id>.failed.json for a scan that failed before or without a
  // writer (e.g. begin() refused it for lack of space). ScanWriter::fail()
  // calls this. Errors: InvalidInput (not an id), Io.
  core::Result<void> record_failure(const std::string& id, const core::Error& error);

  // Complete scans and failed records, newest first. Errors: Io.
  core::Result<std::vector<StoredScan>> list() const;

  // "latest" or a scan id -> the complete scan's directory. Refused
  // (InvalidInput) for anything that is not exactly a scan id or "latest":
  // "/", "..", "latest.tmp", "../../etc/passwd". Refused (InvalidInput) when
  // the entry is a symlink (other than `latest`, whose target must itself be
  // a plain scan id) or resolves outside scans_dir. NotFound is Io "no scan <id>".
  core::Result<std::filesystem::path> resolve(std::string_view name) const;

  // A file inside a complete scan, for `get`: `scan` as for resolve(), `file`
  // a relative path of plain names ("model.obj", "recording/depth/000000.png").
  // Refused (InvalidInput): absolute paths, "", ".", "..", any component that
  // is a symlink, anything that is not a regular file. Missing: Io.
  core::Result<std::filesystem::path> resolve_file(std::string_view scan, std::string_view file) const;

  // True when `name` has the scan-id grammar.
  static bool is_scan_id(std::string_view name) noexcept;
  // ISO 8601 UTC of an id ("2026-12-14T22:30:15.042Z"); "" if not an id.
  static std::string id_time(std::string_view id);

 private:
  friend class ScanWriter;
  explicit ScanStore(const StoreParams& params);
  core::Result<void> recover();
  int fault(StoreStep step, std::string_view what) const noexcept;
  std::vector<std::string> complete_ids() const;  // ascending

  StoreParams params_;
  RecoveryReport recovery_;
  int lock_fd_ = -1;
  mutable std::mutex mutex_;      // serialises id hand-out, commit/latest/retention
  std::string last_id_;           // last id handed out (unique even before begin())
};

}  // namespace boothscan::daemon
