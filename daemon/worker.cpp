#include "daemon/worker.h"

#include <sys/eventfd.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/scan_json.h"
#include "daemon/scan_store.h"
#include "hal/clock.h"

namespace boothscan::daemon {
namespace {

double ms_between(std::int64_t from_us, std::int64_t to_us) { return static_cast<double>(to_us - from_us) / 1000.0; }

}  // namespace

core::ReconstructParams reconstruct_params(const config::Config& config) {
  core::ReconstructParams p;
  const auto& c = config.core;
  p.filter.near_mm = c.filter.near_mm;
  p.filter.far_mm = c.filter.far_mm;
  p.segment.far_mm = c.segment.far_mm;
  p.segment.bg_tol_min_mm = c.segment.background_tolerance_mm;
  p.sample.min_block_px = c.sample.min_block_px;
  p.sample.max_block_px = c.sample.max_block_px;
  p.sample.depth_tol_mm = c.sample.depth_tolerance_mm;
  p.silhouette.step_px = c.silhouette.resample_px;
  p.smooth.iterations = c.smooth.taubin_iterations;
  p.smooth.lambda = c.smooth.taubin_lambda;
  p.smooth.mu = c.smooth.taubin_mu;
  p.track.rule = c.track.source_rule;
  return p;
}

// ------------------------------------------------------------------ Storage

core::Result<std::unique_ptr<Storage>> Storage::open(const config::StorageConfig& storage,
                                                     std::unique_ptr<FaultInjector> faults) {
  StoreParams params;
  params.scans_dir = storage.scans_dir;
  params.min_free_mb = storage.min_free_mb;
  params.keep_last = storage.keep_last;
  params.faults = faults.get();
  auto store = ScanStore::open(params);
  if (!store) return std::unexpected(store.error());
  std::unique_ptr<Storage> s(new Storage());
  s->faults_ = std::move(faults);
  s->store_ = std::move(*store);
  return s;
}

Storage::~Storage() = default;

std::string Storage::recovery_summary() const {
  const auto& r = store_->recovery();
  std::string text = store_->params().scans_dir.string() + ": ";
  text += std::to_string(r.partials_removed) + " unfinished scan(s) removed";
  if (r.latest_repaired) text += ", latest link repaired";
  text += r.latest.empty() ? ", no scan yet" : ", latest " + r.latest;
  return text;
}

core::Result<std::string> Storage::new_id() { return store_->new_id(); }

core::Result<std::vector<ScanEntry>> Storage::list_complete() const {
  auto all = store_->list();
  if (!all) return std::unexpected(all.error());
  std::vector<ScanEntry> out;
  out.reserve(all->size());
  // list() is newest first; the control protocol lists oldest first.
  for (auto it = all->rbegin(); it != all->rend(); ++it)
    if (it->state == StoredScan::State::Complete) out.push_back({it->id, it->path.string(), it->time});
  return out;
}

core::Result<ScanEntry> Storage::get(std::string_view name) const {
  auto path = store_->resolve(name);
  if (!path) return std::unexpected(path.error());
  std::string id = path->filename().string();
  return ScanEntry{id, path->string(), ScanStore::id_time(id)};
}

// ------------------------------------------------------------------ Worker

const char* phase_name(Worker::Phase phase) noexcept {
  switch (phase) {
    case Worker::Phase::Idle: return "idle";
    case Worker::Phase::Reconstructing: return "reconstructing";
    case Worker::Phase::Writing: return "writing";
    case Worker::Phase::Done: return "done";
  }
  return "unknown";
}

Worker::Worker(const core::Limits& limits, const core::ReconstructParams& params, const ScanSetup& setup,
               int capture_frames, Storage& storage)
    : reconstructor_(limits, params), setup_(setup), storage_(storage) {
  colors_.reserve(static_cast<std::size_t>(capture_frames));
  depths_.reserve(static_cast<std::size_t>(capture_frames));
  t_us_.reserve(static_cast<std::size_t>(capture_frames));
}

core::Result<std::unique_ptr<Worker>> Worker::start(const core::Limits& limits, const core::ReconstructParams& params,
                                                    const ScanSetup& setup, int capture_frames, Storage& storage) {
  std::unique_ptr<Worker> w(new Worker(limits, params, setup, capture_frames, storage));
  w->event_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (w->event_fd_ < 0) return core::fail(core::Errc::Io, std::string("worker: eventfd: ") + std::strerror(errno));
  w->thread_ = std::thread([p = w.get()] { p->run_thread(); });
  return w;
}

Worker::~Worker() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
    cancel_.store(true);
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (event_fd_ >= 0) ::close(event_fd_);
}

void Worker::clear_event() noexcept {
  std::uint64_t n = 0;
  while (::read(event_fd_, &n, sizeof n) == sizeof n) {
  }
}

void Worker::set_phase(Phase phase) noexcept {
  phase_.store(phase);
  const std::uint64_t one = 1;
  // A full counter (never in practice) only means the loop already has a wake-up pending.
  (void)!::write(event_fd_, &one, sizeof one);
}

bool Worker::submit(ScanJob job) {
  std::lock_guard lock(mutex_);
  if (has_job_ || result_) return false;
  job_ = std::move(job);
  has_job_ = true;
  cancel_.store(false);
  phase_.store(Phase::Reconstructing);
  wake_.notify_one();
  return true;
}

std::optional<ScanOutcome> Worker::take_result() {
  std::lock_guard lock(mutex_);
  if (!result_) return std::nullopt;
  std::optional<ScanOutcome> out = std::move(result_);
  result_.reset();
  phase_.store(Phase::Idle);
  return out;
}

void Worker::run_thread() {
  for (;;) {
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return has_job_ || quit_; });
      if (quit_ && !has_job_) return;
    }
    ScanOutcome outcome = run_job();
    {
      std::lock_guard lock(mutex_);
      result_ = std::move(outcome);
      has_job_ = false;
    }
    set_phase(Phase::Done);
    std::lock_guard lock(mutex_);
    if (quit_) return;
  }
}

ScanOutcome Worker::run_job() {
  ScanOutcome out;
  out.id = job_.id;
  set_phase(Phase::Reconstructing);
  const Capture& capture = *job_.capture;

  if (job_.new_params) reconstructor_.set_params(*job_.new_params);

  // Views onto the ring's frozen frames; the arrays were reserved to
  // ring.capture_frames, so filling them does not allocate.
  colors_.clear();
  depths_.clear();
  t_us_.clear();
  for (int i = 0; i < capture.size(); ++i) {
    colors_.push_back(capture.color(i).bgr.view());
    depths_.push_back(capture.depth(i).depth_mm.view());
    t_us_.push_back(capture.color(i).t_us);
  }
  core::CaptureView view;
  view.depth_intrinsics = setup_.depth_intrinsics;
  view.color_intrinsics = setup_.color_intrinsics;
  view.registration = setup_.registration;
  view.depth_mm = depths_[static_cast<std::size_t>(capture.capture_index())];
  view.background_mm = job_.background_mm;
  view.colors = colors_;
  view.depths = depths_;
  view.t_us = t_us_;
  view.capture_index = capture.capture_index();

  const std::int64_t t0 = hal::monotonic_now_us();
  auto model = reconstructor_.run(view);
  const std::int64_t t1 = hal::monotonic_now_us();
  out.reconstruct_ms = ms_between(t0, t1);

  if (cancel_.load()) {
    out.cancelled = true;
    out.error = {core::Errc::Cancelled, "scan " + job_.id + ": cancelled (the daemon is stopping)"};
    return out;
  }
  set_phase(Phase::Writing);
  auto writer = storage_.store().begin(job_.id);
  if (!writer) {
    // Refused before anything was written (no space, mkdir failed): the
    // scan still gets its failed record, as every other failed scan does.
    out.error = writer.error();
    if (auto recorded = storage_.store().record_failure(job_.id, out.error); !recorded)
      out.warnings.push_back(recorded.error().message);
    return out;
  }
  auto failed = [&](core::Error error) {
    out.error = std::move(error);
    auto recorded = writer->fail(out.error);
    if (!recorded) out.warnings.push_back(recorded.error().message);
    return out;
  };
  if (!model) return failed(model.error());
  out.timings = model->stats->timings;
  out.vertices = model->stats->vertices;
  out.faces = model->stats->faces;

  const std::int64_t tw = hal::monotonic_now_us();
  auto wrote = writer->write_step(StoreStep::WriteFile, "model", [&](const std::filesystem::path& dir) {
    auto w = reconstructor_.write(dir);
    if (!w) return core::Result<void>(std::unexpected(w.error()));
    return core::Result<void>();
  });
  if (!wrote) return failed(wrote.error());
  out.timings[core::Stage::Write] = ms_between(tw, hal::monotonic_now_us());

  if (job_.keep_recording) {
    core::Recording header;
    header.depth_intrinsics = setup_.depth_intrinsics;
    header.color_intrinsics = setup_.color_intrinsics;
    header.registration = setup_.registration;
    header.capture_frame = capture.capture_index();
    std::vector<RecordedFrame> frames;
    frames.reserve(static_cast<std::size_t>(capture.size()));
    for (int i = 0; i < capture.size(); ++i)
      frames.push_back({i, capture.depth(i).t_us - capture.depth(0).t_us, depths_[static_cast<std::size_t>(i)],
                        colors_[static_cast<std::size_t>(i)]});
    auto rec = writer->write_recording(header, frames, job_.background_mm);
    if (!rec) return failed(rec.error());
  }

  core::ScanMeta meta;
  meta.id = job_.id;
  meta.time = job_.trigger_time;
  meta.config_digest = job_.config_digest;
  meta.camera.depth = {setup_.depth_backend, setup_.depth_device, setup_.depth_intrinsics.width,
                       setup_.depth_intrinsics.height};
  meta.camera.color = {setup_.color_backend, setup_.color_device, setup_.color_intrinsics.width,
                       setup_.color_intrinsics.height};
  meta.stats = *model->stats;
  meta.stats.timings = out.timings;
  meta.occlusion_frame = -1;
  meta.capture_warnings = job_.capture_warnings;
  auto json = writer->write_step(StoreStep::WriteFile, "scan.json",
                                 [&](const std::filesystem::path& dir) { return core::write_scan_json(dir, meta); });
  if (!json) return failed(json.error());

  if (cancel_.load()) {
    writer->abort();
    out.cancelled = true;
    out.error = {core::Errc::Cancelled, "scan " + job_.id + ": cancelled (the daemon is stopping)"};
    return out;
  }
  auto committed = writer->commit();
  if (!committed) return failed(committed.error());
  out.ok = true;
  out.path = committed->path;
  out.removed = std::move(committed->removed);
  for (auto& w : committed->warnings) out.warnings.push_back(std::move(w));
  out.done_us = hal::monotonic_now_us();
  out.write_ms = ms_between(t1, out.done_us);
  return out;
}

}  // namespace boothscan::daemon
