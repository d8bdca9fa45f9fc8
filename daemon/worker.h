// daemon/worker.h — the one thread besides the loop: reconstructs a frozen
// capture and writes it through the scan store, and the storage facade the
// loop uses for list/get/status.
//
// Scan steps (worker thread):
//   reconstructing: core::Reconstructor::run() on the capture (nothing on disk yet,
//                   so a shutdown that abandons this step leaves nothing behind)
//   writing:        store.begin(id) (free-space check, <id>.partial/), model files,
//                   recording/ (storage.keep_recording), scan.json, commit()
//   on error:       the writer's fail(): partial removed, <id>.failed.json written;
//   on cancel:      abort(): partial removed, no record.
// Cancellation is checked between steps (run() itself cannot be interrupted).
//
// Hand-over: submit() (loop) passes the job under a mutex; the worker never
// touches the loop's state. Progress and completion are signalled on
// event_fd() (an eventfd the loop polls); take_result() (loop) collects the
// outcome. The capture's frames and the background must stay unchanged until
// take_result() returned the job's outcome.
//
// Memory: the Reconstructor is built once at construction from
// core.limits (DESIGN.md §4); the view arrays are reserved to
// ring.capture_frames. A scan allocates only what core/ and the store's file
// writers do.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "config/config.h"
#include "core/error.h"
#include "core/frame.h"
#include "core/reconstructor.h"
#include "core/stage.h"
#include "daemon/frame_ring.h"

namespace boothscan::daemon {

class ScanStore;
class FaultInjector;

// Reconstructor parameters from the [core.*] tables.
core::ReconstructParams reconstruct_params(const config::Config& config);

// A stored scan as the loop reports it (list, get, status).
struct ScanEntry {
  std::string id;
  std::string path;  // absolute scan directory
  std::string time;  // ISO 8601 UTC
};

// The scan store, opened first among the daemon's modules.
class Storage {
 public:
  // Opens <storage.scans_dir> (daemon/scan_store.h: lock, crash recovery).
  // `faults` (tests only, daemon/store_fault_hook.h) is kept for the store's
  // lifetime; null in production. Errors: those of ScanStore::open.
  static core::Result<std::unique_ptr<Storage>> open(const config::StorageConfig& storage,
                                                     std::unique_ptr<FaultInjector> faults = nullptr);
  ~Storage();

  ScanStore& store() noexcept { return *store_; }
  // One line for the start-up log: what recovery found.
  std::string recovery_summary() const;
  core::Result<std::string> new_id();
  // Complete scans, oldest first (failed records are left out).
  core::Result<std::vector<ScanEntry>> list_complete() const;
  // "latest" or an id. Errors: InvalidInput (not an id), Io (no such scan).
  core::Result<ScanEntry> get(std::string_view name) const;

 private:
  Storage() = default;
  std::unique_ptr<FaultInjector> faults_;  // outlives store_ (declared first)
  std::unique_ptr<ScanStore> store_;
};

// What every scan needs besides its frames (fixed between reloads).
struct ScanSetup {
  core::Intrinsics depth_intrinsics;
  core::Intrinsics color_intrinsics;
  core::Registration registration;
  std::string depth_backend, depth_device, color_backend, color_device;
};

struct ScanJob {
  const Capture* capture = nullptr;                 // frozen frames (ring-owned)
  core::DepthView background_mm;                    // empty: none
  std::string id;                                   // from Storage::new_id()
  std::chrono::system_clock::time_point trigger_time;
  std::int64_t trigger_us = 0;                      // CLOCK_MONOTONIC of the trigger
  std::string config_digest;
  std::optional<core::ReconstructParams> new_params;  // set after a reload: applied before run()
  bool keep_recording = false;
  std::vector<std::string> capture_warnings;        // camera faults the capture overlapped -> scan.json
};

struct ScanOutcome {
  std::string id;
  bool ok = false;
  bool cancelled = false;
  core::Error error;                 // when !ok
  std::filesystem::path path;        // the complete scan directory (ok)
  core::StageTimings timings;
  double reconstruct_ms = 0, write_ms = 0;
  std::int64_t done_us = 0;          // CLOCK_MONOTONIC when the scan was complete
  int vertices = 0, faces = 0;
  std::vector<std::string> removed;  // retention
  std::vector<std::string> warnings; // after-commit problems (latest link, retention)
};

class Worker {
 public:
  enum class Phase { Idle, Reconstructing, Writing, Done };

  // Builds the Reconstructor (allocates its workspace) and starts the
  // thread. Errors: Io (eventfd).
  static core::Result<std::unique_ptr<Worker>> start(const core::Limits& limits, const core::ReconstructParams& params,
                                                     const ScanSetup& setup, int capture_frames, Storage& storage);
  ~Worker();  // cancels, then joins
  Worker(const Worker&) = delete;
  Worker& operator=(const Worker&) = delete;

  int event_fd() const noexcept { return event_fd_; }
  // Drains event_fd(); call when it is readable.
  void clear_event() noexcept;

  // False (nothing changes) when a job is still running or its outcome not yet taken.
  bool submit(ScanJob job);
  Phase phase() const noexcept { return phase_.load(); }
  const std::string& job_id() const noexcept { return job_.id; }  // loop thread, while busy
  // The finished job's outcome (once), std::nullopt while none.
  std::optional<ScanOutcome> take_result();
  // Asks the running job to stop at its next step boundary.
  void cancel() noexcept { cancel_.store(true); }

 private:
  Worker(const core::Limits& limits, const core::ReconstructParams& params, const ScanSetup& setup,
         int capture_frames, Storage& storage);
  void run_thread();
  ScanOutcome run_job();
  void set_phase(Phase phase) noexcept;

  core::Reconstructor reconstructor_;
  ScanSetup setup_;
  Storage& storage_;
  int event_fd_ = -1;
  std::vector<core::ColorView> colors_;
  std::vector<core::DepthView> depths_;
  std::vector<std::int64_t> t_us_;

  std::mutex mutex_;
  std::condition_variable wake_;
  bool has_job_ = false, quit_ = false;
  ScanJob job_;
  std::optional<ScanOutcome> result_;
  std::atomic<Phase> phase_{Phase::Idle};
  std::atomic<bool> cancel_{false};
  std::thread thread_;
};

const char* phase_name(Worker::Phase phase) noexcept;

}  // namespace boothscan::daemon
