#include "daemon/scan_store.h"

#include <fcntl.h>
#include <stdio.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <fstream>
#include <nlohmann/json.hpp>
#include <system_error>
#include <utility>

#include "core/atomic_file.h"
#include "core/image_io.h"
#include "core/scan_json.h"

namespace boothscan::daemon {
using core::iso8601_utc;
using core::ScanMeta;
using core::scan_json_text;
using core::write_scan_json;
using core::CameraInfo;
using core::CameraStreamInfo;
namespace fs = std::filesystem;
using core::Errc;
using core::fail;
using core::Result;

namespace {

constexpr std::string_view kPartial = ".partial";
constexpr std::string_view kRemoving = ".removing";
constexpr std::string_view kFailed = ".failed.json";
constexpr const char* kLatest = "latest";
constexpr const char* kLatestTmp = ".latest.tmp";

bool is_digit(char c) noexcept { return c >= '0' && c <= '9'; }

bool ends_with(std::string_view s, std::string_view suffix) noexcept {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

// Only lstat: a symlink is never taken for the directory it points at.
bool is_real_dir(const fs::path& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

bool is_real_file(const fs::path& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

bool exists_nofollow(const fs::path& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0;
}

std::string io_message(const fs::path& p, std::string_view what, int err) {
  return p.string() + ": " + std::string(what) + ": " + std::strerror(err);
}

void remove_tree(const fs::path& p) noexcept {
  std::error_code ignored;
  fs::remove_all(p, ignored);
}

// rename that refuses to replace an existing target: a scan directory once
// complete is never overwritten by another writer.
int rename_noreplace(const fs::path& from, const fs::path& to) noexcept {
  if (::renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_NOREPLACE) == 0) return 0;
  if (errno != EINVAL && errno != ENOSYS) return errno;
  // A filesystem without RENAME_NOREPLACE: check, then rename (the store's
  // flock keeps other writers out, so the window is only against strangers).
  if (exists_nofollow(to)) return EEXIST;
  return ::rename(from.c_str(), to.c_str()) == 0 ? 0 : errno;
}

}  // namespace

const char* store_step_name(StoreStep step) noexcept {
  switch (step) {
    case StoreStep::CheckSpace: return "check_space";
    case StoreStep::CreateDir: return "create_dir";
    case StoreStep::WriteFile: return "write_file";
    case StoreStep::SyncDir: return "sync_dir";
    case StoreStep::Rename: return "rename";
    case StoreStep::SyncParent: return "sync_parent";
    case StoreStep::LinkLatest: return "link_latest";
    case StoreStep::Retention: return "retention";
    case StoreStep::WriteFailedRecord: return "write_failed_record";
  }
  return "unknown";
}

// ---------------------------------------------------------------- ids

bool ScanStore::is_scan_id(std::string_view name) noexcept {
  // YYYYMMDD-HHMMSS-mmm[-NN]
  if (name.size() != 19 && name.size() != 22) return false;
  for (std::size_t i = 0; i < name.size(); ++i) {
    const bool dash = i == 8 || i == 15 || i == 19;
    if (dash ? name[i] != '-' : !is_digit(name[i])) return false;
  }
  if (name.size() == 22 && name.substr(20) == "00") return false;
  return true;
}

std::string ScanStore::id_time(std::string_view id) {
  if (!is_scan_id(id)) return {};
  std::string out;
  out.reserve(24);
  out.append(id.substr(0, 4)).append("-").append(id.substr(4, 2)).append("-").append(id.substr(6, 2));
  out.append("T").append(id.substr(9, 2)).append(":").append(id.substr(11, 2)).append(":");
  out.append(id.substr(13, 2)).append(".").append(id.substr(16, 3)).append("Z");
  return out;
}

Result<std::string> ScanStore::new_id(std::chrono::system_clock::time_point now) {
  const core::UtcTime t = core::utc_time(now);
  char base[96];
  std::snprintf(base, sizeof base, "%04d%02d%02d-%02d%02d%02d-%03d", t.tm.tm_year + 1900, t.tm.tm_mon + 1,
                t.tm.tm_mday, t.tm.tm_hour, t.tm.tm_min, t.tm.tm_sec, t.millis);
  std::lock_guard lock(mutex_);
  for (int suffix = 0; suffix <= 99; ++suffix) {
    std::string id = base;
    if (suffix > 0) {
      char tail[8];
      std::snprintf(tail, sizeof tail, "-%02d", suffix);
      id += tail;
    }
    if (id == last_id_) continue;
    const fs::path& dir = params_.scans_dir;
    if (exists_nofollow(dir / id) || exists_nofollow(dir / (id + std::string(kPartial))) ||
        exists_nofollow(dir / (id + std::string(kFailed))) ||
        exists_nofollow(dir / (id + std::string(kRemoving))))
      continue;
    last_id_ = id;
    return id;
  }
  return fail(Errc::Busy, params_.scans_dir.string() + ": 99 scan ids of " + base + " are taken");
}

// ---------------------------------------------------------------- store

ScanStore::ScanStore(const StoreParams& params) : params_(params) {}

ScanStore::~ScanStore() {
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

int ScanStore::fault(StoreStep step, std::string_view what) const noexcept {
  return params_.faults ? params_.faults->before(step, what) : 0;
}

Result<std::unique_ptr<ScanStore>> ScanStore::open(const StoreParams& params) {
  if (params.min_free_mb < 0)
    return fail(Errc::InvalidInput, "storage.min_free_mb must be >= 0 (got " + std::to_string(params.min_free_mb) + ")");
  if (params.keep_last < 0)
    return fail(Errc::InvalidInput, "storage.keep_last must be >= 0 (got " + std::to_string(params.keep_last) + ")");
  if (params.scans_dir.empty()) return fail(Errc::InvalidInput, "storage.scans_dir is empty");
  std::unique_ptr<ScanStore> store(new ScanStore(params));
  // Absolute, so hook arguments and returned paths never start with '-' and
  // do not depend on the working directory.
  std::error_code ec;
  store->params_.scans_dir = fs::absolute(params.scans_dir, ec).lexically_normal();
  if (ec) return fail(Errc::Io, params.scans_dir.string() + ": " + ec.message());
  const fs::path& dir = store->params_.scans_dir;
  fs::create_directories(dir, ec);
  if (ec) return fail(Errc::Io, dir.string() + ": cannot create scans directory: " + ec.message());
  if (!fs::is_directory(dir)) return fail(Errc::Io, dir.string() + ": not a directory");

  const fs::path lock_path = dir / ".lock";
  store->lock_fd_ = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0640);
  if (store->lock_fd_ < 0) return fail(Errc::Io, io_message(lock_path, "cannot open lock file", errno));
  if (::flock(store->lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    if (err == EWOULDBLOCK)
      return fail(Errc::Busy, dir.string() + ": in use by another scan store (" + lock_path.string() + " is locked)");
    return fail(Errc::Io, io_message(lock_path, "cannot lock", err));
  }
  if (auto r = store->recover(); !r) return std::unexpected(r.error());
  return store;
}

std::vector<std::string> ScanStore::complete_ids() const {
  std::vector<std::string> ids;
  std::error_code ec;
  for (fs::directory_iterator it(params_.scans_dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (is_scan_id(name) && is_real_dir(it->path())) ids.push_back(name);
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

namespace {

// Points `latest` at `id` atomically: a symlink under a temporary name
// renamed over the old one, so a reader sees the old or the new target.
Result<void> link_latest(const fs::path& dir, const std::string& id) {
  const fs::path tmp = dir / kLatestTmp;
  ::unlink(tmp.c_str());
  if (::symlink(id.c_str(), tmp.c_str()) != 0) return fail(Errc::Io, io_message(tmp, "cannot create symlink", errno));
  if (::rename(tmp.c_str(), (dir / kLatest).c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    return fail(Errc::Io, io_message(dir / kLatest, "cannot replace symlink", err));
  }
  return core::fsync_directory(dir);
}

// The id `latest` names when that is a complete scan, else "".
std::string latest_target(const fs::path& dir) {
  char buf[64];
  const ssize_t n = ::readlink((dir / kLatest).c_str(), buf, sizeof buf);
  if (n <= 0 || static_cast<std::size_t>(n) >= sizeof buf) return {};
  std::string target(buf, static_cast<std::size_t>(n));
  if (!ScanStore::is_scan_id(target) || !is_real_dir(dir / target)) return {};
  return target;
}

}  // namespace

Result<void> ScanStore::recover() {
  const fs::path& dir = params_.scans_dir;
  std::vector<fs::path> stale;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    std::string_view stem = name;
    if (ends_with(name, kPartial))
      stem.remove_suffix(kPartial.size());
    else if (ends_with(name, kRemoving))
      stem.remove_suffix(kRemoving.size());
    else if (ends_with(name, std::string(kFailed) + ".tmp"))
      stem.remove_suffix(kFailed.size() + 4);
    else if (name == kLatestTmp)
      stem = {};
    else
      continue;
    // Only our own leftovers: a scan-id stem and a real directory (or, for
    // the temporaries, a file or symlink). Anything else is not ours to delete.
    if (name == kLatestTmp || (is_scan_id(stem) && (is_real_dir(it->path()) || is_real_file(it->path()))))
      stale.push_back(it->path());
  }
  if (ec) return fail(Errc::Io, dir.string() + ": cannot list: " + ec.message());
  for (const fs::path& p : stale) {
    if (is_real_dir(p)) ++recovery_.partials_removed;
    remove_tree(p);
  }

  const fs::path latest = dir / kLatest;
  struct stat st {};
  const bool present = ::lstat(latest.c_str(), &st) == 0;
  recovery_.latest = latest_target(dir);
  const auto ids = complete_ids();
  // A crash between a scan's rename and its link leaves `latest` on the scan
  // before: sound but stale. Our own link (a symlink) is moved to the newest.
  const bool behind = present && S_ISLNK(st.st_mode) && !recovery_.latest.empty() && recovery_.latest != ids.back();
  if (behind || (recovery_.latest.empty() && (!present || S_ISLNK(st.st_mode)))) {
    if (!ids.empty()) {
      if (auto r = link_latest(dir, ids.back()); !r) return r;
      recovery_.latest = ids.back();
      recovery_.latest_repaired = true;
    } else if (present) {
      ::unlink(latest.c_str());
      recovery_.latest_repaired = true;
    }
  }
  return {};
}

Result<std::uint64_t> ScanStore::free_mb() const {
  if (const int err = fault(StoreStep::CheckSpace, params_.scans_dir.string()))
    return fail(Errc::Io, io_message(params_.scans_dir, "cannot check free space", err));
  struct statvfs vfs {};
  if (::statvfs(params_.scans_dir.c_str(), &vfs) != 0)
    return fail(Errc::Io, io_message(params_.scans_dir, "cannot check free space", errno));
  return static_cast<std::uint64_t>(vfs.f_bavail) * vfs.f_frsize / (1024 * 1024);
}

Result<void> ScanStore::check_space() const {
  auto free = free_mb();
  if (!free) return std::unexpected(free.error());
  if (*free < static_cast<std::uint64_t>(params_.min_free_mb))
    return fail(Errc::Io, "only " + std::to_string(*free) + " MiB free on " + params_.scans_dir.string() +
                              ", below storage.min_free_mb = " + std::to_string(params_.min_free_mb) +
                              "; scan refused, older scans kept");
  return {};
}

Result<ScanWriter> ScanStore::begin(const std::string& id) {
  if (!is_scan_id(id)) return fail(Errc::InvalidInput, "\"" + id + "\" is not a scan id");
  if (auto r = check_space(); !r) return std::unexpected(r.error());
  const fs::path& dir = params_.scans_dir;
  if (exists_nofollow(dir / id) || exists_nofollow(dir / (id + std::string(kFailed))))
    return fail(Errc::Busy, (dir / id).string() + ": scan exists");
  const fs::path partial = dir / (id + std::string(kPartial));
  if (const int err = fault(StoreStep::CreateDir, id)) return fail(Errc::Io, io_message(partial, "cannot create", err));
  if (::mkdir(partial.c_str(), 0750) != 0) {
    const int err = errno;
    if (err == EEXIST) return fail(Errc::Busy, partial.string() + ": scan is being written");
    return fail(Errc::Io, io_message(partial, "cannot create", err));
  }
  return ScanWriter(this, id, partial);
}

Result<std::vector<StoredScan>> ScanStore::list() const {
  std::vector<StoredScan> out;
  const fs::path& dir = params_.scans_dir;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::path& p = it->path();
    const std::string name = p.filename().string();
    StoredScan info;
    if (is_scan_id(name) && is_real_dir(p)) {
      info.id = name;
      info.state = StoredScan::State::Complete;
      std::error_code walk_ec;
      // Symlinks are neither followed nor counted: a scan holds regular files.
      for (fs::recursive_directory_iterator w(p, walk_ec), wend; !walk_ec && w != wend; w.increment(walk_ec)) {
        std::error_code st_ec;
        if (w->is_symlink(st_ec) || !w->is_regular_file(st_ec)) continue;
        ++info.files;
        info.size_bytes += w->file_size(st_ec);
      }
    } else if (ends_with(name, kFailed) && is_scan_id(std::string_view(name).substr(0, name.size() - kFailed.size())) &&
               is_real_file(p)) {
      info.id = name.substr(0, name.size() - kFailed.size());
      info.state = StoredScan::State::Failed;
      std::error_code st_ec;
      info.size_bytes = fs::file_size(p, st_ec);
      try {
        std::ifstream in(p);
        const auto j = nlohmann::json::parse(in);
        info.error = j.value("error", "");
        info.message = j.value("message", "");
      } catch (const std::exception&) {
        info.error = core::errc_name(Errc::Internal);
        info.message = p.string() + ": unreadable failed-scan record";
      }
    } else {
      continue;
    }
    info.time = id_time(info.id);
    info.path = p;
    out.push_back(std::move(info));
  }
  if (ec) return fail(Errc::Io, dir.string() + ": cannot list: " + ec.message());
  std::sort(out.begin(), out.end(), [](const StoredScan& a, const StoredScan& b) {
    if (a.id != b.id) return a.id > b.id;
    return a.state < b.state;
  });
  return out;
}

Result<fs::path> ScanStore::resolve(std::string_view name) const {
  const fs::path& dir = params_.scans_dir;
  std::string id;
  if (name == kLatest) {
    char buf[64];
    const ssize_t n = ::readlink((dir / kLatest).c_str(), buf, sizeof buf);
    if (n < 0) {
      if (errno == ENOENT) return fail(Errc::Io, dir.string() + ": no scan yet (no latest)");
      if (errno == EINVAL) return fail(Errc::InvalidInput, (dir / kLatest).string() + ": not a symlink: refused");
      return fail(Errc::Io, io_message(dir / kLatest, "cannot read", errno));
    }
    id.assign(buf, static_cast<std::size_t>(std::min<ssize_t>(n, sizeof buf)));
    if (static_cast<std::size_t>(n) >= sizeof buf || !is_scan_id(id))
      return fail(Errc::InvalidInput, (dir / kLatest).string() + ": points outside the store: refused");
  } else {
    if (!is_scan_id(name))
      return fail(Errc::InvalidInput, "\"" + std::string(name.substr(0, 64)) +
                                          "\" is not a scan id (expected YYYYMMDD-HHMMSS-mmm or \"latest\")");
    id = name;
  }
  const fs::path p = dir / id;
  struct stat st {};
  if (::lstat(p.c_str(), &st) != 0) return fail(Errc::Io, "no scan " + id + " in " + dir.string());
  if (S_ISLNK(st.st_mode)) return fail(Errc::InvalidInput, p.string() + ": a symlink, not a scan: refused");
  if (!S_ISDIR(st.st_mode)) return fail(Errc::InvalidInput, p.string() + ": not a scan directory: refused");
  // Defence in depth: the real path must sit directly in the real scans_dir.
  std::error_code ec;
  const fs::path real = fs::canonical(p, ec);
  const fs::path real_dir = fs::canonical(dir, ec);
  if (ec || real.parent_path() != real_dir) return fail(Errc::InvalidInput, p.string() + ": outside the store: refused");
  return p;
}

Result<fs::path> ScanStore::resolve_file(std::string_view scan, std::string_view file) const {
  auto scan_dir = resolve(scan);
  if (!scan_dir) return scan_dir;
  const fs::path rel(file);
  if (file.empty() || rel.is_absolute())
    return fail(Errc::InvalidInput, "\"" + std::string(file.substr(0, 128)) + "\": not a relative file name: refused");
  fs::path p = *scan_dir;
  for (const fs::path& part : rel) {
    const std::string s = part.string();
    if (s.empty() || s == "." || s == "..")
      return fail(Errc::InvalidInput, "\"" + std::string(file.substr(0, 128)) + "\": \"" + s + "\" in a file name: refused");
    p /= part;
    struct stat st {};
    if (::lstat(p.c_str(), &st) != 0) return fail(Errc::Io, p.string() + ": no such file in the scan");
    if (S_ISLNK(st.st_mode)) return fail(Errc::InvalidInput, p.string() + ": a symlink: refused");
  }
  if (!is_real_file(p)) return fail(Errc::InvalidInput, p.string() + ": not a regular file: refused");
  return p;
}

// ---------------------------------------------------------------- writer

ScanWriter::ScanWriter(ScanStore* store, std::string id, fs::path partial)
    : store_(store), id_(std::move(id)), partial_(std::move(partial)) {}

ScanWriter::ScanWriter(ScanWriter&& other) noexcept
    : store_(std::exchange(other.store_, nullptr)), id_(std::move(other.id_)), partial_(std::move(other.partial_)) {}

ScanWriter& ScanWriter::operator=(ScanWriter&& other) noexcept {
  if (this != &other) {
    abort();
    store_ = std::exchange(other.store_, nullptr);
    id_ = std::move(other.id_);
    partial_ = std::move(other.partial_);
  }
  return *this;
}

ScanWriter::~ScanWriter() { abort(); }

fs::path ScanWriter::final_dir() const { return partial_.parent_path() / id_; }

void ScanWriter::abort() noexcept {
  if (!store_) return;
  store_ = nullptr;
  remove_tree(partial_);
}

Result<void> ScanWriter::write_step(StoreStep step, std::string_view what,
                                    const std::function<Result<void>(const fs::path&)>& write) {
  if (!store_) return core::fail(Errc::Internal, id_ + ": write after commit/fail");
  if (const int err = store_->fault(step, what)) return core::fail(Errc::Io, io_message(partial_ / what, "write failed", err));
  return write(partial_);
}

Result<void> ScanWriter::write_recording(const core::Recording& header, std::span<const RecordedFrame> frames,
                                         core::DepthView background_mm) {
  return write_step(StoreStep::WriteFile, "recording", [&](const fs::path& dir) -> Result<void> {
    core::Recording h = header;
    h.frames.clear();
    h.background.clear();
    auto writer = core::RecordingWriter::create(dir / "recording", h);
    if (!writer) return std::unexpected(writer.error());
    for (const RecordedFrame& f : frames)
      if (auto r = writer->add_frame(f.index, f.t_us, f.depth_mm, f.color); !r) return r;
    if (!background_mm.empty())
      if (auto r = writer->set_background(background_mm); !r) return r;
    if (auto r = writer->finish(); !r) return r;
    // The writer fsyncs files; the new directories need their entries durable too.
    for (const char* sub : {"depth", "color", ""})
      if (auto r = core::fsync_directory(dir / "recording" / sub); !r) return r;
    return {};
  });
}

Result<CommitResult> ScanWriter::commit() {
  if (!store_) return core::fail(Errc::Internal, id_ + ": commit after commit/fail");
  ScanStore& store = *store_;
  const fs::path& dir = store.params_.scans_dir;
  const fs::path final_path = dir / id_;
  if (const int err = store.fault(StoreStep::SyncDir, id_)) return core::fail(Errc::Io, io_message(partial_, "fsync failed", err));
  if (auto r = core::fsync_directory(partial_); !r) return std::unexpected(r.error());

  std::lock_guard lock(store.mutex_);
  if (const int err = store.fault(StoreStep::Rename, id_))
    return core::fail(Errc::Io, io_message(partial_, "cannot rename to " + final_path.filename().string(), err));
  if (const int err = rename_noreplace(partial_, final_path))
    return core::fail(Errc::Io, io_message(partial_, "cannot rename to " + final_path.filename().string(), err));
  store_ = nullptr;  // complete: nothing to abort any more

  CommitResult result;
  result.path = final_path;
  auto warn = [&](StoreStep step, const std::string& message) {
    result.warnings.push_back(std::string(store_step_name(step)) + ": " + message);
  };
  if (const int err = store.fault(StoreStep::SyncParent, id_))
    warn(StoreStep::SyncParent, io_message(dir, "fsync failed", err));
  else if (auto r = core::fsync_directory(dir); !r)
    warn(StoreStep::SyncParent, r.error().message);

  if (const int err = store.fault(StoreStep::LinkLatest, id_))
    warn(StoreStep::LinkLatest, io_message(dir / kLatest, "cannot replace symlink", err));
  else if (auto r = link_latest(dir, id_); !r)
    warn(StoreStep::LinkLatest, r.error().message);

  const auto keep = static_cast<std::size_t>(store.params_.keep_last);
  if (keep > 0) {
    // Oldest first; the scan just written counts towards keep_last and is
    // never removed, even when an older clock gave it a smaller id.
    std::vector<std::string> ids = store.complete_ids();
    std::erase(ids, id_);
    const std::size_t excess = ids.size() + 1 > keep ? ids.size() + 1 - keep : 0;
    for (std::size_t i = 0; i < excess && i < ids.size(); ++i) {
      const fs::path victim = dir / ids[i];
      const fs::path removing = dir / (ids[i] + std::string(kRemoving));
      if (const int err = store.fault(StoreStep::Retention, ids[i])) {
        warn(StoreStep::Retention, io_message(victim, "cannot remove", err));
        break;
      }
      // Renamed first so a crash half-way through never leaves a partial
      // scan under a complete scan's name; open() finishes the removal.
      if (::rename(victim.c_str(), removing.c_str()) != 0) {
        warn(StoreStep::Retention, io_message(victim, "cannot remove", errno));
        break;
      }
      remove_tree(removing);
      result.removed.push_back(ids[i]);
    }
    // Failed records are kept to the same count.
    std::vector<fs::path> records;
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
      const std::string name = it->path().filename().string();
      if (ends_with(name, kFailed) && ScanStore::is_scan_id(std::string_view(name).substr(0, name.size() - kFailed.size())) &&
          is_real_file(it->path()))
        records.push_back(it->path());
    }
    std::sort(records.begin(), records.end());
    for (std::size_t i = 0; i + keep < records.size(); ++i) ::unlink(records[i].c_str());
  }
  return result;
}

Result<void> ScanWriter::fail(const core::Error& error) {
  if (!store_) return core::fail(Errc::Internal, id_ + ": fail after commit/fail");
  ScanStore& store = *store_;
  abort();
  return store.record_failure(id_, error);
}

Result<void> ScanStore::record_failure(const std::string& id, const core::Error& error) {
  if (!is_scan_id(id)) return fail(Errc::InvalidInput, "\"" + id + "\" is not a scan id");
  const fs::path record = params_.scans_dir / (id + std::string(kFailed));
  if (const int err = fault(StoreStep::WriteFailedRecord, id)) return fail(Errc::Io, io_message(record, "write failed", err));
  nlohmann::ordered_json j;
  j["id"] = id;
  j["time"] = iso8601_utc(std::chrono::system_clock::now());
  j["error"] = core::errc_name(error.code);
  j["message"] = error.message;
  const std::string text = j.dump(2) + "\n";
  return core::write_file_atomically(record, std::as_bytes(std::span(text.data(), text.size())));
}

}  // namespace boothscan::daemon
