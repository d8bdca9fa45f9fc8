// tests/vm_guest/guest_devices.h — what the guest tests share: sysfs
// and configfs files, V4L2 node lookup and controls, a bounded poll loop.
//
// These tests run only inside the QEMU guest that tests/vm/run.sh boots
// (Debian's kernel with vivid, vimc and gpio-sim loaded); on any other
// machine they fail, naming the missing device.
#pragma once

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <tuple>

#include "hal/clock.h"

namespace boothscan::vm_guest {

// The first line of a sysfs/configfs file without its newline, or nullopt.
inline std::optional<std::string> read_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  std::string line;
  std::getline(in, line);
  return line;
}

// Writes `text` in one write() (sysfs attributes take one write each).
// Returns "" on success, else "path: strerror".
inline std::string write_text(const std::string& path, const std::string& text) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) return path + ": " + std::strerror(errno);
  const ssize_t n = ::write(fd, text.data(), text.size());
  const int err = errno;
  ::close(fd);
  if (n != static_cast<ssize_t>(text.size())) return path + ": " + std::strerror(err);
  return "";
}

// "/dev/videoN" of the V4L2 node whose sysfs name is `name` (vivid names
// its capture nodes "vivid-000-vid-cap", "vivid-001-vid-cap", ...), or "".
inline std::string video_node_named(const std::string& name) {
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/sys/class/video4linux", ec)) {
    if (read_text((entry.path() / "name").string()) == name) return "/dev/" + entry.path().filename().string();
  }
  return "";
}

// Sets the integer control whose name is `control` on `device` from a second
// file handle (V4L2 lets any handle set controls while another streams).
// Returns "" on success, else what failed.
inline std::string set_v4l2_control(const std::string& device, const std::string& control, std::int32_t value) {
  const int fd = ::open(device.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return device + ": " + std::strerror(errno);
  v4l2_queryctrl q{};
  q.id = V4L2_CTRL_FLAG_NEXT_CTRL;
  std::string result = device + ": no control named '" + control + "'";
  while (::ioctl(fd, VIDIOC_QUERYCTRL, &q) == 0) {
    if (control == reinterpret_cast<const char*>(q.name)) {
      v4l2_control c{};
      c.id = q.id;
      c.value = value;
      result = ::ioctl(fd, VIDIOC_S_CTRL, &c) == 0 ? "" : device + ": VIDIOC_S_CTRL '" + control + "': " + std::strerror(errno);
      break;
    }
    q.id |= V4L2_CTRL_FLAG_NEXT_CTRL;
  }
  ::close(fd);
  return result;
}

// Waits up to timeout_ms for fd to become readable (or report an error);
// true when poll() said so.
inline bool wait_readable(int fd, int timeout_ms) {
  pollfd p{fd, POLLIN, 0};
  int r;
  do {
    r = ::poll(&p, 1, timeout_ms);
  } while (r < 0 && errno == EINTR);
  return r > 0;
}

// Sleeps for ms milliseconds.
inline void sleep_ms(int ms) { ::usleep(static_cast<useconds_t>(ms) * 1000); }

}  // namespace boothscan::vm_guest

namespace boothscan::vm_guest {

// Where boothscand and boothscan are: $BOOTHSCAN_BIN_DIR (tests/vm/run.sh's
// snapshot of them), else the build beside this test: <build>/bin (this
// binary is <build>/tests/vm_guest_tests).
inline std::filesystem::path bin_dir() {
  if (const char* dir = std::getenv("BOOTHSCAN_BIN_DIR"); dir && *dir) return dir;
  return std::filesystem::read_symlink("/proc/self/exe").parent_path().parent_path() / "bin";
}

// A fresh directory under $TMPDIR (the guest's /run/tmp), removed with everything in it.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& prefix) {
    const char* base = std::getenv("TMPDIR");
    std::string tmpl = std::string(base && *base ? base : "/tmp") + "/boothscan-" + prefix + "-XXXXXX";
    if (::mkdtemp(tmpl.data()) != nullptr) path_ = tmpl;
  }
  ~ScratchDir() {
    std::error_code ec;
    if (!path_.empty()) std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::filesystem::path& path() const noexcept { return path_; }  // empty if mkdtemp failed

 private:
  std::filesystem::path path_;
};

// Runs a shell command line under `timeout`, stdout and stderr captured; the
// exit code (-1 when killed) goes to *rc.
inline std::string run_command(const std::string& command, int timeout_s, int* rc) {
  std::string out;
  FILE* p = ::popen(("timeout " + std::to_string(timeout_s) + " " + command + " 2>&1").c_str(), "r");
  if (p == nullptr) {
    *rc = -1;
    return out;
  }
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int status = ::pclose(p);
  *rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

// A boothscan configuration (TOML) for the two vivid instances: depth 'Y16 '
// on vivid-000, colour YUYV on vivid-001, 640x480, with the stall timeout
// software emulation needs. `extra` is appended (later tables win nothing:
// TOML forbids repeating a table, so pass only tables not written here).
inline std::string vivid_config(const std::string& depth_node, const std::string& color_node,
                                const std::string& depth_format = "Y16", const std::string& extra = "") {
  std::ostringstream c;
  for (const auto& [table, node, format] : {std::tuple<const char*, std::string, std::string>{"depth", depth_node, depth_format},
                                            {"color", color_node, "YUYV"}}) {
    c << "[camera." << table << "]\nbackend = \"v4l2\"\ndevice = \"" << node << "\"\nformat = \"" << format
      << "\"\nwidth = 640\nheight = 480\nfps = 30\ntimeout_ms = 15000\n"
      << "[camera." << table << ".intrinsics]\nfx = 500.0\nfy = 500.0\ncx = 320.0\ncy = 240.0\n";
  }
  // vivid's instances run on their own timers; under emulation a frame period is long.
  c << "[registration]\nregistered = true\npair_tolerance_ms = 1000\n" << extra;
  return c.str();
}

// Writes `text` to `path` with mode 0600 (boothscand refuses a config others may write).
inline bool write_private_file(const std::filesystem::path& path, const std::string& text) {
  {
    std::ofstream out(path);
    out << text;
    if (!out) return false;
  }
  std::error_code ec;
  std::filesystem::permissions(path, std::filesystem::perms::owner_read | std::filesystem::perms::owner_write, ec);
  return !ec;
}

}  // namespace boothscan::vm_guest
