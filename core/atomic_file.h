// core/atomic_file.h — a file that appears whole or not at all.
//
// AtomicFile writes to "<path>.tmp"; commit() flushes, fsyncs and renames it
// over <path>. Destroying an uncommitted AtomicFile removes the temporary, so
// a failure part-way never leaves a half-written file under the real name.
// Not thread-safe; one writer per path.
#pragma once

#include <cstdio>
#include <cstddef>
#include <filesystem>
#include <span>
#include <string_view>

#include "core/error.h"

namespace boothscan::core {

class AtomicFile {
 public:
  // Opens "<path>.tmp" for writing (truncating). Errors: Io naming the path.
  static Result<AtomicFile> create(const std::filesystem::path& path);

  AtomicFile(AtomicFile&& other) noexcept;
  AtomicFile& operator=(AtomicFile&& other) noexcept;
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  ~AtomicFile();

  std::FILE* stream() const noexcept { return file_; }
  // Appends bytes; errors are latched and reported by commit().
  void write(std::string_view bytes) noexcept;
  // Flush, fsync, close, rename over the target, then fsync the directory
  // (best effort: a file system that cannot sync directories still has the
  // complete file). Errors: Io (ENOSPC, EIO ...), naming the path and the
  // system's reason; the temporary is removed.
  Result<void> commit();

 private:
  AtomicFile() = default;
  void abandon() noexcept;
  std::FILE* file_ = nullptr;
  std::filesystem::path path_;
  std::filesystem::path tmp_path_;
};

// Writes `bytes` to `path` through an AtomicFile. Errors: Io naming the path.
Result<void> write_file_atomically(const std::filesystem::path& path, std::span<const std::byte> bytes);

// fsync()s a directory so a rename inside it is durable. Errors: Io.
Result<void> fsync_directory(const std::filesystem::path& dir);

}  // namespace boothscan::core
