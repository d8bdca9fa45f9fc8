#include "daemon/daemon.h"

#include <sys/epoll.h>
#include <sys/resource.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <optional>

#include "config/load.h"
#include "config/print.h"
#include "core/parallel.h"
#include "core/recording.h"
#include "daemon/background.h"
#include "daemon/camera_setup.h"
#include "daemon/control_protocol.h"
#include "daemon/control_server.h"
#include "daemon/frame_ring.h"
#include "daemon/log.h"
#include "daemon/notify.h"
#include "daemon/scan_hook.h"
#include "daemon/scan_store.h"
#include "daemon/state.h"
#include "daemon/store_fault_hook.h"
#include "daemon/worker.h"
#include "hal/camera_factory.h"
#include "hal/clock.h"
#include "hal/frame_pairing.h"
#include "hal/gpio_button.h"
#include "hal/gpio_led.h"
#include "hal/stream_monitor.h"

namespace boothscan::daemon {
namespace {

constexpr Log kMain{"boothscand"};
constexpr Log kCamera{"camera"};
constexpr Log kStore{"store"};
constexpr Log kTrigger{"trigger"};
constexpr Log kWorker{"worker"};
constexpr Log kControl{"control"};
constexpr Log kConfig{"config"};
constexpr Log kCalibrate{"calibrate"};
constexpr Log kHook{"hook"};

constexpr std::int64_t kTickUs = 100'000;        // housekeeping: countdown, stalls, reopen, LED, hooks
constexpr std::int64_t kCalibrateTimeoutUs = 10'000'000;
constexpr std::int64_t kAbandonAfterCancelUs = 5'000'000;  // a cancelled run() that does not return

std::string errno_text(const char* what) { return std::string(what) + ": " + std::strerror(errno); }

std::string backend_text(config::Backend b) { return std::string(config::backend_name(b)); }

// Intrinsics and registration of a scan: a replayed recording carries its
// own (config's fx = 0 means "unset"); live cameras take config's.
core::Result<ScanSetup> scan_setup(const config::Config& config) {
  ScanSetup s;
  const auto& d = config.camera.depth;
  const auto& c = config.camera.color;
  s.depth_backend = backend_text(d.backend);
  s.color_backend = backend_text(c.backend);
  s.depth_device = d.backend == config::Backend::Replay ? config.replay.recording.string() : d.device;
  s.color_device = c.backend == config::Backend::Replay ? config.replay.recording.string() : c.device;
  s.depth_intrinsics = d.intrinsics;
  s.color_intrinsics = c.intrinsics;
  s.registration = config.registration;
  if (d.backend == config::Backend::Replay || c.backend == config::Backend::Replay) {
    auto rec = core::read_recording(config.replay.recording);
    if (!rec) return std::unexpected(rec.error());
    if (d.backend == config::Backend::Replay && !(d.intrinsics.fx > 0)) s.depth_intrinsics = rec->depth_intrinsics;
    if (c.backend == config::Backend::Replay && !(c.intrinsics.fx > 0)) s.color_intrinsics = rec->color_intrinsics;
    s.registration = rec->registration;
  }
  return s;
}

std::int64_t wall_now_s() {
  return std::chrono::duration_cast<std::chrono::seconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

long rss_kib() {
  struct rusage ru {};
  return ::getrusage(RUSAGE_SELF, &ru) == 0 ? ru.ru_maxrss : -1;
}

}  // namespace

// ======================================================================== Impl

struct Daemon::Impl final : ControlHandler {
  // ---- modules, in bring-up order (destroyed in reverse)
  config::Config config;
  DaemonOptions options;
  std::string config_digest;
  std::unique_ptr<Storage> storage;
  ScanSetup setup;
  hal::Cameras cameras;
  std::unique_ptr<hal::Button> button;
  std::unique_ptr<hal::Led> led;
  std::unique_ptr<FrameRing> ring;
  std::unique_ptr<hal::FramePairer> pairer;
  std::unique_ptr<Background> background;
  std::unique_ptr<Worker> worker;
  std::unique_ptr<ControlServer> control;
  std::unique_ptr<Notifier> notifier;
  int epoll_fd = -1, signal_fd = -1, watchdog_fd = -1, tick_fd = -1;
  sigset_t old_mask{};
  bool mask_set = false;

  // ---- loop state
  State state = State::Starting;
  std::string detail;           // why degraded / what runs
  bool depth_ok = false, color_ok = false;  // streaming
  std::int64_t next_reopen_us = 0;
  OnceLog depth_error_once, color_error_once, button_error_once;
  core::DepthFrame discard_depth;  // a frame read with no free slot lands here and is dropped
  core::ColorFrame discard_color;
  std::uint64_t dropped_no_slot = 0;
  // Fault episodes per stream (late, out of order, bad, stalled, lost), for
  // the log, status and the check of each capture against its time window.
  hal::StreamMonitor depth_health, color_health;
  std::int64_t started_us = 0;

  // The trigger being served (countdown, post frames, worker).
  struct Pending {
    bool active = false;
    std::string id;
    ClientId waiter = 0;
    std::chrono::system_clock::time_point time;
    std::int64_t trigger_us = 0;
    int countdown_left = 0;
    std::int64_t next_count_us = 0;
    std::uint64_t freeze_at_pairs = 0;  // post frames: freeze once ring.pairs_total() reaches this
    bool waiting_post = false;
    bool submitted = false;
    const char* source = "";
  } pending;
  std::optional<core::ReconstructParams> new_params;
  ProtocolError failed_at_once;  // the last finish_pending_error(), for trigger()'s own answer

  // Calibration.
  ClientId calibrate_waiter = 0;
  std::int64_t calibrate_start_us = 0, calibrate_first_t_us = 0, calibrate_last_t_us = 0;
  bool calibrating = false;

  // Stored scans (cached: status must not scan the directory).
  long long scans = 0;
  std::string last_scan;
  struct Failure {
    std::string scan, error, message;
    std::int64_t at_us = 0;
  } last_failure;
  std::vector<HookProcess> hooks;

  // Stopping.
  bool stopping = false, done = false;
  int exit_code = kDaemonExitOk;
  std::int64_t stop_deadline_us = 0, cancel_sent_us = 0;
  bool abandon = false;

  ~Impl() override;

  // ---- bring-up
  core::Result<void> bring_up();
  core::Result<void> open_cameras(bool first);
  core::Result<void> add_fd(int fd);
  void del_fd(int fd);

  // ---- loop
  int loop();
  void on_signal();
  void on_depth();
  void on_color();
  void on_button();
  void on_worker();
  void on_tick();
  void drain_pairs();
  void camera_lost(bool depth, std::string_view why);
  void report_health(bool depth);
  void fail_capture(const std::string& why);
  void set_state(State s, std::string why = {});
  void update_led();
  std::string status_text() const;

  // ---- triggers
  std::optional<ProtocolError> trigger(const char* source, ClientId waiter, std::string* id_out);
  void freeze_and_submit();
  void finish_pending_error(ErrorCode code, const std::string& message);
  void begin_stop(const char* why);
  void reload();

  // ---- control
  std::optional<std::string> on_request(const Request& request, const Peer& peer, ClientId client) override;
  void on_disconnect(ClientId client) override;
  void log(int priority, std::string_view message) override {
    log_line(static_cast<Priority>(std::clamp(priority, 3, 7)), "control", message);
  }
  std::string status_json() const;
};

Daemon::Impl::~Impl() {
  // Reverse order of bring-up; members then go in reverse declaration order.
  if (tick_fd >= 0) ::close(tick_fd);
  if (watchdog_fd >= 0) ::close(watchdog_fd);
  if (signal_fd >= 0) ::close(signal_fd);
  if (epoll_fd >= 0) ::close(epoll_fd);
  control.reset();
  worker.reset();
  if (led) {
    led->stop();
    led->close();
  }
  if (button) {
    button->stop();
    button->close();
  }
  if (cameras.color) cameras.color->close();
  if (cameras.depth) cameras.depth->close();
  if (mask_set) ::sigprocmask(SIG_SETMASK, &old_mask, nullptr);
}

core::Result<void> Daemon::Impl::add_fd(int fd) {
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.fd = fd;
  if (::epoll_ctl(epoll_fd, EPOLL_CTL_ADD, fd, &ev) != 0) return core::fail(core::Errc::Io, errno_text("epoll_ctl"));
  return {};
}

void Daemon::Impl::del_fd(int fd) {
  if (fd >= 0) (void)::epoll_ctl(epoll_fd, EPOLL_CTL_DEL, fd, nullptr);
}

core::Result<void> Daemon::Impl::open_cameras(bool first) {
  auto bring = [&](hal::Camera& cam, bool& ok, OnceLog& once, const char* what) -> core::Result<void> {
    if (ok) return {};
    auto opened = cam.open();
    if (opened) opened = cam.start();
    if (!opened) {
      if (once.first(opened.error().message)) kCamera.err("%s: %s", what, opened.error().message.c_str());
      cam.close();
      return std::unexpected(opened.error());
    }
    if (auto added = add_fd(cam.fd()); !added) return added;
    ok = true;
    once.reset();
    (&cam == cameras.depth.get() ? depth_health : color_health).started(hal::monotonic_now_us());
    kCamera.info("%s: %.*s streaming", what, static_cast<int>(cam.name().size()), cam.name().data());
    return {};
  };
  auto d = bring(*cameras.depth, depth_ok, depth_error_once, "depth");
  auto c = bring(*cameras.color, color_ok, color_error_once, "colour");
  (void)first;
  if (!d) return d;
  return c;
}

core::Result<void> Daemon::Impl::bring_up() {
  started_us = hal::monotonic_now_us();
  set_log_level(config.logging.level);
  config_digest = config::config_digest(config);
  kMain.info("boothscan %s starting (config %s, digest %s)", BOOTHSCAN_VERSION, options.config_path.c_str(),
             config_digest.c_str());
  notifier = std::make_unique<Notifier>(config.daemon.watchdog);

  // storage
  auto faults = store_faults_from_env();
  if (!faults) return core::fail(faults.error().code, "store: " + faults.error().message);
  if (*faults) kStore.warning("%s is set: storage faults are injected (a test run)", kStoreFaultEnv);
  auto st = Storage::open(config.storage, std::move(*faults));
  if (!st) return core::fail(st.error().code, "store: " + st.error().message);
  storage = std::move(*st);
  kStore.info("%s", storage->recovery_summary().c_str());
  if (auto list = storage->list_complete()) {
    scans = static_cast<long long>(list->size());
    if (!list->empty()) last_scan = list->back().id;
  }

  // cameras
  auto ss = scan_setup(config);
  if (!ss) return core::fail(ss.error().code, "camera: " + ss.error().message);
  setup = std::move(*ss);
  auto cams = hal::make_cameras(camera_setup(config));
  if (!cams) return core::fail(cams.error().code, "camera: " + cams.error().message);
  cameras = std::move(*cams);

  // The loop's fds first, so cameras can register theirs.
  epoll_fd = ::epoll_create1(EPOLL_CLOEXEC);
  if (epoll_fd < 0) return core::fail(core::Errc::Io, errno_text("epoll_create1"));
  sigset_t mask;
  sigemptyset(&mask);
  for (int sig : {SIGTERM, SIGINT, SIGHUP, SIGUSR1}) sigaddset(&mask, sig);
  if (::sigprocmask(SIG_BLOCK, &mask, &old_mask) != 0) return core::fail(core::Errc::Io, errno_text("sigprocmask"));
  mask_set = true;
  signal_fd = ::signalfd(-1, &mask, SFD_CLOEXEC | SFD_NONBLOCK);
  if (signal_fd < 0) return core::fail(core::Errc::Io, errno_text("signalfd"));
  if (auto r = add_fd(signal_fd); !r) return r;

  if (auto opened = open_cameras(true); !opened) {
    if (config.daemon.exit_on_device_error)
      return core::fail(core::Errc::Device, "camera: " + opened.error().message);
    set_state(State::Degraded, "camera: " + opened.error().message);
    next_reopen_us = hal::monotonic_now_us() + std::int64_t{config.daemon.reopen_interval_ms} * 1000;
  }

  // button and LED
  if (auto bp = button_params(config)) {
    button = std::make_unique<hal::GpioButton>(*bp);
    auto b = button->open();
    if (b) b = button->start();
    if (!b) return core::fail(b.error().code, "trigger: button: " + b.error().message);
    if (auto r = add_fd(button->fd()); !r) return r;
    kTrigger.info("button on %s line %s", bp->chip.c_str(), bp->line.c_str());
  }
  if (auto lp = led_params(config)) {
    led = std::make_unique<hal::GpioLed>(*lp);
    auto l = led->open();
    if (l) l = led->start();
    if (!l) return core::fail(l.error().code, "trigger: led: " + l.error().message);
  }

  // ring: sized from the cameras as the scans see them
  FrameRingParams rp;
  rp.ring_frames = config.ring.frames;
  rp.capture_frames = config.ring.capture_frames;
  rp.depth_width = setup.depth_intrinsics.width > 0 ? setup.depth_intrinsics.width : config.camera.depth.width;
  rp.depth_height = setup.depth_intrinsics.height > 0 ? setup.depth_intrinsics.height : config.camera.depth.height;
  rp.color_width = setup.color_intrinsics.width > 0 ? setup.color_intrinsics.width : config.camera.color.width;
  rp.color_height = setup.color_intrinsics.height > 0 ? setup.color_intrinsics.height : config.camera.color.height;
  const hal::PairingParams pp = pairing_params(config);
  rp.staging_frames = pp.capacity * 2 + 1;
  ring = std::make_unique<FrameRing>(rp);
  pairer = std::make_unique<hal::FramePairer>(pp);
  discard_depth.depth_mm.allocate(rp.depth_width, rp.depth_height);
  discard_color.bgr.allocate(rp.color_width, rp.color_height);
  kMain.info("ring: %d pairs + %d capture + %d staging, %dx%d depth, %dx%d colour, %.1f MiB", rp.ring_frames,
             rp.capture_frames, rp.staging_frames, rp.depth_width, rp.depth_height, rp.color_width, rp.color_height,
             static_cast<double>(ring->pixel_bytes()) / (1024.0 * 1024.0));

  // background
  background = std::make_unique<Background>(rp.depth_width, rp.depth_height);
  const auto bg_file = Background::file_in(config.storage.state_dir);
  if (auto loaded = background->load(bg_file); !loaded)
    kCalibrate.warning("%s (scans run without a background until the next calibrate)",
                       loaded.error().message.c_str());
  else if (*loaded)
    kCalibrate.info("background loaded from %s", bg_file.c_str());

  // worker
  core::set_worker_threads(config.daemon.reconstruct_threads);
  auto w = Worker::start(config.core.limits, reconstruct_params(config), setup, config.ring.capture_frames, *storage);
  if (!w) return std::unexpected(w.error());
  worker = std::move(*w);
  if (auto r = add_fd(worker->event_fd()); !r) return r;

  // control server: systemd's socket if it passed one
  ControlServerParams cp;
  cp.socket = config.control.socket;
  cp.group = config.control.group;
  cp.mode = config.control.mode;
  cp.max_clients = config.control.max_clients;
  cp.max_line_bytes = config.control.max_line_bytes;
  cp.idle_timeout_ms = config.control.idle_timeout_ms;
  const int passed = sd_listen_fds(1);
  core::Result<std::unique_ptr<ControlServer>> server =
      passed >= 1 ? ControlServer::adopt(SD_LISTEN_FDS_START, cp, *this) : ControlServer::listen(cp, *this);
  if (!server) return core::fail(server.error().code, "control: " + server.error().message);
  control = std::move(*server);
  if (auto r = control->add_to(epoll_fd); !r) return r;
  kControl.info("listening on %s%s", passed >= 1 ? "the socket passed by systemd " : "",
                control->path().c_str());

  // timers
  tick_fd = ::timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC | TFD_NONBLOCK);
  if (tick_fd < 0) return core::fail(core::Errc::Io, errno_text("timerfd_create"));
  itimerspec tick{{0, kTickUs * 1000}, {0, kTickUs * 1000}};
  ::timerfd_settime(tick_fd, 0, &tick, nullptr);
  if (auto r = add_fd(tick_fd); !r) return r;
  if (const std::int64_t wd = notifier->watchdog_interval_us(); wd > 0) {
    watchdog_fd = ::timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC | TFD_NONBLOCK);
    if (watchdog_fd < 0) return core::fail(core::Errc::Io, errno_text("timerfd_create"));
    const timespec every{static_cast<time_t>(wd / 1'000'000), static_cast<long>((wd % 1'000'000) * 1000)};
    itimerspec spec{every, every};
    ::timerfd_settime(watchdog_fd, 0, &spec, nullptr);
    if (auto r = add_fd(watchdog_fd); !r) return r;
    kMain.info("watchdog every %lld ms", static_cast<long long>(wd / 1000));
  }
  hooks.reserve(8);

  if (state == State::Starting) set_state(State::Ready);
  notifier->ready();
  kMain.info("%s; max RSS %ld KiB", std::string(state_name(state)).c_str(), rss_kib());
  return {};
}

// ======================================================================== state

std::string Daemon::Impl::status_text() const {
  std::string s(state_name(state));
  if (!detail.empty()) s += ": " + detail;
  return s;
}

void Daemon::Impl::set_state(State s, std::string why) {
  if (s == state && why == detail) return;
  state = s;
  detail = std::move(why);
  if (notifier) notifier->status(status_text());
  update_led();
}

void Daemon::Impl::update_led() {
  if (!led) return;
  hal::LedPattern p = hal::LedPattern::Off;
  if (state == State::Ready) p = hal::LedPattern::Ready;
  else if (state_is_busy(state)) p = hal::LedPattern::Busy;
  else if (state == State::Degraded) p = hal::LedPattern::Error;
  const std::int64_t now = hal::monotonic_now_us();
  led->set(p, now);
  led->update(now);
}

// ======================================================================== loop

int Daemon::Impl::loop() {
  epoll_event events[16];
  // Frames queued during bring-up are old by now, not late.
  depth_health.started(hal::monotonic_now_us());
  color_health.started(hal::monotonic_now_us());
  while (!done) {
    const int n = ::epoll_wait(epoll_fd, events, 16, -1);
    if (n < 0) {
      if (errno == EINTR) continue;
      kMain.err("epoll_wait: %s", std::strerror(errno));
      return kDaemonExitFailure;
    }
    for (int i = 0; i < n && !done; ++i) {
      const int fd = events[i].data.fd;
      if (fd == signal_fd) on_signal();
      else if (fd == tick_fd) on_tick();
      else if (fd == watchdog_fd) {
        std::uint64_t expirations;
        (void)!::read(watchdog_fd, &expirations, sizeof expirations);
        notifier->watchdog();
      } else if (fd == worker->event_fd()) on_worker();
      else if (depth_ok && fd == cameras.depth->fd()) on_depth();
      else if (color_ok && fd == cameras.color->fd()) on_color();
      else if (button && fd == button->fd()) on_button();
      else if (control && control->owns(fd)) control->handle(fd, events[i].events);
    }
  }
  return exit_code;
}

void Daemon::Impl::on_signal() {
  signalfd_siginfo info;
  while (::read(signal_fd, &info, sizeof info) == sizeof info) {
    switch (info.ssi_signo) {
      case SIGTERM:
      case SIGINT: begin_stop(info.ssi_signo == SIGTERM ? "SIGTERM" : "SIGINT"); break;
      case SIGHUP: reload(); break;
      case SIGUSR1:
        if (!config.trigger.signal_usr1) {
          kTrigger.info("SIGUSR1 ignored (trigger.signal_usr1 = false)");
        } else if (auto err = trigger("SIGUSR1", 0, nullptr)) {
          kTrigger.notice("SIGUSR1: %s", err->message.c_str());
        }
        break;
      default: break;
    }
  }
}

void Daemon::Impl::drain_pairs() {
  for (hal::PairEvent e = pairer->next(); e.kind != hal::PairEvent::Kind::None; e = pairer->next()) {
    switch (e.kind) {
      case hal::PairEvent::Kind::Pair:
        if (calibrating && background->collecting()) {
          if (calibrate_first_t_us == 0) calibrate_first_t_us = e.depth_t_us;
          calibrate_last_t_us = e.depth_t_us;
          if (background->add(ring->depth(e.depth_slot).depth_mm.view())) {
            calibrating = false;
            const int frames = background->frames_used() > 0 ? background->frames_used() : 0;
            (void)frames;
            auto saved = background->finish(Background::file_in(config.storage.state_dir), wall_now_s());
            set_state(depth_ok && color_ok ? State::Ready : State::Degraded, depth_ok && color_ok ? "" : detail);
            if (!saved) {
              kCalibrate.err("%s", saved.error().message.c_str());
              if (calibrate_waiter)
                control->reply(calibrate_waiter, error_response(error_code_for(saved.error().code), saved.error().message));
            } else {
              const auto view = background->view();
              long valid = 0;
              for (int y = 0; y < view.height; ++y)
                for (int x = 0; x < view.width; ++x) valid += view.at(x, y) != 0;
              CalibrationInfo ci;
              ci.frames = background->frames_used();
              ci.duration_s = static_cast<double>(calibrate_last_t_us - calibrate_first_t_us) / 1e6;
              ci.path = Background::file_in(config.storage.state_dir).string();
              ci.valid_fraction = static_cast<double>(valid) / std::max(1, view.width * view.height);
              kCalibrate.info("background of %d frames (%.2f s) saved to %s, %.0f%% of pixels with depth", ci.frames,
                              ci.duration_s, ci.path.c_str(), ci.valid_fraction * 100);
              if (calibrate_waiter) control->reply(calibrate_waiter, calibrate_response(ci));
            }
            calibrate_waiter = 0;
          }
        }
        ring->push_pair(e.depth_slot, e.color_slot);
        break;
      case hal::PairEvent::Kind::UnmatchedDepth: ring->release_depth(e.depth_slot); break;
      case hal::PairEvent::Kind::UnmatchedColor: ring->release_color(e.color_slot); break;
      case hal::PairEvent::Kind::None: break;
    }
  }
  if (pending.active && pending.waiting_post && ring->pairs_total() >= pending.freeze_at_pairs) freeze_and_submit();
}

void Daemon::Impl::on_depth() {
  const int slot = ring->acquire_depth();
  if (slot < 0) {
    // Every slot is held (the staging count makes this unreachable): the
    // frame must still be read, or the fd stays readable and the loop spins.
    ++dropped_no_slot;
    (void)cameras.depth->read(discard_depth);
    return;
  }
  auto& frame = ring->depth(slot);
  const hal::FrameStatus st = cameras.depth->read(frame);
  const std::int64_t now = hal::monotonic_now_us();
  if (st == hal::FrameStatus::Ok) {
    // The pairer needs each stream in time order: a frame stamped before its
    // predecessor is dropped (and reported), never paired.
    if (depth_health.frame(frame.t_us, now) == hal::StreamMonitor::Verdict::Reject) {
      ring->release_depth(slot);
    } else {
      pairer->add_depth(slot, frame.t_us);
      drain_pairs();
    }
    report_health(true);
    return;
  }
  ring->release_depth(slot);
  if (st == hal::FrameStatus::BadFrame) depth_health.bad_frame(now);
  if (st == hal::FrameStatus::NoDevice || st == hal::FrameStatus::Unsupported) {
    camera_lost(true, cameras.depth->last_error());
  } else if (st == hal::FrameStatus::BadFrame) {
    if (depth_error_once.first(cameras.depth->last_error()))
      kCamera.warning("depth: %.*s", static_cast<int>(cameras.depth->last_error().size()),
                      cameras.depth->last_error().data());
    report_health(true);
  }
}

void Daemon::Impl::on_color() {
  const int slot = ring->acquire_color();
  if (slot < 0) {
    ++dropped_no_slot;
    (void)cameras.color->read(discard_color);
    return;
  }
  auto& frame = ring->color(slot);
  const hal::FrameStatus st = cameras.color->read(frame);
  const std::int64_t now = hal::monotonic_now_us();
  if (st == hal::FrameStatus::Ok) {
    if (color_health.frame(frame.t_us, now) == hal::StreamMonitor::Verdict::Reject) {
      ring->release_color(slot);
    } else {
      pairer->add_color(slot, frame.t_us);
      drain_pairs();
    }
    report_health(false);
    return;
  }
  ring->release_color(slot);
  if (st == hal::FrameStatus::BadFrame) color_health.bad_frame(now);
  if (st == hal::FrameStatus::NoDevice || st == hal::FrameStatus::Unsupported) {
    camera_lost(false, cameras.color->last_error());
  } else if (st == hal::FrameStatus::BadFrame) {
    if (color_error_once.first(cameras.color->last_error()))
      kCamera.warning("colour: %.*s", static_cast<int>(cameras.color->last_error().size()),
                      cameras.color->last_error().data());
    report_health(false);
  }
}

void Daemon::Impl::camera_lost(bool depth, std::string_view why) {
  hal::Camera& cam = depth ? static_cast<hal::Camera&>(*cameras.depth) : *cameras.color;
  bool& ok = depth ? depth_ok : color_ok;
  OnceLog& once = depth ? depth_error_once : color_error_once;
  std::string reason = std::string(depth ? "depth" : "colour") + ": " +
                       (why.empty() ? std::string("device lost") : std::string(why));
  if (once.first(reason)) kCamera.err("%s", reason.c_str());
  (depth ? depth_health : color_health).lost(hal::monotonic_now_us());
  report_health(depth);
  del_fd(cam.fd());
  cam.close();
  ok = false;
  // Pending frames of both streams go back to the pool; the ring's pairs
  // stay (a capture of the last seconds before the loss is still valid).
  pairer->flush();
  drain_pairs();
  pairer->clear();
  // A capture between its trigger and its freeze cannot be completed from
  // the frames before the loss: it fails, with its record.
  if (pending.active && !pending.submitted) fail_capture(reason);
  if (config.daemon.exit_on_device_error) {
    kMain.err("exiting for a restart (daemon.exit_on_device_error)");
    exit_code = kDaemonExitDevice;
    begin_stop("device error");
    return;
  }
  next_reopen_us = hal::monotonic_now_us() + std::int64_t{config.daemon.reopen_interval_ms} * 1000;
  if (!state_is_busy(state) && state != State::Stopping) set_state(State::Degraded, reason);
  else detail = reason;
}

void Daemon::Impl::report_health(bool depth) {
  hal::StreamMonitor& m = depth ? depth_health : color_health;
  const std::string_view name = depth ? cameras.depth->name() : cameras.color->name();
  const char* what = depth ? "depth" : "colour";
  if (const std::uint32_t fresh = m.take_new())
    kCamera.warning("%s (%.*s): camera fault: %s", what, static_cast<int>(name.size()), name.data(),
                    m.describe(fresh).c_str());
  if (m.take_ended())
    kCamera.notice("%s (%.*s): recovered from a camera fault (%s)", what, static_cast<int>(name.size()), name.data(),
                   m.describe(m.faults_since(0)).c_str());
}

void Daemon::Impl::fail_capture(const std::string& why) {
  const core::Error error{core::Errc::Device, "scan " + pending.id + " failed: " + why};
  if (auto recorded = storage->store().record_failure(pending.id, error); !recorded)
    kStore.err("%s", recorded.error().message.c_str());
  last_failure = {pending.id, error_code_name(ErrorCode::ScanFailed), error.message, hal::monotonic_now_us()};
  finish_pending_error(ErrorCode::ScanFailed, error.message);
}

void Daemon::Impl::on_button() {
  const hal::ButtonRead r = button->read();
  if (r.status == hal::FrameStatus::NoDevice) {
    if (button_error_once.first(button->last_error()))
      kTrigger.err("button: %.*s", static_cast<int>(button->last_error().size()), button->last_error().data());
    del_fd(button->fd());
    return;
  }
  if (r.presses > 0) {
    if (auto err = trigger("button", 0, nullptr)) kTrigger.notice("button: %s", err->message.c_str());
  }
}

void Daemon::Impl::on_tick() {
  std::uint64_t expirations;
  (void)!::read(tick_fd, &expirations, sizeof expirations);
  const std::int64_t now = hal::monotonic_now_us();

  // countdown
  if (pending.active && pending.countdown_left > 0 && now >= pending.next_count_us) {
    --pending.countdown_left;
    if (pending.countdown_left > 0) {
      kTrigger.info("%d", pending.countdown_left);
      pending.next_count_us += 1'000'000;
    } else {
      pending.freeze_at_pairs = ring->pairs_total() + static_cast<std::uint64_t>(config.trigger.post_frames);
      pending.waiting_post = true;
      pending.trigger_us = now;
      drain_pairs();
    }
  }
  // stalls
  if (depth_ok && cameras.depth->check_stall(now) == hal::FrameStatus::Timeout) {
    kCamera.warning("depth: %.*s; restarting", static_cast<int>(cameras.depth->last_error().size()),
                    cameras.depth->last_error().data());
    depth_health.stall(now);
    report_health(true);
    pairer->flush();
    drain_pairs();
    ring->clear();  // pairs from before the stall would make a capture span it
    if (pending.active && !pending.submitted)
      fail_capture("depth: " + std::string(cameras.depth->last_error()));
    if (!cameras.depth->restart()) camera_lost(true, cameras.depth->last_error());
  }
  if (color_ok && cameras.color->check_stall(now) == hal::FrameStatus::Timeout) {
    kCamera.warning("colour: %.*s; restarting", static_cast<int>(cameras.color->last_error().size()),
                    cameras.color->last_error().data());
    color_health.stall(now);
    report_health(false);
    pairer->flush();
    drain_pairs();
    ring->clear();
    if (pending.active && !pending.submitted)
      fail_capture("colour: " + std::string(cameras.color->last_error()));
    if (!cameras.color->restart()) camera_lost(false, cameras.color->last_error());
  }
  // reopen
  if ((!depth_ok || !color_ok) && !stopping && now >= next_reopen_us) {
    next_reopen_us = now + std::int64_t{config.daemon.reopen_interval_ms} * 1000;
    if (open_cameras(false)) {
      kCamera.notice("cameras back");
      ring->clear();  // pairs from before the loss would make a capture span the outage
      if (state == State::Degraded) set_state(State::Ready);
      else detail.clear();
    }
  }
  // calibration that gets no frames
  if (calibrating && now - calibrate_start_us > kCalibrateTimeoutUs) {
    calibrating = false;
    background->cancel();
    const std::string msg = "calibrate: no depth frames within 10 s";
    kCalibrate.err("%s", msg.c_str());
    if (calibrate_waiter) control->reply(calibrate_waiter, error_response(ErrorCode::NotReady, msg));
    calibrate_waiter = 0;
    set_state(depth_ok && color_ok ? State::Ready : State::Degraded, depth_ok && color_ok ? "" : detail);
  }
  // LED
  if (led) led->update(now);
  // hooks
  for (auto it = hooks.begin(); it != hooks.end();) {
    auto r = reap_hook(*it);
    if (!r) {
      kHook.err("%s", r.error().message.c_str());
      it = hooks.erase(it);
    } else if (*r) {
      const bool ok = (*r)->exited && (*r)->exit_code == 0;
      if (ok) kHook.info("finished: %s", (*r)->describe().c_str());
      else kHook.warning("finished: %s", (*r)->describe().c_str());
      it = hooks.erase(it);
    } else {
      ++it;
    }
  }
  // shutdown
  if (stopping) {
    const bool busy = pending.active && pending.submitted;
    if (!busy) {
      done = true;
    } else if (now >= stop_deadline_us && cancel_sent_us == 0) {
      kWorker.warning("scan %s did not finish within daemon.shutdown_grace_ms = %d; cancelling", pending.id.c_str(),
                      config.daemon.shutdown_grace_ms);
      worker->cancel();
      cancel_sent_us = now;
    } else if (cancel_sent_us != 0 && now - cancel_sent_us > kAbandonAfterCancelUs &&
               worker->phase() == Worker::Phase::Reconstructing) {
      // run() cannot be interrupted, and nothing of this scan is on disk yet.
      kWorker.warning("scan %s: reconstruction still running; leaving it (nothing was written)", pending.id.c_str());
      abandon = true;
      done = true;
    }
  }
}

void Daemon::Impl::on_worker() {
  worker->clear_event();
  const Worker::Phase phase = worker->phase();
  if (phase == Worker::Phase::Writing && state == State::Reconstructing)
    set_state(State::Writing, "scan " + pending.id);
  if (phase != Worker::Phase::Done) return;
  auto outcome = worker->take_result();
  if (!outcome) return;
  ring->release_capture();
  const ClientId waiter = pending.waiter;
  const double latency_ms = outcome->ok ? static_cast<double>(outcome->done_us - pending.trigger_us) / 1000.0 : 0;
  pending = {};
  for (const auto& w : outcome->warnings) kStore.warning("%s", w.c_str());
  for (const auto& id : outcome->removed) {
    kStore.info("retention: removed scan %s", id.c_str());
    --scans;
  }
  std::optional<std::string> reply;
  if (outcome->ok) {
    ++scans;
    last_scan = outcome->id;
    kWorker.info("scan %s written to %s: %d vertices, %d faces; reconstruct %.0f ms, write %.0f ms, trigger to scan %.0f ms",
                 outcome->id.c_str(), outcome->path.c_str(), outcome->vertices, outcome->faces,
                 outcome->reconstruct_ms, outcome->write_ms, latency_ms);
    if (!config.storage.on_scan.empty()) {
      auto hook = spawn_hook(config.storage.on_scan, outcome->path.string(), outcome->id);
      if (!hook) kHook.err("%s", hook.error().message.c_str());
      else hooks.push_back(*hook);
    }
    if (waiter) {
      ScanReply info;
      info.id = outcome->id;
      info.path = outcome->path.string();
      if (auto got = storage->get(outcome->id)) info.time = got->time;
      for (std::size_t s = 0; s < core::kStageCount; ++s)
        info.timings_ms.emplace_back(core::stage_name(static_cast<core::Stage>(s)), outcome->timings.ms[s]);
      info.timings_ms.emplace_back("total", outcome->timings.total_ms());
      info.timings_ms.emplace_back("trigger_to_scan", latency_ms);
      info.vertices = outcome->vertices;
      info.faces = outcome->faces;
      reply = capture_done_response(info);
    }
  } else {
    if (outcome->cancelled) kWorker.notice("%s", outcome->error.message.c_str());
    else kWorker.err("scan %s failed: %s", outcome->id.c_str(), outcome->error.message.c_str());
    if (!outcome->cancelled)
      last_failure = {outcome->id, std::string(error_code_name(error_code_for(outcome->error.code))),
                      outcome->error.message, hal::monotonic_now_us()};
    if (waiter) reply = error_response(error_code_for(outcome->error.code), outcome->error.message);
  }
  if (waiter && reply) control->reply(waiter, *reply);
  if (stopping) {
    done = true;
    return;
  }
  if (depth_ok && color_ok) set_state(State::Ready);
  else set_state(State::Degraded, detail);
}

// ======================================================================== triggers

std::optional<ProtocolError> Daemon::Impl::trigger(const char* source, ClientId waiter, std::string* id_out) {
  if (stopping) return ProtocolError{ErrorCode::ShuttingDown, "the daemon is stopping"};
  if (state_is_busy(state)) {
    std::string what = calibrating ? "calibrating the background"
                                   : std::string(state_name(state)) + " scan " + pending.id;
    return ProtocolError{ErrorCode::Busy, "busy: " + what + "; try again when it is done"};
  }
  if (!depth_ok || !color_ok) return ProtocolError{ErrorCode::NotReady, "not ready: " + (detail.empty() ? std::string(state_name(state)) : detail)};
  for (const bool d : {true, false}) {
    const hal::StreamMonitor& m = d ? depth_health : color_health;
    // A stream that stalled or was lost must deliver recover_frames frames in a row first.
    if (const std::uint32_t stalled = m.faults() & (hal::kFaultStall | hal::kFaultLost))
      return ProtocolError{ErrorCode::NotReady, std::string("not ready: ") + (d ? "depth" : "colour") +
                                                    ": recovering from a camera fault (" + m.describe(stalled) + ")"};
  }
  if (ring->pairs() == 0) return ProtocolError{ErrorCode::NotReady, "not ready: no frame pairs received yet"};
  auto id = storage->new_id();
  if (!id) return ProtocolError{error_code_for(id.error().code), id.error().message};
  pending = {};
  pending.active = true;
  pending.id = *id;
  pending.waiter = waiter;
  pending.time = std::chrono::system_clock::now();
  pending.trigger_us = hal::monotonic_now_us();
  pending.source = source;
  if (id_out) *id_out = *id;
  kTrigger.info("%s: scan %s", source, pending.id.c_str());
  set_state(State::Capturing, "scan " + pending.id);
  if (config.trigger.countdown_s > 0) {
    pending.countdown_left = config.trigger.countdown_s;
    pending.next_count_us = pending.trigger_us + 1'000'000;
    kTrigger.info("%d", pending.countdown_left);
    return std::nullopt;
  }
  pending.freeze_at_pairs = ring->pairs_total() + static_cast<std::uint64_t>(config.trigger.post_frames);
  pending.waiting_post = true;
  if (config.trigger.post_frames == 0) {
    // A capture that fails at once is answered here: a reply to the client
    // whose request is being handled cannot be deferred (control_server.h).
    pending.waiter = 0;
    freeze_and_submit();
    if (!pending.active) return failed_at_once;
    pending.waiter = waiter;
  }
  return std::nullopt;
}

void Daemon::Impl::freeze_and_submit() {
  pending.waiting_post = false;
  const Capture* capture = ring->freeze(config.ring.capture_frames, config.trigger.post_frames);
  if (!capture) {
    finish_pending_error(ErrorCode::NotReady, "not ready: too few frame pairs in the ring for a capture");
    return;
  }
  // The capture against the camera faults of the time its frames cover: a
  // stream that stalled or was lost meanwhile (or a newest pair too old to
  // show the trigger) fails the scan with its record; late, dropped or
  // corrupt frames around it are written as warnings into scan.json.
  const int last = capture->size() - 1;
  const std::int64_t first_us = std::min(capture->depth(0).t_us, capture->color(0).t_us);
  const std::int64_t newest_us = std::max(capture->depth(last).t_us, capture->color(last).t_us);
  const std::int64_t now = hal::monotonic_now_us();
  // A stall or loss breaks the capture when its frames reach back to it;
  // frames all taken after the stream came back are whole.
  constexpr std::uint32_t kBroken = hal::kFaultStall | hal::kFaultLost;
  const bool broken = depth_health.break_since(first_us) || color_health.break_since(first_us);
  const std::uint32_t depth_faults = depth_health.faults_since(first_us) & (broken ? ~0u : ~kBroken);
  const std::uint32_t color_faults = color_health.faults_since(first_us) & (broken ? ~0u : ~kBroken);
  std::vector<std::string> warnings;
  if (depth_faults) warnings.push_back("depth (" + std::string(cameras.depth->name()) + "): " + depth_health.describe(depth_faults));
  if (color_faults) warnings.push_back("colour (" + std::string(cameras.color->name()) + "): " + color_health.describe(color_faults));
  // A newest pair older than ring.max_age_ms cannot show the moment of the
  // trigger (a stream stopped or fell behind); one older than warn_age_ms is
  // written with a warning (late frames not yet arrived, a stall not yet
  // timed out).
  const std::int64_t warn_age_us = std::int64_t{config.ring.warn_age_ms} * 1000;
  const std::int64_t max_age_us = std::int64_t{config.ring.max_age_ms} * 1000;
  if (now - newest_us > warn_age_us)
    warnings.push_back("the newest frame pair is " + std::to_string((now - newest_us) / 1000) +
                       " ms old at the capture (a stream held up or stopped)");
  if (broken || now - newest_us > max_age_us) {
    ring->release_capture();
    std::string why = "the capture overlapped a camera fault: ";
    for (std::size_t i = 0; i < warnings.size(); ++i) why += (i ? "; " : "") + warnings[i];
    fail_capture(why);
    return;
  }
  for (const auto& w : warnings) kTrigger.warning("scan %s: written with a warning: %s", pending.id.c_str(), w.c_str());
  ScanJob job;
  job.capture_warnings = std::move(warnings);
  job.capture = capture;
  job.background_mm = background->view();
  job.id = pending.id;
  job.trigger_time = pending.time;
  job.trigger_us = pending.trigger_us;
  job.config_digest = config_digest;
  job.new_params = std::move(new_params);
  new_params.reset();
  job.keep_recording = config.storage.keep_recording;
  if (!worker->submit(std::move(job))) {
    ring->release_capture();
    finish_pending_error(ErrorCode::Internal, "internal: the worker still holds the previous scan");
    return;
  }
  pending.submitted = true;
  kTrigger.debug("scan %s: %d pairs frozen, capture frame %d", pending.id.c_str(), capture->size(),
                 capture->capture_index());
  set_state(State::Reconstructing, "scan " + pending.id);
}

void Daemon::Impl::finish_pending_error(ErrorCode code, const std::string& message) {
  kTrigger.warning("scan %s: %s", pending.id.c_str(), message.c_str());
  failed_at_once = ProtocolError{code, message};
  if (pending.waiter) control->reply(pending.waiter, error_response(code, message));
  pending = {};
  if (depth_ok && color_ok) set_state(State::Ready);
  else set_state(State::Degraded, detail);
}

void Daemon::Impl::begin_stop(const char* why) {
  if (stopping) return;
  stopping = true;
  notifier->stopping();
  const bool scanning = pending.active && pending.submitted;
  kMain.info("%s: stopping%s", why,
             scanning ? (" after scan " + pending.id + " (at most daemon.shutdown_grace_ms)").c_str() : "");
  if (pending.active && !pending.submitted)
    finish_pending_error(ErrorCode::ShuttingDown, "cancelled: the daemon is stopping");
  if (calibrating) {
    calibrating = false;
    background->cancel();
    if (calibrate_waiter) control->reply(calibrate_waiter, error_response(ErrorCode::ShuttingDown, "the daemon is stopping"));
    calibrate_waiter = 0;
  }
  state = State::Stopping;
  detail = scanning ? "finishing scan " + pending.id : "";
  notifier->status(status_text());
  update_led();
  const std::int64_t now = hal::monotonic_now_us();
  stop_deadline_us = now + std::int64_t{config.daemon.shutdown_grace_ms} * 1000;
  if (scanning && config.daemon.shutdown_grace_ms == 0) {
    worker->cancel();
    cancel_sent_us = now;
  }
  if (!scanning) done = true;
}

void Daemon::Impl::reload() {
  notifier->reloading();
  auto next = config::load_config(options.config_path);
  core::Result<void> checked = next ? config::check_config_permissions(options.config_path)
                                    : core::Result<void>(std::unexpected(next.error()));
  if (next && checked) checked = config::apply_overrides(*next, options.overrides);
  if (!next || !checked) {
    kConfig.err("reload: %s; keeping the running configuration", (next ? checked.error() : next.error()).message.c_str());
    notifier->ready();
    return;
  }
  const config::Config& n = *next;
  std::vector<std::string> need_restart;
  if (n.camera != config.camera || n.replay != config.replay || n.registration != config.registration)
    need_restart.push_back("camera/replay/registration");
  if (n.ring != config.ring) need_restart.push_back("ring");
  if (n.core.limits != config.core.limits) need_restart.push_back("core.limits");
  if (n.control != config.control) need_restart.push_back("control");
  if (n.storage.scans_dir != config.storage.scans_dir || n.storage.state_dir != config.storage.state_dir ||
      n.storage.keep_last != config.storage.keep_last || n.storage.min_free_mb != config.storage.min_free_mb)
    need_restart.push_back("storage directories/retention");
  if (n.trigger.gpio_chip != config.trigger.gpio_chip || n.trigger.gpio_line != config.trigger.gpio_line ||
      n.trigger.led_chip != config.trigger.led_chip || n.trigger.led_line != config.trigger.led_line ||
      n.trigger.debounce_ms != config.trigger.debounce_ms)
    need_restart.push_back("trigger lines");
  if (n.daemon.watchdog != config.daemon.watchdog) need_restart.push_back("daemon.watchdog");
  if (n.daemon.reconstruct_threads != config.daemon.reconstruct_threads)
    need_restart.push_back("daemon.reconstruct_threads");

  // What applies at once.
  if (n.core != config.core) new_params = reconstruct_params(n);
  config.core.filter = n.core.filter;
  config.core.segment = n.core.segment;
  config.core.sample = n.core.sample;
  config.core.silhouette = n.core.silhouette;
  config.core.smooth = n.core.smooth;
  config.logging = n.logging;
  set_log_level(config.logging.level);
  config.trigger.countdown_s = n.trigger.countdown_s;
  config.trigger.post_frames = std::min(n.trigger.post_frames, config.ring.capture_frames - 1);
  config.trigger.signal_usr1 = n.trigger.signal_usr1;
  config.storage.keep_recording = n.storage.keep_recording;
  config.storage.on_scan = n.storage.on_scan;
  config.daemon.exit_on_device_error = n.daemon.exit_on_device_error;
  config.daemon.shutdown_grace_ms = n.daemon.shutdown_grace_ms;
  config.daemon.reopen_interval_ms = n.daemon.reopen_interval_ms;
  config_digest = config::config_digest(config);
  std::string restart;
  for (const auto& s : need_restart) restart += (restart.empty() ? "" : ", ") + s;
  kConfig.info("reloaded %s (digest %s)%s%s", options.config_path.c_str(), config_digest.c_str(),
               restart.empty() ? "" : "; changes to these take effect after a restart: ", restart.c_str());
  notifier->ready();
}

// ======================================================================== control

std::string Daemon::Impl::status_json() const {
  StatusInfo s;
  s.state = std::string(state_name(state));
  s.busy = state_is_busy(state);
  s.detail = detail;
  s.background_set = background && background->is_set();
  if (s.background_set) s.background_age_s = static_cast<double>(std::max<std::int64_t>(0, wall_now_s() - background->recorded_wall_s()));
  s.last_scan = last_scan;
  s.scans = scans;
  s.uptime_s = static_cast<double>(hal::monotonic_now_us() - started_us) / 1e6;
  s.version = BOOTHSCAN_VERSION;
  s.last_failure_scan = last_failure.scan;
  s.last_failure_error = last_failure.error;
  s.last_failure_message = last_failure.message;
  s.last_failure_age_s = static_cast<double>(hal::monotonic_now_us() - last_failure.at_us) / 1e6;
  if (depth_health.faulty()) s.camera_faults.push_back("depth: " + depth_health.describe(depth_health.faults()));
  if (color_health.faulty()) s.camera_faults.push_back("colour: " + color_health.describe(color_health.faults()));
  return status_response(s);
}

std::optional<std::string> Daemon::Impl::on_request(const Request& request, const Peer& /*peer*/, ClientId client) {
  switch (request.cmd) {
    case Command::Capture: {
      std::string id;
      if (auto err = trigger("control", request.wait ? client : 0, &id)) return error_response(*err);
      if (request.wait) return std::nullopt;
      return capture_accepted_response(id);
    }
    case Command::Status: return status_json();
    case Command::List: {
      auto list = storage->list_complete();
      if (!list) return error_response(ErrorCode::Io, list.error().message);
      std::vector<ScanReply> out;
      out.reserve(list->size());
      for (auto& s : *list) out.push_back({s.id, s.path, s.time, {}, -1, -1});
      return list_response(out);
    }
    case Command::Get: {
      auto got = storage->get(request.id);
      if (!got) {
        const ErrorCode code = got.error().code == core::Errc::InvalidInput ? ErrorCode::BadRequest : ErrorCode::NotFound;
        return error_response(code, got.error().message);
      }
      return get_response({got->id, got->path, got->time, {}, -1, -1});
    }
    case Command::Calibrate: {
      if (stopping) return error_response(ErrorCode::ShuttingDown, "the daemon is stopping");
      if (state_is_busy(state))
        return error_response(ErrorCode::Busy, "busy: " + std::string(state_name(state)) + " scan " + pending.id);
      if (!depth_ok) return error_response(ErrorCode::NotReady, "not ready: " + detail);
      const int fps = std::max(1, config.camera.depth.fps);
      background->begin(fps);
      calibrating = true;
      calibrate_waiter = client;
      calibrate_start_us = hal::monotonic_now_us();
      calibrate_first_t_us = calibrate_last_t_us = 0;
      kCalibrate.info("recording the empty booth: %d depth frames", fps);
      set_state(State::Calibrating, "recording the empty booth");
      return std::nullopt;
    }
  }
  return error_response(ErrorCode::Internal, "unhandled command");
}

void Daemon::Impl::on_disconnect(ClientId client) {
  if (pending.waiter == client) pending.waiter = 0;
  if (calibrate_waiter == client) calibrate_waiter = 0;
}

// ======================================================================== Daemon

Daemon::Daemon(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Daemon::~Daemon() = default;

core::Result<std::unique_ptr<Daemon>> Daemon::create(const config::Config& config, const DaemonOptions& options) {
  auto impl = std::make_unique<Impl>();
  impl->config = config;
  impl->options = options;
  if (auto up = impl->bring_up(); !up) return std::unexpected(up.error());
  return std::unique_ptr<Daemon>(new Daemon(std::move(impl)));
}

int Daemon::run() {
  const int code = impl_->loop();
  Impl& d = *impl_;
  if (d.control) d.control->close_all("the daemon is stopping");
  kMain.info("stopped; max RSS %ld KiB", rss_kib());
  if (d.abandon) {
    // The worker is inside Reconstructor::run(), which cannot be interrupted;
    // it has written nothing, so ending the process here loses nothing.
    std::_Exit(code);
  }
  return code;
}

}  // namespace boothscan::daemon
