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
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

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
