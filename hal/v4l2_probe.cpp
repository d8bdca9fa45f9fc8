#include "hal/v4l2_probe.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace boothscan::hal {
namespace {

constexpr std::uint32_t kMaxFormats = 64;
constexpr std::uint32_t kMaxSizes = 64;

int xioctl(int fd, unsigned long request, void* arg) noexcept {
  int r;
  do {
    r = ::ioctl(fd, request, arg);
  } while (r == -1 && errno == EINTR);
  return r;
}

// QUERYCAP's strings are fixed arrays that need not be terminated at full length.
template <std::size_t N>
std::string cap_text(const __u8 (&field)[N]) {
  const char* p = reinterpret_cast<const char*>(field);
  return std::string(p, ::strnlen(p, N));
}

struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

std::vector<V4L2FrameSize> frame_sizes(int fd, std::uint32_t fourcc) {
  std::vector<V4L2FrameSize> out;
  for (std::uint32_t i = 0; i < kMaxSizes; ++i) {
    v4l2_frmsizeenum e{};
    e.index = i;
    e.pixel_format = fourcc;
    if (xioctl(fd, VIDIOC_ENUM_FRAMESIZES, &e) != 0) break;
    V4L2FrameSize s;
    if (e.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
      s.min_width = s.max_width = e.discrete.width;
      s.min_height = s.max_height = e.discrete.height;
      out.push_back(s);
      continue;
    }
    s.discrete = false;
    s.min_width = e.stepwise.min_width;
    s.max_width = e.stepwise.max_width;
    s.min_height = e.stepwise.min_height;
    s.max_height = e.stepwise.max_height;
    s.step_width = e.type == V4L2_FRMSIZE_TYPE_CONTINUOUS || e.stepwise.step_width == 0 ? 1 : e.stepwise.step_width;
    s.step_height = e.type == V4L2_FRMSIZE_TYPE_CONTINUOUS || e.stepwise.step_height == 0 ? 1 : e.stepwise.step_height;
    out.push_back(s);
    break;  // a range is the only entry
  }
  return out;
}

}  // namespace

bool V4L2FrameSize::contains(std::uint32_t width, std::uint32_t height) const noexcept {
  if (width < min_width || width > max_width || height < min_height || height > max_height) return false;
  return (width - min_width) % step_width == 0 && (height - min_height) % step_height == 0;
}

core::Result<V4L2DeviceInfo> probe_v4l2(const std::string& path) {
  V4L2DeviceInfo info;
  info.path = path;
  Fd f{::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC)};
  if (f.fd < 0) {
    const int err = errno;
    return core::fail(core::Errc::Io, path + ": cannot open: " + std::strerror(err));
  }
  struct stat st {};
  if (::fstat(f.fd, &st) != 0 || !S_ISCHR(st.st_mode))
    return core::fail(core::Errc::Device, path + ": not a V4L2 device (not a character device)");
  v4l2_capability cap{};
  if (xioctl(f.fd, VIDIOC_QUERYCAP, &cap) != 0) {
    const int err = errno;
    return core::fail(core::Errc::Device, path + ": not a V4L2 device (VIDIOC_QUERYCAP: " + std::strerror(err) + ")");
  }
  info.driver = cap_text(cap.driver);
  info.card = cap_text(cap.card);
  info.bus_info = cap_text(cap.bus_info);
  info.version = cap.version;
  const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  info.capture = caps & V4L2_CAP_VIDEO_CAPTURE;
  info.capture_mplane = caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE;
  info.streaming = caps & V4L2_CAP_STREAMING;
  if (!info.capture && !info.capture_mplane) return info;
  const std::uint32_t type = info.capture ? V4L2_BUF_TYPE_VIDEO_CAPTURE : V4L2_BUF_TYPE_VIDEO_CAPTURE_MPLANE;
  for (std::uint32_t i = 0; i < kMaxFormats; ++i) {
    v4l2_fmtdesc d{};
    d.index = i;
    d.type = type;
    if (xioctl(f.fd, VIDIOC_ENUM_FMT, &d) != 0) break;
    V4L2FormatInfo fmt;
    fmt.fourcc = d.pixelformat;
    fmt.description = cap_text(d.description);
    fmt.sizes = frame_sizes(f.fd, d.pixelformat);
    info.formats.push_back(std::move(fmt));
  }
  return info;
}

bool v4l2_offers(const V4L2DeviceInfo& info, std::uint32_t fourcc, int width, int height) noexcept {
  if (width <= 0 || height <= 0) return false;
  for (const auto& f : info.formats) {
    if (f.fourcc != fourcc) continue;
    if (f.sizes.empty()) return true;
    for (const auto& s : f.sizes)
      if (s.contains(static_cast<std::uint32_t>(width), static_cast<std::uint32_t>(height))) return true;
  }
  return false;
}

std::string frame_size_text(const V4L2FrameSize& s) {
  std::string out = std::to_string(s.min_width) + "x" + std::to_string(s.min_height);
  if (s.discrete) return out;
  out += ".." + std::to_string(s.max_width) + "x" + std::to_string(s.max_height);
  if (s.step_width != 1 || s.step_height != 1)
    out += " step " + std::to_string(s.step_width) + "x" + std::to_string(s.step_height);
  return out;
}

}  // namespace boothscan::hal
