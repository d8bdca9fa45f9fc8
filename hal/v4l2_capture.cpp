#include "hal/v4l2_capture.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <utility>

#include "hal/clock.h"

namespace boothscan::hal {
namespace {

// Signals (SIGCHLD of the post-scan hook, SIGUSR1 triggers) must not turn into ioctl failures.
int xioctl(int fd, unsigned long request, void* arg) noexcept {
  int r;
  do {
    r = ::ioctl(fd, request, arg);
  } while (r == -1 && errno == EINTR);
  return r;
}

std::string errno_text(int err) { return std::strerror(err); }

std::string fourcc_str(std::uint32_t fourcc) { return fourcc_text(fourcc).text; }

}  // namespace

V4L2Capture::V4L2Capture(V4L2DeviceParams params)
    : params_(std::move(params)), health_(params_.stall_timeout_ms) {}

V4L2Capture::~V4L2Capture() { close(); }

core::Result<void> V4L2Capture::open(std::uint32_t fourcc) {
  close();
  const std::string& dev = params_.device;
  if (fourcc == 0) return core::fail(core::Errc::InvalidInput, dev + ": no fourcc configured for this pixel format");
  if (params_.width <= 0 || params_.height <= 0 || params_.width > 16384 || params_.height > 16384)
    return core::fail(core::Errc::InvalidInput, dev + ": frame size " + std::to_string(params_.width) + "x" +
                                                    std::to_string(params_.height) + " out of range");
  if (params_.buffer_count < 2 || params_.buffer_count > 32)
    return core::fail(core::Errc::InvalidInput,
                      dev + ": buffer_count " + std::to_string(params_.buffer_count) + " out of range 2..32");

  fd_ = ::open(dev.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) {
    const int err = errno;
    return core::fail(core::Errc::Io, dev + ": cannot open: " + errno_text(err));
  }
  struct stat st {};
  if (fstat(fd_, &st) != 0 || !S_ISCHR(st.st_mode)) {
    close();
    return core::fail(core::Errc::Device, dev + ": not a V4L2 device (not a character device)");
  }
  v4l2_capability cap{};
  if (xioctl(fd_, VIDIOC_QUERYCAP, &cap) != 0) {
    const int err = errno;
    close();
    return core::fail(core::Errc::Device, dev + ": not a V4L2 device (VIDIOC_QUERYCAP: " + errno_text(err) + ")");
  }
  const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (caps & V4L2_CAP_VIDEO_CAPTURE) {
    mplane_ = false;
    buf_type_ = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  } else if (caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE) {
    mplane_ = true;
    buf_type_ = V4L2_BUF_TYPE_VIDEO_CAPTURE_MPLANE;
  } else {
    close();
    return core::fail(core::Errc::Device, dev + ": " + reinterpret_cast<const char*>(cap.card) +
                                              " is not a video capture device");
  }
  if (!(caps & V4L2_CAP_STREAMING)) {
    close();
    return core::fail(core::Errc::Device, dev + ": " + reinterpret_cast<const char*>(cap.card) +
                                              " does not support streaming I/O");
  }
  if (auto r = negotiate(fourcc); !r) {
    close();
    return r;
  }
  if (auto r = map_buffers(); !r) {
    close();
    return r;
  }
  lost_ = false;
  health_.reset_stats();
  last_error_.clear();
  return {};
}

std::string V4L2Capture::offered_formats() {
  std::string out;
  int listed = 0;
  for (std::uint32_t i = 0; listed < 24; ++i) {
    v4l2_fmtdesc desc{};
    desc.index = i;
    desc.type = buf_type_;
    if (xioctl(fd_, VIDIOC_ENUM_FMT, &desc) != 0) break;
    const std::string name = fourcc_str(desc.pixelformat);
    bool any_size = false;
    for (std::uint32_t j = 0; j < 16; ++j) {
      v4l2_frmsizeenum size{};
      size.index = j;
      size.pixel_format = desc.pixelformat;
      if (xioctl(fd_, VIDIOC_ENUM_FRAMESIZES, &size) != 0) break;
      if (!out.empty()) out += ", ";
      any_size = true;
      ++listed;
      if (size.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
        out += name + " " + std::to_string(size.discrete.width) + "x" + std::to_string(size.discrete.height);
      } else {
        out += name + " " + std::to_string(size.stepwise.min_width) + "x" + std::to_string(size.stepwise.min_height) +
               ".." + std::to_string(size.stepwise.max_width) + "x" + std::to_string(size.stepwise.max_height);
        break;
      }
    }
    if (!any_size) {
      if (!out.empty()) out += ", ";
      out += name;
      ++listed;
    }
  }
  return out.empty() ? std::string("nothing") : out;
}

core::Result<void> V4L2Capture::negotiate(std::uint32_t fourcc) {
  const std::string& dev = params_.device;
  const std::string wanted = "format '" + fourcc_str(fourcc) + "' " + std::to_string(params_.width) + "x" +
                             std::to_string(params_.height);
  bool offered = false;
  for (std::uint32_t i = 0; !offered; ++i) {
    v4l2_fmtdesc desc{};
    desc.index = i;
    desc.type = buf_type_;
    if (xioctl(fd_, VIDIOC_ENUM_FMT, &desc) != 0) break;
    offered = desc.pixelformat == fourcc;
  }
  if (!offered)
    return core::fail(core::Errc::Device, dev + ": " + wanted + " not offered; offers: " + offered_formats());

  v4l2_format fmt{};
  fmt.type = buf_type_;
  if (mplane_) {
    fmt.fmt.pix_mp.width = static_cast<std::uint32_t>(params_.width);
    fmt.fmt.pix_mp.height = static_cast<std::uint32_t>(params_.height);
    fmt.fmt.pix_mp.pixelformat = fourcc;
    fmt.fmt.pix_mp.field = V4L2_FIELD_NONE;
    fmt.fmt.pix_mp.num_planes = 1;
  } else {
    fmt.fmt.pix.width = static_cast<std::uint32_t>(params_.width);
    fmt.fmt.pix.height = static_cast<std::uint32_t>(params_.height);
    fmt.fmt.pix.pixelformat = fourcc;
    fmt.fmt.pix.field = V4L2_FIELD_NONE;
  }
  if (xioctl(fd_, VIDIOC_S_FMT, &fmt) != 0) {
    const int err = errno;
    if (err == EBUSY) return core::fail(core::Errc::Busy, dev + ": busy (another program is streaming from it)");
    return core::fail(core::Errc::Device, dev + ": VIDIOC_S_FMT " + wanted + ": " + errno_text(err));
  }
  std::uint32_t got_w, got_h, got_fourcc, stride, sizeimage;
  if (mplane_) {
    if (fmt.fmt.pix_mp.num_planes != 1)
      return core::fail(core::Errc::Device, dev + ": " + wanted + " uses " +
                                                std::to_string(fmt.fmt.pix_mp.num_planes) +
                                                " planes; only single-plane formats are supported");
    got_w = fmt.fmt.pix_mp.width;
    got_h = fmt.fmt.pix_mp.height;
    got_fourcc = fmt.fmt.pix_mp.pixelformat;
    stride = fmt.fmt.pix_mp.plane_fmt[0].bytesperline;
    sizeimage = fmt.fmt.pix_mp.plane_fmt[0].sizeimage;
  } else {
    got_w = fmt.fmt.pix.width;
    got_h = fmt.fmt.pix.height;
    got_fourcc = fmt.fmt.pix.pixelformat;
    stride = fmt.fmt.pix.bytesperline;
    sizeimage = fmt.fmt.pix.sizeimage;
  }
  // Drivers silently adjust what they cannot do; a different size would break
  // the intrinsics of the configuration, so it is an error, not a surprise.
  if (got_fourcc != fourcc || got_w != static_cast<std::uint32_t>(params_.width) ||
      got_h != static_cast<std::uint32_t>(params_.height))
    return core::fail(core::Errc::Device, dev + ": " + wanted + " not offered (the driver chose '" +
                                              fourcc_str(got_fourcc) + "' " + std::to_string(got_w) + "x" +
                                              std::to_string(got_h) + "); offers: " + offered_formats());
  fourcc_ = fourcc;
  layout_ = FrameLayout{params_.width, params_.height, static_cast<std::ptrdiff_t>(stride)};
  sizeimage_ = sizeimage;

  if (params_.fps > 0) {
    v4l2_streamparm parm{};
    parm.type = buf_type_;
    parm.parm.capture.timeperframe.numerator = 1;
    parm.parm.capture.timeperframe.denominator = static_cast<std::uint32_t>(params_.fps);
    if (xioctl(fd_, VIDIOC_S_PARM, &parm) != 0) {
      const int err = errno;
      return core::fail(core::Errc::Device, dev + ": VIDIOC_S_PARM " + std::to_string(params_.fps) +
                                                " fps: " + errno_text(err));
    }
  }
  return {};
}

core::Result<void> V4L2Capture::map_buffers() {
  const std::string& dev = params_.device;
  v4l2_requestbuffers req{};
  req.count = static_cast<std::uint32_t>(params_.buffer_count);
  req.type = buf_type_;
  req.memory = V4L2_MEMORY_MMAP;
  if (xioctl(fd_, VIDIOC_REQBUFS, &req) != 0) {
    const int err = errno;
    return core::fail(core::Errc::Device, dev + ": VIDIOC_REQBUFS " + std::to_string(params_.buffer_count) +
                                              " mmap buffers: " + errno_text(err));
  }
  if (req.count < 2 || req.count > 32)
    return core::fail(core::Errc::Device,
                      dev + ": driver granted " + std::to_string(req.count) + " buffers (need 2..32)");
  buffer_count_ = static_cast<int>(req.count);
  for (int i = 0; i < buffer_count_; ++i) {
    v4l2_buffer buf{};
    v4l2_plane planes[VIDEO_MAX_PLANES]{};
    buf.type = buf_type_;
    buf.memory = V4L2_MEMORY_MMAP;
    buf.index = static_cast<std::uint32_t>(i);
    if (mplane_) {
      buf.m.planes = planes;
      buf.length = VIDEO_MAX_PLANES;
    }
    if (xioctl(fd_, VIDIOC_QUERYBUF, &buf) != 0) {
      const int err = errno;
      return core::fail(core::Errc::Device, dev + ": VIDIOC_QUERYBUF " + std::to_string(i) + ": " + errno_text(err));
    }
    const std::size_t length = mplane_ ? planes[0].length : buf.length;
    const off_t offset = static_cast<off_t>(mplane_ ? planes[0].m.mem_offset : buf.m.offset);
    void* p = ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, offset);
    if (p == MAP_FAILED) {
      const int err = errno;
      return core::fail(core::Errc::Device, dev + ": mmap buffer " + std::to_string(i) + ": " + errno_text(err));
    }
    maps_[i] = {p, length};
  }
  return {};
}

core::Result<void> V4L2Capture::start() {
  const std::string& dev = params_.device;
  if (fd_ < 0) return core::fail(core::Errc::Device, dev + ": start() before open()");
  if (lost_) return core::fail(core::Errc::Device, dev + ": device lost; close() and open() it again");
  if (streaming_) return {};
  for (int i = 0; i < buffer_count_; ++i) {
    v4l2_buffer buf{};
    v4l2_plane planes[VIDEO_MAX_PLANES]{};
    buf.type = buf_type_;
    buf.memory = V4L2_MEMORY_MMAP;
    buf.index = static_cast<std::uint32_t>(i);
    if (mplane_) {
      buf.m.planes = planes;
      buf.length = 1;
    }
    if (xioctl(fd_, VIDIOC_QBUF, &buf) != 0) {
      const int err = errno;
      return core::fail(core::Errc::Device, dev + ": VIDIOC_QBUF " + std::to_string(i) + ": " + errno_text(err));
    }
  }
  int type = static_cast<int>(buf_type_);
  if (xioctl(fd_, VIDIOC_STREAMON, &type) != 0) {
    const int err = errno;
    return core::fail(core::Errc::Device, dev + ": VIDIOC_STREAMON: " + errno_text(err));
  }
  streaming_ = true;
  health_.started(monotonic_now_us());
  return {};
}

void V4L2Capture::stop() noexcept {
  if (fd_ < 0 || !streaming_) return;
  int type = static_cast<int>(buf_type_);
  xioctl(fd_, VIDIOC_STREAMOFF, &type);  // also dequeues every buffer; failure after loss is expected
  streaming_ = false;
  health_.stopped();
}

void V4L2Capture::close() noexcept {
  stop();
  for (int i = 0; i < buffer_count_; ++i) {
    if (maps_[i].data != nullptr) ::munmap(maps_[i].data, maps_[i].length);
    maps_[i] = {};
  }
  if (fd_ >= 0 && buffer_count_ > 0 && !lost_) {
    v4l2_requestbuffers req{};
    req.type = buf_type_;
    req.memory = V4L2_MEMORY_MMAP;
    xioctl(fd_, VIDIOC_REQBUFS, &req);
  }
  buffer_count_ = 0;
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

FrameStatus V4L2Capture::lost(const char* what, int err) noexcept {
  lost_ = true;
  streaming_ = false;
  health_.stopped();
  last_error_ = params_.device + ": device lost (" + what + ": " + errno_text(err) + ")";
  return FrameStatus::NoDevice;
}

FrameStatus V4L2Capture::dequeue(CapturedBuffer& out) noexcept {
  if (lost_ || fd_ < 0 || !streaming_) return FrameStatus::Unsupported;
  v4l2_buffer buf{};
  v4l2_plane planes[VIDEO_MAX_PLANES]{};
  buf.type = buf_type_;
  buf.memory = V4L2_MEMORY_MMAP;
  if (mplane_) {
    buf.m.planes = planes;
    buf.length = VIDEO_MAX_PLANES;
  }
  if (xioctl(fd_, VIDIOC_DQBUF, &buf) != 0) {
    const int err = errno;
    if (err == EAGAIN) {
      // An unplugged device may still answer EAGAIN while poll() says POLLERR/POLLHUP.
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 0) == 1 && (p.revents & (POLLERR | POLLHUP | POLLNVAL)) != 0) return lost("poll", ENODEV);
      return FrameStatus::Again;
    }
    // ENODEV/EIO/EPIPE after an unplug; anything else (EINVAL) also leaves the
    // queue in an unknown state, and close+open is the one way back.
    return lost("VIDIOC_DQBUF", err);
  }
  const std::int64_t now = monotonic_now_us();
  health_.frame_arrived(buf.sequence, now);

  out.index = static_cast<int>(buf.index);
  out.sequence = buf.sequence;
  out.layout = layout_;
  const bool monotonic = (buf.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC &&
                         (buf.timestamp.tv_sec != 0 || buf.timestamp.tv_usec != 0);
  out.t_us = monotonic ? static_cast<std::int64_t>(buf.timestamp.tv_sec) * 1'000'000 + buf.timestamp.tv_usec : now;

  std::size_t used = mplane_ ? planes[0].bytesused : buf.bytesused;
  std::size_t offset = mplane_ ? planes[0].data_offset : 0;
  const Mapping& m = maps_[buf.index < 32 ? buf.index : 0];
  if (buf.index >= static_cast<std::uint32_t>(buffer_count_) || offset > used || used > m.length) {
    used = offset = 0;
  }
  out.bytes = std::span<const std::uint8_t>(static_cast<const std::uint8_t*>(m.data) + offset, used - offset);
  if (buf.flags & V4L2_BUF_FLAG_ERROR) {
    count_bad_frame("the driver flagged the buffer as corrupt");
    if (const FrameStatus s = requeue(out); s != FrameStatus::Ok) return s;
    return FrameStatus::BadFrame;
  }
  return FrameStatus::Ok;
}

FrameStatus V4L2Capture::requeue(const CapturedBuffer& buffer) noexcept {
  if (lost_ || fd_ < 0 || !streaming_ || buffer.index < 0) return FrameStatus::Unsupported;
  v4l2_buffer buf{};
  v4l2_plane planes[VIDEO_MAX_PLANES]{};
  buf.type = buf_type_;
  buf.memory = V4L2_MEMORY_MMAP;
  buf.index = static_cast<std::uint32_t>(buffer.index);
  if (mplane_) {
    buf.m.planes = planes;
    buf.length = 1;
  }
  if (xioctl(fd_, VIDIOC_QBUF, &buf) != 0) return lost("VIDIOC_QBUF", errno);
  return FrameStatus::Ok;
}

FrameStatus V4L2Capture::check_stall(std::int64_t now_us) noexcept {
  const FrameStatus status = health_.check_stall(now_us);
  if (status == FrameStatus::Timeout)
    last_error_ = params_.device + ": no frame for " + std::to_string(health_.silent_ms(now_us)) + " ms";
  return status;
}

void V4L2Capture::count_bad_frame(const char* why) noexcept {
  health_.frame_bad();
  // Assigning may allocate on the first bad frame only (capacity is kept).
  last_error_.assign(params_.device);
  last_error_.append(": bad frame: ");
  last_error_.append(why);
}

}  // namespace boothscan::hal
