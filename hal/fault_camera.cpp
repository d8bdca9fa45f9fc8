#include "hal/fault_camera.h"

#include <sys/epoll.h>
#include <sys/stat.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <limits>
#include <type_traits>

#include "hal/clock.h"
#include "hal/pixel_formats.h"

namespace boothscan::hal {

const char* fault_kind_name(FaultKind kind) noexcept {
  switch (kind) {
    case FaultKind::None: return "none";
    case FaultKind::Stop: return "stop";
    case FaultKind::Late: return "late";
    case FaultKind::Truncate: return "truncate";
    case FaultKind::Reorder: return "reorder";
    case FaultKind::Vanish: return "vanish";
  }
  return "unknown";
}

const char* fault_stream_name(FaultStream stream) noexcept {
  return stream == FaultStream::Depth ? "depth" : "color";
}

// ---------------------------------------------------------------- state

FaultState::~FaultState() {
  if (timer_fd_ >= 0) ::close(timer_fd_);
  if (epoll_fd_ >= 0) ::close(epoll_fd_);
}

core::Result<void> FaultState::create_fds(std::string_view name) {
  if (params_.kind == FaultKind::None) phase_ = Phase::Over;
  else if (phase_ == Phase::Counting && delivered_ == 0 && !params_.start_file.empty()) phase_ = Phase::Waiting;
  if (epoll_fd_ >= 0) return {};
  epoll_fd_ = ::epoll_create1(EPOLL_CLOEXEC);
  timer_fd_ = ::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  if (epoll_fd_ < 0 || timer_fd_ < 0) {
    const int err = errno;
    return core::fail(core::Errc::Internal, std::string(name) + ": fault layer: " + std::strerror(err));
  }
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.fd = timer_fd_;
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, timer_fd_, &ev) != 0) {
    const int err = errno;
    return core::fail(core::Errc::Internal, std::string(name) + ": fault layer: epoll_ctl: " + std::strerror(err));
  }
  return {};
}

void FaultState::watch(int inner_fd) noexcept {
  if (inner_fd == watched_ || epoll_fd_ < 0) return;
  if (phase_ == Phase::Active && params_.kind == FaultKind::Late) return;  // held: only the timer wakes
  unwatch();
  if (inner_fd < 0) return;
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.fd = inner_fd;
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, inner_fd, &ev) == 0 || errno == EEXIST) watched_ = inner_fd;
}

void FaultState::unwatch() noexcept {
  if (watched_ >= 0 && epoll_fd_ >= 0) (void)::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, watched_, nullptr);
  watched_ = -1;
}

void FaultState::arm_timer(std::int64_t at_us) noexcept {
  itimerspec when{};
  when.it_value.tv_sec = at_us / 1'000'000;
  when.it_value.tv_nsec = (at_us % 1'000'000) * 1000;
  timerfd_settime(timer_fd_, TFD_TIMER_ABSTIME, &when, nullptr);
}

void FaultState::strike(std::int64_t now_us) noexcept {
  phase_ = Phase::Active;
  const std::int64_t forever = std::numeric_limits<std::int64_t>::max();
  switch (params_.kind) {
    case FaultKind::Stop:
      active_until_us_ = params_.duration_ms > 0 ? now_us + std::int64_t{params_.duration_ms} * 1000 : forever;
      break;
    case FaultKind::Late:
      active_until_us_ = now_us + std::int64_t{params_.delay_ms} * 1000;
      unwatch();  // the inner camera no longer wakes the caller; the timer will
      arm_timer(active_until_us_);
      break;
    case FaultKind::Truncate:
    case FaultKind::Reorder: affected_left_ = params_.frames; break;
    case FaultKind::Vanish:
      vanish_pending_ = true;
      active_until_us_ = params_.duration_ms > 0 ? now_us + std::int64_t{params_.duration_ms} * 1000 : forever;
      break;
    case FaultKind::None: phase_ = Phase::Over; break;
  }
}

bool FaultState::hold(std::int64_t now_us) noexcept {
  std::uint64_t expirations = 0;
  if (timer_fd_ >= 0) (void)!::read(timer_fd_, &expirations, sizeof expirations);  // EAGAIN is fine
  if (phase_ == Phase::Waiting) {
    struct stat st {};
    if (::stat(params_.start_file.c_str(), &st) == 0) {
      phase_ = Phase::Counting;
      delivered_ = 0;
    }
  }
  if (phase_ == Phase::Counting && delivered_ >= params_.after_frames) strike(now_us);
  if (phase_ == Phase::Active && params_.kind == FaultKind::Late) {
    if (now_us < active_until_us_) {
      arm_timer(active_until_us_);  // a spurious wake-up drained it
      return true;
    }
    phase_ = Phase::Over;
  }
  return false;
}

void FaultState::delivered(std::int64_t now_us) noexcept {
  ++delivered_;
  last_delivered_us_ = now_us;
  stall_reported_ = false;
}

bool FaultState::take_affected() noexcept {
  if (phase_ != Phase::Active || affected_left_ <= 0) return false;
  if (--affected_left_ == 0) phase_ = Phase::Over;
  return true;
}

bool FaultState::stopping(std::int64_t now_us) noexcept {
  if (phase_ != Phase::Active || params_.kind != FaultKind::Stop) return false;
  if (now_us < active_until_us_) return true;
  phase_ = Phase::Over;
  return false;
}

bool FaultState::vanishing() noexcept {
  if (!vanish_pending_) return false;
  vanish_pending_ = false;
  dead = true;
  return true;
}

bool FaultState::gone(std::int64_t now_us) const noexcept {
  return phase_ == Phase::Active && params_.kind == FaultKind::Vanish && !vanish_pending_ &&
         now_us < active_until_us_;
}

FrameStatus FaultState::check_stall(std::int64_t now_us) noexcept {
  if (!stopping(now_us) || stall_reported_) return FrameStatus::Ok;
  if (now_us - last_delivered_us_ < std::int64_t{params_.stall_timeout_ms} * 1000) return FrameStatus::Ok;
  stall_reported_ = true;
  ++stats.stalls;
  return FrameStatus::Timeout;
}

// ---------------------------------------------------------------- camera

template <class Base, class Frame>
FaultCamera<Base, Frame>::FaultCamera(std::unique_ptr<Base> inner, FaultParams params)
    : inner_(std::move(inner)), state_(std::move(params)) {}

template <class Base, class Frame>
core::Result<void> FaultCamera<Base, Frame>::open() {
  if (auto fds = state_.create_fds(inner_->name()); !fds) return fds;
  const std::int64_t now = monotonic_now_us();
  if (state_.gone(now))
    return core::fail(core::Errc::Device, std::string(inner_->name()) +
                                              ": device vanished (fault injection: replay.fault.kind = \"vanish\")");
  state_.unwatch();
  auto opened = inner_->open();
  if (!opened) return opened;
  state_.dead = false;
  state_.watch(inner_->fd());
  return {};
}

template <class Base, class Frame>
core::Result<void> FaultCamera<Base, Frame>::start() {
  auto started = inner_->start();
  if (started) state_.started(monotonic_now_us());
  return started;
}

template <class Base, class Frame>
void FaultCamera<Base, Frame>::close() {
  state_.unwatch();
  inner_->close();
  state_.dead = false;
}

template <class Base, class Frame>
core::Result<void> FaultCamera<Base, Frame>::restart() {
  auto restarted = inner_->restart();
  if (restarted) state_.started(monotonic_now_us());
  state_.watch(inner_->fd());
  return restarted;
}

template <class Base, class Frame>
FrameStatus FaultCamera<Base, Frame>::check_stall(std::int64_t now_us) noexcept {
  if (inner_->check_stall(now_us) == FrameStatus::Timeout) {
    ++state_.stats.stalls;
    own_error_ = false;
    return FrameStatus::Timeout;
  }
  if (state_.check_stall(now_us) != FrameStatus::Timeout) return FrameStatus::Ok;
  state_.last_error = std::string(inner_->name()) + ": no frame for " + std::to_string(state_.silent_ms(now_us)) +
                      " ms (fault injection: replay.fault.kind = \"stop\")";
  own_error_ = true;
  return FrameStatus::Timeout;
}

template <class Base, class Frame>
CameraStats FaultCamera<Base, Frame>::stats() const noexcept {
  CameraStats s = state_.stats;
  s.dropped += inner_->stats().dropped;
  return s;
}

template <class Base, class Frame>
std::string_view FaultCamera<Base, Frame>::last_error() const noexcept {
  return own_error_ ? std::string_view(state_.last_error) : inner_->last_error();
}

template <class Base, class Frame>
FrameStatus FaultCamera<Base, Frame>::truncate(Frame& into) noexcept {
  auto& image = [&]() -> auto& {
    if constexpr (std::is_same_v<Frame, core::DepthFrame>) return into.depth_mm;
    else return into.bgr;
  }();
  using Pixel = std::remove_reference_t<decltype(*image.data())>;
  const int w = image.width(), h = image.height();
  const std::size_t need = static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * sizeof(Pixel);
  state_.bytes.resize(need);  // grows once; test-only layer
  std::memcpy(state_.bytes.data(), image.data(), need);
  const std::size_t used = need * static_cast<std::size_t>(state_.params().keep_percent) / 100;
  const FrameLayout layout{w, h, static_cast<std::ptrdiff_t>(w * sizeof(Pixel))};
  const std::span<const std::uint8_t> buffer(state_.bytes.data(), used);
  FrameStatus status;
  if constexpr (std::is_same_v<Frame, core::DepthFrame>)
    status = convert_depth(DepthFormat::Z16, buffer, layout, DepthScale{}, image.view());
  else
    status = convert_color(ColorPixelFormat::Bgr3, buffer, layout, image.view());
  if (status == FrameStatus::BadFrame) {
    ++state_.stats.bad_frames;
    state_.last_error = std::string(inner_->name()) + ": bad frame: truncated buffer (" + std::to_string(used) +
                        " of " + std::to_string(need) + " bytes; fault injection: replay.fault.kind = \"truncate\")";
    own_error_ = true;
  } else if (status == FrameStatus::Ok) {
    ++state_.stats.frames;  // the converter took a short buffer: a hal bug a test will see
  }
  return status;
}

template <class Base, class Frame>
FrameStatus FaultCamera<Base, Frame>::read(Frame& into) noexcept {
  if (state_.dead) return FrameStatus::Unsupported;
  const std::int64_t now = monotonic_now_us();
  if (state_.hold(now)) return FrameStatus::Again;
  state_.watch(inner_->fd());
  if (state_.vanishing()) {
    inner_->stop();
    state_.last_error = std::string(inner_->name()) + ": device vanished (fault injection: replay.fault.kind = \"vanish\")";
    own_error_ = true;
    return FrameStatus::NoDevice;
  }
  const FrameStatus st = inner_->read(into);
  if (st != FrameStatus::Ok) {
    if (st == FrameStatus::BadFrame) ++state_.stats.bad_frames;
    if (st != FrameStatus::Again) own_error_ = false;
    return st;
  }
  if (state_.stopping(now)) {
    ++state_.stats.dropped;
    return FrameStatus::Again;
  }
  const FaultKind kind = state_.params().kind;
  if (kind == FaultKind::Truncate && state_.take_affected()) return truncate(into);
  if (kind == FaultKind::Reorder && state_.last_t_us != 0 && state_.take_affected()) {
    into.t_us = state_.last_t_us - state_.period_us;
  } else if (state_.last_t_us != 0 && into.t_us > state_.last_t_us) {
    state_.period_us = into.t_us - state_.last_t_us;
  }
  state_.last_t_us = into.t_us;
  state_.delivered(now);
  ++state_.stats.frames;
  return FrameStatus::Ok;
}

template class FaultCamera<DepthCamera, core::DepthFrame>;
template class FaultCamera<ColorCamera, core::ColorFrame>;

}  // namespace boothscan::hal
