// tools/ustar.h — a directory tree as a POSIX ustar archive (IEEE 1003.1-1988
// header layout), written to a file descriptor. For `boothscan get --tar`.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "core/error.h"

namespace boothscan::tools {

struct TarStats {
  int files = 0;
  int directories = 0;
  std::uint64_t bytes = 0;  // file contents, before padding
};

// Writes `dir` and everything under it as "<root_name>/...", entries sorted by
// name within each directory, then the two zero blocks that end an archive.
// Only directories and regular files are archived; the whole tree is checked
// before the first byte is written, so a symlink or any other kind of file
// anywhere (or `dir` itself being a symlink) fails with nothing written:
// InvalidInput naming the entry. Files are opened without following links
// (O_NOFOLLOW, relative to their directory's fd), so nothing outside `dir`
// is read even if the tree changes meanwhile. Other errors: LimitExceeded (a
// name longer than ustar holds, a file of 8 GiB or more, more than 100000
// entries or 32 levels), Io (reading, or writing to `out_fd`; the archive is
// then incomplete).
core::Result<TarStats> write_directory_tar(const std::filesystem::path& dir, const std::string& root_name,
                                           int out_fd);

}  // namespace boothscan::tools
