#include "core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

namespace boothscan::core {

Result<AtomicFile> AtomicFile::create(const std::filesystem::path& path) {
  AtomicFile file;
  file.path_ = path;
  file.tmp_path_ = path;
  file.tmp_path_ += ".tmp";
  file.file_ = std::fopen(file.tmp_path_.c_str(), "wb");
  if (!file.file_) return fail(Errc::Io, file.tmp_path_.string() + ": cannot create: " + std::strerror(errno));
  return file;
}

AtomicFile::AtomicFile(AtomicFile&& other) noexcept
    : file_(std::exchange(other.file_, nullptr)),
      path_(std::move(other.path_)),
      tmp_path_(std::move(other.tmp_path_)) {}

AtomicFile& AtomicFile::operator=(AtomicFile&& other) noexcept {
  if (this != &other) {
    abandon();
    file_ = std::exchange(other.file_, nullptr);
    path_ = std::move(other.path_);
    tmp_path_ = std::move(other.tmp_path_);
  }
  return *this;
}

AtomicFile::~AtomicFile() { abandon(); }

void AtomicFile::abandon() noexcept {
  if (!file_) return;
  std::fclose(file_);
  file_ = nullptr;
  ::unlink(tmp_path_.c_str());
}

void AtomicFile::write(std::string_view bytes) noexcept {
  if (file_ && !bytes.empty()) std::fwrite(bytes.data(), 1, bytes.size(), file_);
}

Result<void> AtomicFile::commit() {
  if (!file_) return fail(Errc::Internal, path_.string() + ": commit without an open file");
  // ferror() latches any failed fwrite/fprintf; fflush and fsync catch ENOSPC
  // and EIO that buffered writes only report late.
  int err = 0;
  if (std::ferror(file_)) err = errno ? errno : EIO;
  if (!err && std::fflush(file_) != 0) err = errno;
  if (!err && ::fsync(fileno(file_)) != 0) err = errno;
  const int close_rc = std::fclose(file_);
  file_ = nullptr;
  if (!err && close_rc != 0) err = errno;
  if (!err && std::rename(tmp_path_.c_str(), path_.c_str()) != 0) err = errno;
  if (err) {
    ::unlink(tmp_path_.c_str());
    return fail(Errc::Io, path_.string() + ": write failed: " + std::strerror(err));
  }
  // The rename is durable only once the directory is synced.
  const int dir_fd = ::open((path_.has_parent_path() ? path_.parent_path() : std::filesystem::path(".")).c_str(),
                            O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd >= 0) {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
  return {};
}

Result<void> write_file_atomically(const std::filesystem::path& path, std::span<const std::byte> bytes) {
  auto file = AtomicFile::create(path);
  if (!file) return std::unexpected(file.error());
  file->write(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  return file->commit();
}

Result<void> fsync_directory(const std::filesystem::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return fail(Errc::Io, dir.string() + ": cannot open directory: " + std::strerror(errno));
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0) return fail(Errc::Io, dir.string() + ": fsync failed: " + std::strerror(err));
  return {};
}

}  // namespace boothscan::core
