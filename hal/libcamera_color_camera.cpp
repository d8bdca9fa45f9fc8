#include "hal/libcamera_color_camera.h"

#include <sys/eventfd.h>
#include <sys/mman.h>
#include <unistd.h>

#include <libcamera/libcamera.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <span>
#include <utility>
#include <vector>

#include "hal/capture_health.h"
#include "hal/clock.h"
#include "hal/pixel_formats.h"

namespace boothscan::hal {

namespace lc = libcamera;

namespace {

enum class Conversion { Bgr3, Rgb3, Yuyv, Nv12, Mjpeg };

struct Candidate {
  const char* name;
  lc::PixelFormat format;
  Conversion conversion;
};

// libcamera uses DRM fourcc names, which count bytes from the least
// significant end: RGB888 is stored B,G,R (V4L2 BGR3).
const Candidate kCandidates[] = {{"RGB888", lc::formats::RGB888, Conversion::Bgr3},
                                 {"BGR888", lc::formats::BGR888, Conversion::Rgb3},
                                 {"YUYV", lc::formats::YUYV, Conversion::Yuyv},
                                 {"NV12", lc::formats::NV12, Conversion::Nv12},
                                 {"MJPEG", lc::formats::MJPEG, Conversion::Mjpeg}};

constexpr std::int64_t kClockSanity_us = 10'000'000;

struct PlaneMap {
  const std::uint8_t* data = nullptr;
  std::size_t length = 0;
};

struct BufferMap {
  lc::FrameBuffer* buffer = nullptr;
  std::vector<PlaneMap> planes;
};

struct Mapping {  // one mmap of a whole dma-buf
  int fd = -1;
  void* base = nullptr;
  std::size_t length = 0;
};

}  // namespace

struct LibcameraColorCamera::Impl {
  LibcameraColorParams params;
  std::string name;
  std::unique_ptr<lc::CameraManager> manager;
  std::shared_ptr<lc::Camera> camera;
  bool acquired = false;
  std::unique_ptr<lc::CameraConfiguration> config;
  lc::Stream* stream = nullptr;
  std::unique_ptr<lc::FrameBufferAllocator> allocator;
  std::vector<std::unique_ptr<lc::Request>> requests;
  std::vector<BufferMap> buffers;
  std::vector<Mapping> mappings;
  Conversion conversion = Conversion::Yuyv;
  FrameLayout layout;
  MjpegDecoder mjpeg;
  int event_fd = -1;
  bool started = false;

  // Filled on libcamera's thread, drained on the loop's.
  std::mutex mutex;
  std::vector<lc::Request*> ring;
  std::size_t head = 0, size = 0;
  std::atomic<bool> disconnected{false};
  bool lost = false;

  CaptureHealth health;
  std::string last_error;

  void on_complete(lc::Request* request) {
    if (request->status() == lc::Request::RequestCancelled) return;
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (size == ring.size()) return;  // cannot happen: one slot per request
      ring[(head + size) % ring.size()] = request;
      ++size;
    }
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(event_fd, &one, sizeof one);
  }

  void on_disconnected() {
    disconnected = true;
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(event_fd, &one, sizeof one);
  }

  lc::Request* pop() {
    std::lock_guard<std::mutex> lock(mutex);
    if (size == 0) return nullptr;
    lc::Request* r = ring[head];
    head = (head + 1) % ring.size();
    --size;
    return r;
  }

  std::string offers(const lc::StreamConfiguration& sc) const {
    std::string out;
    for (const lc::PixelFormat& pf : sc.formats().pixelformats()) {
      if (!out.empty()) out += ", ";
      out += pf.toString() + " " + sc.formats().range(pf).toString();
    }
    return out.empty() ? "nothing" : out;
  }

  core::Result<void> map_buffers() {
    const auto& fbs = allocator->buffers(stream);
    for (const auto& fb : fbs) {
      BufferMap bm;
      bm.buffer = fb.get();
      for (const lc::FrameBuffer::Plane& plane : fb->planes()) {
        const int fd = plane.fd.get();
        auto it = std::find_if(mappings.begin(), mappings.end(), [&](const Mapping& m) { return m.fd == fd; });
        if (it == mappings.end()) {
          const off_t end = ::lseek(fd, 0, SEEK_END);
          if (end <= 0) return core::fail(core::Errc::Device, name + ": cannot size a frame buffer (lseek)");
          void* base = ::mmap(nullptr, static_cast<std::size_t>(end), PROT_READ, MAP_SHARED, fd, 0);
          if (base == MAP_FAILED) {
            const int err = errno;
            return core::fail(core::Errc::Device, name + ": mmap of a frame buffer: " + std::strerror(err));
          }
          mappings.push_back({fd, base, static_cast<std::size_t>(end)});
          it = mappings.end() - 1;
        }
        if (static_cast<std::size_t>(plane.offset) + plane.length > it->length)
          return core::fail(core::Errc::Device, name + ": a frame buffer plane lies outside its dma-buf");
        bm.planes.push_back({static_cast<const std::uint8_t*>(it->base) + plane.offset, plane.length});
      }
      buffers.push_back(std::move(bm));
    }
    return {};
  }

  const BufferMap* find_map(const lc::FrameBuffer* fb) const noexcept {
    for (const BufferMap& bm : buffers)
      if (bm.buffer == fb) return &bm;
    return nullptr;
  }

  FrameStatus convert(const lc::FrameBuffer* fb, core::ColorMutView out) noexcept {
    const BufferMap* bm = find_map(fb);
    if (bm == nullptr || bm->planes.empty()) return FrameStatus::BadFrame;
    const auto& meta = fb->metadata().planes();
    auto used = [&](std::size_t i) -> std::span<const std::uint8_t> {
      if (i >= bm->planes.size()) return {};
      const std::size_t n = i < meta.size() ? std::min<std::size_t>(meta[i].bytesused, bm->planes[i].length)
                                            : bm->planes[i].length;
      return {bm->planes[i].data, n};
    };
    switch (conversion) {
      case Conversion::Bgr3: return convert_color(ColorPixelFormat::Bgr3, used(0), layout, out);
      case Conversion::Rgb3: return convert_color(ColorPixelFormat::Rgb3, used(0), layout, out);
      case Conversion::Yuyv: return convert_color(ColorPixelFormat::Yuyv, used(0), layout, out);
      case Conversion::Mjpeg: return mjpeg.decode(used(0), out);
      case Conversion::Nv12: {
        if (bm->planes.size() >= 2) return convert_nv12(used(0), used(1), layout, out);
        // One plane holding both: chroma follows the luma rows.
        const auto all = std::span<const std::uint8_t>(bm->planes[0].data, bm->planes[0].length);
        const auto luma_bytes = static_cast<std::size_t>(layout.stride_bytes) * static_cast<std::size_t>(layout.height);
        if (all.size() < luma_bytes) return FrameStatus::BadFrame;
        return convert_nv12(all.first(luma_bytes), all.subspan(luma_bytes), layout, out);
      }
    }
    return FrameStatus::Unsupported;
  }

  void release_all() noexcept {
    if (camera && started) {
      camera->stop();
      started = false;
    }
    if (camera) {
      camera->requestCompleted.disconnect(this);
      camera->disconnected.disconnect(this);
    }
    requests.clear();
    buffers.clear();
    for (const Mapping& m : mappings) ::munmap(m.base, m.length);
    mappings.clear();
    if (allocator && stream) allocator->free(stream);
    allocator.reset();
    stream = nullptr;
    config.reset();
    if (camera && acquired) camera->release();
    acquired = false;
    camera.reset();
    if (manager) manager->stop();
    manager.reset();
    if (event_fd >= 0) ::close(event_fd);
    event_fd = -1;
    head = size = 0;
  }
};

LibcameraColorCamera::LibcameraColorCamera(LibcameraColorParams params) : impl_(std::make_unique<Impl>()) {
  impl_->params = std::move(params);
  impl_->name = "libcamera" + (impl_->params.camera_id.empty() ? std::string() : ":" + impl_->params.camera_id);
}

LibcameraColorCamera::~LibcameraColorCamera() { close(); }

core::Result<void> LibcameraColorCamera::open() {
  close();
  Impl& m = *impl_;
  const auto& p = m.params;
  if (p.buffer_count < 2 || p.buffer_count > 16)
    return core::fail(core::Errc::InvalidInput,
                      m.name + ": buffer_count " + std::to_string(p.buffer_count) + " out of range 2..16");
  if (p.width <= 0 || p.height <= 0)
    return core::fail(core::Errc::InvalidInput, m.name + ": frame size must be positive");
  const Candidate* forced = nullptr;
  if (!p.pixel_format.empty()) {
    for (const Candidate& c : kCandidates)
      if (p.pixel_format == c.name) forced = &c;
    if (forced == nullptr)
      return core::fail(core::Errc::InvalidInput, m.name + ": pixel format '" + p.pixel_format +
                                                      "' not supported (RGB888, BGR888, YUYV, NV12, MJPEG)");
  }
  if (forced != nullptr && forced->conversion == Conversion::Mjpeg && !m.mjpeg.valid())
    return core::fail(core::Errc::Internal, m.name + ": cannot create the JPEG decompressor");

  m.event_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC | EFD_SEMAPHORE);
  if (m.event_fd < 0) {
    const int err = errno;
    return core::fail(core::Errc::Internal, m.name + ": eventfd: " + std::strerror(err));
  }
  m.manager = std::make_unique<lc::CameraManager>();
  if (const int r = m.manager->start(); r != 0) {
    m.release_all();
    return core::fail(core::Errc::Device, m.name + ": CameraManager::start: " + std::strerror(-r));
  }
  std::string ids;
  for (const auto& cam : m.manager->cameras()) {
    if (!ids.empty()) ids += ", ";
    ids += cam->id();
    if (!m.camera && (p.camera_id.empty() || cam->id() == p.camera_id ||
                      cam->id().find(p.camera_id) != std::string::npos))
      m.camera = cam;
  }
  if (!m.camera) {
    m.release_all();
    return core::fail(core::Errc::Device, m.name + ": no camera matches '" + p.camera_id + "' (cameras: " +
                                              (ids.empty() ? "none" : ids) + ")");
  }
  m.name = "libcamera:" + m.camera->id();
  if (m.camera->acquire() != 0) {
    m.release_all();
    return core::fail(core::Errc::Busy, m.name + ": busy (another process holds the camera)");
  }
  m.acquired = true;

  const std::vector<lc::StreamRole> roles{p.video_role ? lc::StreamRole::VideoRecording : lc::StreamRole::Viewfinder};
  m.config = m.camera->generateConfiguration(roles);
  if (!m.config || m.config->size() != 1) {
    m.release_all();
    return core::fail(core::Errc::Device, m.name + ": cannot generate a stream configuration");
  }
  const Candidate* chosen = nullptr;
  std::string offers, nearest;
  for (const Candidate& c : kCandidates) {
    if (forced != nullptr && &c != forced) continue;
    lc::StreamConfiguration& sc = m.config->at(0);
    sc.pixelFormat = c.format;
    sc.size = lc::Size(static_cast<unsigned>(p.width), static_cast<unsigned>(p.height));
    sc.bufferCount = static_cast<unsigned>(p.buffer_count);
    if (m.config->validate() == lc::CameraConfiguration::Invalid) continue;
    offers = m.offers(sc);
    if (sc.pixelFormat == c.format && sc.size.width == static_cast<unsigned>(p.width) &&
        sc.size.height == static_cast<unsigned>(p.height)) {
      chosen = &c;
      break;
    }
    // The formats' ranges can claim any size (vimc: "(48x48)-(4096x2160)/(+1,+1)")
    // while validate() still adjusts it: name what it adjusted to.
    if (sc.pixelFormat == c.format && nearest.empty()) nearest = sc.pixelFormat.toString() + " " + sc.size.toString();
  }
  if (chosen == nullptr) {
    const std::string wanted = (forced ? std::string(forced->name) + " " : std::string()) + std::to_string(p.width) +
                               "x" + std::to_string(p.height);
    m.release_all();
    return core::fail(core::Errc::Device, m.name + ": " + wanted + " not offered" +
                                              (nearest.empty() ? std::string() : " (adjusted to " + nearest + ")") +
                                              "; offers: " + (offers.empty() ? std::string("nothing usable") : offers));
  }
  if (chosen->conversion == Conversion::Mjpeg && !m.mjpeg.valid()) {
    m.release_all();
    return core::fail(core::Errc::Internal, m.name + ": cannot create the JPEG decompressor");
  }
  if (const int r = m.camera->configure(m.config.get()); r != 0) {
    m.release_all();
    return core::fail(core::Errc::Device, m.name + ": configure: " + std::strerror(-r));
  }
  const lc::StreamConfiguration& sc = m.config->at(0);
  m.stream = sc.stream();
  m.conversion = chosen->conversion;
  m.layout = FrameLayout{p.width, p.height, static_cast<std::ptrdiff_t>(sc.stride)};

  m.allocator = std::make_unique<lc::FrameBufferAllocator>(m.camera);
  if (const int r = m.allocator->allocate(m.stream); r < 2) {
    m.release_all();
    return core::fail(core::Errc::Device, m.name + ": allocating frame buffers: " +
                                              (r < 0 ? std::string(std::strerror(-r)) : std::to_string(r) + " buffers"));
  }
  if (auto r = m.map_buffers(); !r) {
    m.release_all();
    return r;
  }
  for (const auto& fb : m.allocator->buffers(m.stream)) {
    std::unique_ptr<lc::Request> request = m.camera->createRequest();
    if (!request || request->addBuffer(m.stream, fb.get()) != 0) {
      m.release_all();
      return core::fail(core::Errc::Device, m.name + ": cannot create a capture request");
    }
    m.requests.push_back(std::move(request));
  }
  m.ring.assign(m.requests.size(), nullptr);
  m.camera->requestCompleted.connect(&m, &Impl::on_complete);
  m.camera->disconnected.connect(&m, &Impl::on_disconnected);
  m.lost = false;
  m.disconnected = false;
  m.health = CaptureHealth(p.stall_timeout_ms);
  m.last_error.clear();
  return {};
}

core::Result<void> LibcameraColorCamera::start() {
  Impl& m = *impl_;
  if (!m.camera) return core::fail(core::Errc::Device, m.name + ": start() before open()");
  if (m.lost) return core::fail(core::Errc::Device, m.name + ": camera lost; close() and open() it again");
  if (m.started) return {};
  if (const int r = m.camera->start(); r != 0)
    return core::fail(core::Errc::Device, m.name + ": start: " + std::strerror(-r));
  m.started = true;
  for (auto& request : m.requests) {
    request->reuse(lc::Request::ReuseBuffers);
    if (const int r = m.camera->queueRequest(request.get()); r != 0) {
      stop();
      return core::fail(core::Errc::Device, m.name + ": queueRequest: " + std::strerror(-r));
    }
  }
  m.health.started(monotonic_now_us());
  return {};
}

void LibcameraColorCamera::stop() {
  Impl& m = *impl_;
  if (!m.camera || !m.started) return;
  m.camera->stop();  // cancels what is in flight; cancelled requests are not queued in the ring
  m.started = false;
  m.health.stopped();
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    m.head = m.size = 0;
  }
  std::uint64_t count;
  while (::read(m.event_fd, &count, sizeof count) > 0) {
  }
}

void LibcameraColorCamera::close() { impl_->release_all(); }

core::Result<void> LibcameraColorCamera::restart() {
  stop();
  return start();
}

int LibcameraColorCamera::fd() const noexcept { return impl_->event_fd; }

FrameStatus LibcameraColorCamera::check_stall(std::int64_t now_us) noexcept {
  Impl& m = *impl_;
  const FrameStatus status = m.health.check_stall(now_us);
  if (status == FrameStatus::Timeout)
    m.last_error = m.name + ": no frame for " + std::to_string(m.health.silent_ms(now_us)) + " ms";
  return status;
}

CameraStats LibcameraColorCamera::stats() const noexcept { return impl_->health.stats(); }
std::string_view LibcameraColorCamera::last_error() const noexcept { return impl_->last_error; }
std::string_view LibcameraColorCamera::name() const noexcept { return impl_->name; }

FrameStatus LibcameraColorCamera::read(core::ColorFrame& into) noexcept {
  Impl& m = *impl_;
  if (m.lost || !m.started || m.event_fd < 0) return FrameStatus::Unsupported;
  std::uint64_t count = 0;
  if (::read(m.event_fd, &count, sizeof count) != static_cast<ssize_t>(sizeof count)) return FrameStatus::Again;
  if (m.disconnected) {
    m.lost = true;
    m.last_error = m.name + ": camera disconnected";
    return FrameStatus::NoDevice;
  }
  lc::Request* request = m.pop();
  if (request == nullptr) return FrameStatus::Again;
  const std::int64_t now = monotonic_now_us();

  const lc::FrameBuffer* fb = request->findBuffer(m.stream);
  FrameStatus status = FrameStatus::BadFrame;
  std::int64_t t_us = now;
  std::uint32_t sequence = 0;
  if (fb != nullptr) {
    const lc::FrameMetadata& meta = fb->metadata();
    sequence = meta.sequence;
    m.health.frame_arrived(sequence, now);
    const auto sensor_us = static_cast<std::int64_t>(meta.timestamp / 1000);
    if (std::llabs(sensor_us - now) <= kClockSanity_us) t_us = sensor_us;
    if (meta.status == lc::FrameMetadata::FrameSuccess) {
      status = into.bgr.reshape(m.layout.width, m.layout.height) ? m.convert(fb, into.bgr.view())
                                                                  : FrameStatus::Unsupported;
    }
  }
  request->reuse(lc::Request::ReuseBuffers);
  if (const int r = m.camera->queueRequest(request); r != 0) {
    m.lost = true;
    m.last_error = m.name + ": camera lost (queueRequest: " + std::strerror(-r) + ")";
    return FrameStatus::NoDevice;
  }
  if (status == FrameStatus::BadFrame) {
    m.health.frame_bad();
    m.last_error = m.name + ": bad frame (sequence " + std::to_string(sequence) + ")";
  }
  if (status != FrameStatus::Ok) return status;
  into.t_us = t_us;
  into.sequence = sequence;
  m.health.frame_ok();
  return FrameStatus::Ok;
}

}  // namespace boothscan::hal
