#include "tools/ustar.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <memory>
#include <vector>

namespace boothscan::tools {

namespace {

using core::Errc;
using core::fail;

constexpr std::size_t kBlock = 512;
constexpr int kMaxDepth = 32;
constexpr int kMaxEntries = 100000;
constexpr std::uint64_t kMaxFileBytes = 077777777777ull;  // 11 octal digits

std::string errno_text() { return std::strerror(errno); }

class Fd {
 public:
  explicit Fd(int fd = -1) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};

// Names in one directory, sorted: the archive's bytes depend only on the tree.
core::Result<std::vector<std::string>> sorted_names(int dir_fd, const std::string& where) {
  const int copy = ::dup(dir_fd);
  if (copy < 0) return fail(Errc::Io, where + ": dup: " + errno_text());
  std::unique_ptr<DIR, int (*)(DIR*)> dir(::fdopendir(copy), ::closedir);
  if (!dir) {
    ::close(copy);
    return fail(Errc::Io, where + ": cannot list: " + errno_text());
  }
  ::rewinddir(dir.get());
  std::vector<std::string> names;
  errno = 0;
  while (const dirent* entry = ::readdir(dir.get())) {
    if (!std::strcmp(entry->d_name, ".") || !std::strcmp(entry->d_name, "..")) continue;
    names.emplace_back(entry->d_name);
  }
  if (errno != 0) return fail(Errc::Io, where + ": cannot list: " + errno_text());
  std::sort(names.begin(), names.end());
  return names;
}

void put_octal(char* field, std::size_t width, std::uint64_t value) {
  // width - 1 digits, then NUL.
  for (std::size_t i = width - 1; i-- > 0;) {
    field[i] = static_cast<char>('0' + (value & 7));
    value >>= 3;
  }
  field[width - 1] = '\0';
}

// Splits "a/b/c" into ustar's prefix (<= 155) and name (<= 100) at a '/'.
bool put_name(char* header, const std::string& path) {
  if (path.size() <= 100) {
    std::memcpy(header, path.data(), path.size());
    return true;
  }
  for (std::size_t slash = path.find('/'); slash != std::string::npos; slash = path.find('/', slash + 1)) {
    if (slash > 155) break;
    if (path.size() - slash - 1 <= 100 && path.size() - slash - 1 > 0) {
      std::memcpy(header + 345, path.data(), slash);
      std::memcpy(header, path.data() + slash + 1, path.size() - slash - 1);
      return true;
    }
  }
  return false;
}

class Writer {
 public:
  explicit Writer(int fd) : fd_(fd) {}

  core::Result<void> write(const char* data, std::size_t size) {
    while (size > 0) {
      const ssize_t n = ::write(fd_, data, size);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return fail(Errc::Io, "writing the archive: " + errno_text());
      data += n;
      size -= static_cast<std::size_t>(n);
    }
    return {};
  }

  core::Result<void> header(const std::string& name, const struct stat& st, bool is_dir) {
    std::array<char, kBlock> h{};
    if (!put_name(h.data(), name)) return fail(Errc::LimitExceeded, name + ": name too long for a ustar archive");
    put_octal(h.data() + 100, 8, st.st_mode & 07777);
    put_octal(h.data() + 108, 8, st.st_uid & 07777777);
    put_octal(h.data() + 116, 8, st.st_gid & 07777777);
    put_octal(h.data() + 124, 12, is_dir ? 0 : static_cast<std::uint64_t>(st.st_size));
    put_octal(h.data() + 136, 12, static_cast<std::uint64_t>(std::max<time_t>(0, st.st_mtime)));
    h[156] = is_dir ? '5' : '0';
    std::memcpy(h.data() + 257, "ustar", 6);  // magic with its NUL
    std::memcpy(h.data() + 263, "00", 2);
    // The checksum is taken with its own field read as spaces.
    std::memset(h.data() + 148, ' ', 8);
    unsigned sum = 0;
    for (char c : h) sum += static_cast<unsigned char>(c);
    put_octal(h.data() + 148, 7, sum);  // six digits, NUL, then the space already there
    return write(h.data(), h.size());
  }

 private:
  int fd_;
};

struct Walk {
  bool emit = false;  // false: check only; true: write
  Writer* writer = nullptr;
  TarStats stats;
  int entries = 0;
};

core::Result<void> walk(int dir_fd, const std::string& rel, const std::string& shown, int depth, Walk& w) {
  if (depth > kMaxDepth) return fail(Errc::LimitExceeded, shown + ": more than 32 directory levels");
  auto names = sorted_names(dir_fd, shown);
  if (!names) return std::unexpected(names.error());
  for (const auto& name : *names) {
    const std::string entry_rel = rel + "/" + name;
    const std::string entry_shown = shown + "/" + name;
    if (++w.entries > kMaxEntries) return fail(Errc::LimitExceeded, shown + ": more than 100000 entries");
    struct stat st{};
    if (::fstatat(dir_fd, name.c_str(), &st, AT_SYMLINK_NOFOLLOW) != 0)
      return fail(Errc::Io, entry_shown + ": " + errno_text());
    if (S_ISLNK(st.st_mode)) return fail(Errc::InvalidInput, entry_shown + ": a symlink; refusing to archive it");
    if (!S_ISDIR(st.st_mode) && !S_ISREG(st.st_mode))
      return fail(Errc::InvalidInput, entry_shown + ": not a regular file or directory; refusing to archive it");
    if (S_ISREG(st.st_mode) && static_cast<std::uint64_t>(st.st_size) > kMaxFileBytes)
      return fail(Errc::LimitExceeded, entry_shown + ": 8 GiB or more, too large for a ustar archive");
    if (!w.emit) {
      char scratch[kBlock] = {};
      if (!put_name(scratch, entry_rel + (S_ISDIR(st.st_mode) ? "/" : "")))
        return fail(Errc::LimitExceeded, entry_shown + ": name too long for a ustar archive");
    }
    const int flags = O_RDONLY | O_NOFOLLOW | O_CLOEXEC | (S_ISDIR(st.st_mode) ? O_DIRECTORY : 0);
    Fd fd(::openat(dir_fd, name.c_str(), flags));
    if (fd.get() < 0) return fail(Errc::Io, entry_shown + ": cannot open: " + errno_text());
    // What was opened is what counts (the tree may have changed since fstatat).
    if (::fstat(fd.get(), &st) != 0) return fail(Errc::Io, entry_shown + ": " + errno_text());
    if (S_ISDIR(st.st_mode)) {
      if (w.emit) {
        if (auto r = w.writer->header(entry_rel + "/", st, true); !r) return r;
        ++w.stats.directories;
      }
      if (auto r = walk(fd.get(), entry_rel, entry_shown, depth + 1, w); !r) return r;
      continue;
    }
    if (!S_ISREG(st.st_mode)) return fail(Errc::InvalidInput, entry_shown + ": changed into something other than a file");
    if (!w.emit) continue;
    if (auto r = w.writer->header(entry_rel, st, false); !r) return r;
    const auto size = static_cast<std::uint64_t>(st.st_size);
    std::uint64_t done = 0;
    static char buffer[1 << 16];
    while (done < size) {
      const std::size_t want = static_cast<std::size_t>(std::min<std::uint64_t>(sizeof(buffer), size - done));
      const ssize_t n = ::read(fd.get(), buffer, want);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) return fail(Errc::Io, entry_shown + ": read: " + errno_text());
      if (n == 0) return fail(Errc::Io, entry_shown + ": shrank while being archived");
      if (auto r = w.writer->write(buffer, static_cast<std::size_t>(n)); !r) return r;
      done += static_cast<std::uint64_t>(n);
    }
    static const char zeros[kBlock] = {};
    if (const std::size_t tail = static_cast<std::size_t>(size % kBlock); tail != 0)
      if (auto r = w.writer->write(zeros, kBlock - tail); !r) return r;
    ++w.stats.files;
    w.stats.bytes += size;
  }
  return {};
}

}  // namespace

core::Result<TarStats> write_directory_tar(const std::filesystem::path& dir, const std::string& root_name,
                                           int out_fd) {
  if (root_name.empty() || root_name.find('/') != std::string::npos || root_name == "." || root_name == "..")
    return fail(Errc::InvalidInput, "archive root name '" + root_name + "' is not a single path component");
  Fd root(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC));
  if (root.get() < 0) {
    if (errno == ELOOP || errno == ENOTDIR)
      return fail(Errc::InvalidInput, dir.string() + ": not a directory (or a symlink); refusing to archive it");
    return fail(Errc::Io, dir.string() + ": cannot open: " + errno_text());
  }
  struct stat st{};
  if (::fstat(root.get(), &st) != 0) return fail(Errc::Io, dir.string() + ": " + errno_text());

  Walk check;
  if (auto r = walk(root.get(), root_name, dir.string(), 0, check); !r) return std::unexpected(r.error());

  Writer writer(out_fd);
  Walk emit;
  emit.emit = true;
  emit.writer = &writer;
  if (auto r = writer.header(root_name + "/", st, true); !r) return std::unexpected(r.error());
  ++emit.stats.directories;
  if (auto r = walk(root.get(), root_name, dir.string(), 0, emit); !r) return std::unexpected(r.error());
  static const char end[2 * kBlock] = {};
  if (auto r = writer.write(end, sizeof(end)); !r) return std::unexpected(r.error());
  return emit.stats;
}

}  // namespace boothscan::tools
