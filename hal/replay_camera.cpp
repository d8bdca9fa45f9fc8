#include "hal/replay_camera.h"

#include <sys/timerfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <numeric>
#include <utility>

#include "hal/clock.h"

namespace boothscan::hal {

// ---------------------------------------------------------------- source

ReplaySource::ReplaySource(ReplayParams params) : params_(std::move(params)) {}

core::Result<void> ReplaySource::load() {
  if (loaded_ && !lost_) return {};
  if (lost_ && open_streams_ > 0)
    return core::fail(core::Errc::Device, params_.dir.string() +
                                              ": recording lost; waiting for its other stream to close before reading it again");
  auto rec = core::read_recording(params_.dir);
  if (!rec) return std::unexpected(rec.error());
  loaded_ = true;
  lost_ = false;
  depth_order_.clear();
  color_order_.clear();
  t_first_us_ = lap_us_ = 0;
  recording_ = std::move(*rec);
  const auto& frames = recording_.frames;
  std::vector<int> order(frames.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return frames[a].t_us < frames[b].t_us; });
  for (int i : order) {
    if (!frames[i].depth.empty()) depth_order_.push_back(i);
    if (!frames[i].color.empty()) color_order_.push_back(i);
  }
  if (!order.empty()) {
    t_first_us_ = frames[order.front()].t_us;
    const std::int64_t span = frames[order.back()].t_us - t_first_us_;
    const std::int64_t interval = order.size() > 1 ? span / static_cast<std::int64_t>(order.size() - 1) : 0;
    lap_us_ = span + (interval > 0 ? interval : 33'333);
  }
  return {};
}

std::int64_t ReplaySource::acquire(std::int64_t now_us) noexcept {
  if (running_++ == 0) epoch_us_ = now_us;
  return epoch_us_;
}

void ReplaySource::release() noexcept {
  if (running_ > 0) --running_;
}

std::int64_t ReplaySource::due_us(int frame, std::int64_t lap) const noexcept {
  return epoch_us_ + (recording_.frames[static_cast<std::size_t>(frame)].t_us - t_first_us_) + lap * lap_us_;
}

// ---------------------------------------------------------------- stream

ReplayStream::ReplayStream(std::shared_ptr<ReplaySource> source, bool depth) noexcept
    : source_(std::move(source)), depth_(depth) {}

ReplayStream::~ReplayStream() { close(); }

const std::vector<int>& ReplayStream::order() const noexcept {
  return depth_ ? source_->depth_order() : source_->color_order();
}

core::Result<void> ReplayStream::open() {
  close();
  if (!source_) return core::fail(core::Errc::InvalidInput, "replay: no recording source");
  name_ = source_->params().dir.string();
  if (auto r = source_->load(); !r) return r;
  source_->stream_opened();
  opened_ = true;
  if (order().empty())
    return core::fail(core::Errc::InvalidInput,
                      name_ + ": the recording has no " + (depth_ ? "depth" : "colour") + " frames to replay");
  timer_fd_ = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  if (timer_fd_ < 0) {
    const int err = errno;
    return core::fail(core::Errc::Internal, name_ + ": timerfd_create: " + std::strerror(err));
  }
  stats_ = {};
  last_error_.clear();
  sequence_ = 0;
  return {};
}

core::Result<void> ReplayStream::start() {
  if (timer_fd_ < 0) return core::fail(core::Errc::Device, name_ + ": start() before open()");
  if (started_) return {};
  const std::int64_t now = monotonic_now_us();
  const std::int64_t epoch = source_->acquire(now);
  started_ = true;
  finished_ = false;
  pos_ = 0;
  lap_ = 0;
  // Joining a clock that already runs (the other camera kept playing, or a
  // restart): skip what was due while stopped, as a live camera would.
  if (source_->params().realtime && now > epoch) {
    lap_ = (now - epoch) / source_->lap_us();
    while (pos_ < order().size() && current_due_us() < now) ++pos_;
    if (pos_ == order().size()) {
      pos_ = 0;
      ++lap_;
    }
    if (lap_ > 0 && !source_->params().loop) finished_ = true;
  }
  arm();
  return {};
}

void ReplayStream::stop() noexcept {
  if (!started_) return;
  started_ = false;
  source_->release();
  if (timer_fd_ >= 0) {
    itimerspec off{};
    timerfd_settime(timer_fd_, 0, &off, nullptr);
  }
}

void ReplayStream::close() noexcept {
  stop();
  if (timer_fd_ >= 0) ::close(timer_fd_);
  timer_fd_ = -1;
  if (opened_) source_->stream_closed();
  opened_ = false;
}

void ReplayStream::lose(const core::Error& error) noexcept {
  last_error_ = name_ + ": recording gone (" + error.message + ")";
  source_->mark_lost();
  stop();
}

std::int64_t ReplayStream::current_due_us() const noexcept { return source_->due_us(order()[pos_], lap_); }

void ReplayStream::arm() noexcept {
  itimerspec when{};
  if (!finished_) {
    // Absolute expiry; a time already past fires at once, which is also how
    // the as-fast-as-possible mode stays readable.
    const std::int64_t at = source_->params().realtime ? std::max<std::int64_t>(current_due_us(), 1) : 1;
    when.it_value.tv_sec = at / 1'000'000;
    when.it_value.tv_nsec = (at % 1'000'000) * 1000;
  }
  timerfd_settime(timer_fd_, TFD_TIMER_ABSTIME, &when, nullptr);
}

int ReplayStream::due(std::int64_t now_us, FrameStatus& status) noexcept {
  if (!started_ || timer_fd_ < 0) {
    status = FrameStatus::Unsupported;
    return -1;
  }
  std::uint64_t expirations = 0;
  [[maybe_unused]] const ssize_t n = ::read(timer_fd_, &expirations, sizeof expirations);  // EAGAIN is fine
  if (finished_) {
    status = FrameStatus::Again;
    return -1;
  }
  if (source_->params().realtime && now_us < current_due_us()) {
    arm();
    status = FrameStatus::Again;
    return -1;
  }
  status = FrameStatus::Ok;
  return order()[pos_];
}

void ReplayStream::advance(bool ok, const core::Error* error) noexcept {
  if (ok) {
    ++stats_.frames;
    ++sequence_;
  } else {
    ++stats_.bad_frames;
    if (error != nullptr) last_error_ = error->message;
  }
  if (++pos_ == order().size()) {
    pos_ = 0;
    ++lap_;
    if (!source_->params().loop) finished_ = true;
  }
  arm();
}

// ---------------------------------------------------------------- cameras

namespace {

template <class Frame, class Image, class Load>
FrameStatus replay_read(ReplayStream& stream, Frame& into, Image& image, int need_w, int need_h,
                        Load&& load) noexcept {
  FrameStatus status;
  const int frame = stream.due(monotonic_now_us(), status);
  if (frame < 0) return status;
  // An empty slot would make image_io allocate to fit; the contract is a preallocated one.
  if (image.capacity() < static_cast<std::size_t>(need_w) * static_cast<std::size_t>(need_h))
    return FrameStatus::Unsupported;
  const std::int64_t t_us = stream.current_due_us();
  const std::uint32_t sequence = stream.sequence();
  const core::Result<void> loaded = load(stream.source().recording().frames[static_cast<std::size_t>(frame)].index);
  if (!loaded) {
    // One access() on a failure only: a removed recording (or an unmounted
    // disk) is a lost device, a single bad file is a bad frame.
    const auto manifest = stream.source().params().dir / "recording.json";
    if (::access(manifest.c_str(), F_OK) != 0) {
      stream.lose(loaded.error());
      return FrameStatus::NoDevice;
    }
    const bool too_big = loaded.error().code == core::Errc::LimitExceeded;
    stream.advance(false, &loaded.error());
    return too_big ? FrameStatus::Unsupported : FrameStatus::BadFrame;
  }
  into.t_us = t_us;
  into.sequence = sequence;
  stream.advance(true, nullptr);
  return FrameStatus::Ok;
}

}  // namespace

core::Result<void> ReplayDepthCamera::restart() {
  stream_.stop();
  return stream_.start();
}

FrameStatus ReplayDepthCamera::read(core::DepthFrame& into) noexcept {
  const auto& k = stream_.source().recording().depth_intrinsics;
  return replay_read(stream_, into, into.depth_mm, k.width, k.height, [&](int index) {
    return core::load_depth(stream_.source().recording(), index, into.depth_mm);
  });
}

core::Result<void> ReplayColorCamera::restart() {
  stream_.stop();
  return stream_.start();
}

FrameStatus ReplayColorCamera::read(core::ColorFrame& into) noexcept {
  const auto& k = stream_.source().recording().color_intrinsics;
  return replay_read(stream_, into, into.bgr, k.width, k.height, [&](int index) {
    return core::load_color(stream_.source().recording(), index, into.bgr);
  });
}

}  // namespace boothscan::hal
