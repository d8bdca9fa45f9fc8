// boothscan hal-probe — for a booth installer: what boothscand would open
// from a configuration file, what each device offers, and a few frames'
// timing and pairing, without starting the daemon.
//
// The devices come from the same mapping the daemon uses
// (daemon/camera_setup.h), so a probe that passes means the daemon's open()
// of the same file succeeds on this machine.
#include <poll.h>

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "config/load.h"
#include "core/recording.h"
#include "daemon/camera_setup.h"
#include "hal/camera_factory.h"
#include "hal/clock.h"
#include "hal/frame_pairing.h"
#include "hal/gpio_button.h"
#include "hal/gpio_led.h"
#include "hal/pixel_formats.h"
#include "hal/v4l2_probe.h"
#include "tools/commands.h"

namespace boothscan::tools {
namespace {

constexpr const char* kDefaultConfig = "/etc/boothscan/boothscan.toml";
constexpr int kDefaultFrames = 10;
constexpr int kMaxFrames = 1000;

struct ProbeOptions {
  std::string config = kDefaultConfig;
  std::vector<std::string> overrides;
  int frames = kDefaultFrames;
  bool help = false;
};

void print_help() {
  std::printf(
      "usage: boothscan hal-probe [--config FILE] [--frames N] [--set KEY=VALUE]...\n"
      "\n"
      "Lists the devices the configuration names (depth camera, colour camera,\n"
      "button, LED) as boothscand would open them. For a V4L2 camera: driver, card\n"
      "and bus, every format and frame size the device offers (VIDIOC_ENUM_FMT,\n"
      "VIDIOC_ENUM_FRAMESIZES) and whether the configured one is among them; for\n"
      "replay: the recording. Then streams N frames of each camera and prints each\n"
      "frame's timestamp, the interval to the one before, sequence gaps (dropped\n"
      "frames) and how the frames pair by timestamp (registration.pair_tolerance_ms).\n"
      "Run it with boothscand stopped: a V4L2 device streams to one program at a time.\n"
      "\noptions:\n"
      "  --config FILE      configuration file (default %s)\n"
      "  --frames N         frames to stream from each camera, 0..%d (default %d; 0: list only)\n"
      "  --set KEY=VALUE    override a configuration key, as boothscand --set\n"
      "  -h, --help         this text\n"
      "\nA camera that sends nothing for its camera.*.timeout_ms ends its stream.\n"
      "\nexit codes: 0 every configured device opened (and streamed N frames),\n"
      "1 a device is missing, does not offer the configured format or size, failed\n"
      "or stalled while streaming, 2 bad command line or invalid configuration\n",
      kDefaultConfig, kMaxFrames, kDefaultFrames);
}

// Returns a usage message, or "" when the arguments parsed.
std::string parse(std::span<char*> args, ProbeOptions& o) {
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string a = args[i];
    auto value = [&](const char* name, std::string& out) -> bool {
      const std::string eq = std::string(name) + "=";
      if (a.rfind(eq, 0) == 0) {
        out = a.substr(eq.size());
        return true;
      }
      if (a != name || i + 1 >= args.size()) return false;
      out = args[++i];
      return true;
    };
    std::string v;
    if (a == "-h" || a == "--help") {
      o.help = true;
    } else if (a.rfind("--config", 0) == 0) {
      if (!value("--config", v) || v.empty()) return "--config needs a file";
      o.config = v;
    } else if (a.rfind("--set", 0) == 0) {
      if (!value("--set", v) || v.find('=') == std::string::npos) return "--set needs KEY=VALUE";
      o.overrides.push_back(v);
    } else if (a.rfind("--frames", 0) == 0) {
      if (!value("--frames", v)) return "--frames needs a number";
      char* end = nullptr;
      const long n = std::strtol(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || n < 0 || n > kMaxFrames)
        return "--frames: '" + v + "' is not a number in 0.." + std::to_string(kMaxFrames);
      o.frames = static_cast<int>(n);
    } else {
      return "unexpected argument '" + a + "'";
    }
  }
  return "";
}

// ---------------------------------------------------------------- listing

// Counts what is wrong; every problem is printed where it is found.
struct Report {
  int problems = 0;
  void problem(const std::string& what) {
    ++problems;
    std::printf("  PROBLEM: %s\n", what.c_str());
  }
};

void list_v4l2(const hal::V4L2DeviceParams& dev, std::uint32_t fourcc, const char* format_name, Report& report,
               bool& can_stream) {
  auto info = hal::probe_v4l2(dev.device);
  if (!info) {
    report.problem(info.error().message);
    can_stream = false;
    return;
  }
  std::printf("  driver %s, card \"%s\", bus %s, driver version %u.%u.%u\n", info->driver.c_str(), info->card.c_str(),
              info->bus_info.c_str(), info->version >> 16, (info->version >> 8) & 0xff, info->version & 0xff);
  std::printf("  capabilities:%s%s%s\n", info->capture ? " video-capture" : "",
              info->capture_mplane ? " video-capture-mplane" : "", info->streaming ? " streaming" : "");
  if (!info->capture && !info->capture_mplane) report.problem(dev.device + ": not a video capture device");
  if (!info->streaming) report.problem(dev.device + ": no streaming I/O");
  std::printf("  formats offered:%s\n", info->formats.empty() ? " none" : "");
  for (const auto& f : info->formats) {
    std::string sizes;
    for (const auto& s : f.sizes) sizes += (sizes.empty() ? "" : ", ") + hal::frame_size_text(s);
    std::printf("    %-8s %-28s %s\n", hal::fourcc_text(f.fourcc).text, ("(" + f.description + ")").c_str(),
                sizes.empty() ? "sizes not enumerated" : sizes.c_str());
  }
  const std::string wanted = std::string(format_name) + " ('" + hal::fourcc_text(fourcc).text + "') " +
                             std::to_string(dev.width) + "x" + std::to_string(dev.height);
  if (fourcc == 0) {
    report.problem(std::string("format ") + format_name + " has no standard fourcc on this device");
    can_stream = false;
  } else if (hal::v4l2_offers(*info, fourcc, dev.width, dev.height)) {
    std::printf("  configured %s: supported\n", wanted.c_str());
  } else {
    report.problem("configured " + wanted + " is not offered by " + dev.device);
    can_stream = false;
  }
}

void list_replay(const config::Config& config, Report& report, bool& can_stream) {
  std::printf("  recording %s (%s, %s)\n", config.replay.recording.c_str(),
              config.replay.realtime ? "at its timestamps" : "as fast as read", config.replay.loop ? "looping" : "once");
  auto rec = core::read_recording(config.replay.recording);
  if (!rec) {
    report.problem(rec.error().message);
    can_stream = false;
    return;
  }
  std::int64_t t_min = 0, t_max = 0;
  int depth = 0, color = 0;
  for (std::size_t i = 0; i < rec->frames.size(); ++i) {
    const auto& f = rec->frames[i];
    t_min = i == 0 ? f.t_us : std::min(t_min, f.t_us);
    t_max = i == 0 ? f.t_us : std::max(t_max, f.t_us);
    depth += !f.depth.empty();
    color += !f.color.empty();
  }
  std::printf("  %zu frames over %.3f s: %d depth %dx%d, %d colour %dx%d\n", rec->frames.size(),
              static_cast<double>(t_max - t_min) / 1e6, depth, rec->depth_intrinsics.width,
              rec->depth_intrinsics.height, color, rec->color_intrinsics.width, rec->color_intrinsics.height);
}

// ---------------------------------------------------------------- streaming

struct StreamState {
  const char* what;
  hal::Camera* cam = nullptr;
  bool active = false;
  int got = 0;
  bool have_last = false;
  std::int64_t first_t_us = 0, last_t_us = 0;
  std::uint32_t last_seq = 0;
  std::uint64_t gaps = 0;  // frames missing from the sequence numbers
  double min_ms = 1e300, max_ms = 0, sum_ms = 0;
  int intervals = 0;
  int bad = 0;
  std::int64_t timeout_us = 0;
  std::int64_t last_progress_us = 0;  // start, or the last frame
};

// One delivered frame: printed as it arrives, so a stall shows where it began.
void on_frame(StreamState& s, std::int64_t t_us, std::uint32_t seq, std::int64_t& t0_us) {
  ++s.got;
  if (t0_us < 0) t0_us = t_us;
  std::string interval = "-";
  std::string gap;
  if (s.have_last) {
    const double ms = static_cast<double>(t_us - s.last_t_us) / 1000.0;
    s.min_ms = std::min(s.min_ms, ms);
    s.max_ms = std::max(s.max_ms, ms);
    s.sum_ms += ms;
    ++s.intervals;
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f ms", ms);
    interval = buf;
    if (seq > s.last_seq + 1) {
      s.gaps += seq - s.last_seq - 1;
      gap = ", gap of " + std::to_string(seq - s.last_seq - 1);
    }
  } else {
    s.first_t_us = t_us;
  }
  std::printf("  %-6s #%-3d seq %-6" PRIu32 " t %9.1f ms  interval %s%s\n", s.what, s.got, seq,
              static_cast<double>(t_us - t0_us) / 1000.0, interval.c_str(), gap.c_str());
  s.have_last = true;
  s.last_t_us = t_us;
  s.last_seq = seq;
}

void summarise(const StreamState& s, int wanted) {
  if (s.cam == nullptr) return;
  std::printf("%s: %d of %d frames", s.what, s.got, wanted);
  if (s.intervals > 0)
    std::printf(", interval mean %.1f ms (min %.1f, max %.1f), %.1f fps", s.sum_ms / s.intervals, s.min_ms, s.max_ms,
                1000.0 * s.intervals / std::max(s.sum_ms, 1e-9));
  const auto st = s.cam->stats();
  std::printf(", %" PRIu64 " missing from sequence numbers (camera counted %" PRIu64 " dropped), %d bad\n", s.gaps,
              st.dropped, s.bad);
}

void stream(hal::Cameras& cams, bool depth_ok, bool color_ok, const hal::PairingParams& pairing,
            const config::Config& config, int frames, Report& report) {
  StreamState depth{"depth", depth_ok ? cams.depth.get() : nullptr};
  StreamState color{"colour", color_ok ? cams.color.get() : nullptr};
  depth.timeout_us = std::int64_t{config.camera.depth.timeout_ms} * 1000;
  color.timeout_us = std::int64_t{config.camera.color.timeout_ms} * 1000;
  // Slots at the size the camera delivers: a replayed recording's own, else the configured one.
  core::DepthFrame depth_frame;
  core::ColorFrame color_frame;
  int dw = config.camera.depth.width, dh = config.camera.depth.height;
  int cw = config.camera.color.width, ch = config.camera.color.height;
  if (config.camera.depth.backend == config::Backend::Replay || config.camera.color.backend == config::Backend::Replay) {
    if (auto rec = core::read_recording(config.replay.recording)) {
      if (config.camera.depth.backend == config::Backend::Replay)
        dw = rec->depth_intrinsics.width, dh = rec->depth_intrinsics.height;
      if (config.camera.color.backend == config::Backend::Replay)
        cw = rec->color_intrinsics.width, ch = rec->color_intrinsics.height;
    }
  }
  depth_frame.depth_mm.allocate(dw, dh);
  color_frame.bgr.allocate(cw, ch);

  for (StreamState* s : {&depth, &color}) {
    if (s->cam == nullptr) continue;
    auto opened = s->cam->open();
    if (opened) opened = s->cam->start();
    if (!opened) {
      report.problem(std::string(s->what) + ": " + opened.error().message);
      s->cam->close();
      s->cam = nullptr;
      continue;
    }
    s->active = true;
    s->last_progress_us = hal::monotonic_now_us();
  }
  if (!depth.active && !color.active) return;
  std::printf("\nstreaming %d frames of each camera:\n", frames);
  hal::FramePairer pairer(pairing);
  std::int64_t max_pair_dt_us = 0;
  int slot = 0;
  auto drain = [&] {
    for (hal::PairEvent e = pairer.next(); e.kind != hal::PairEvent::Kind::None; e = pairer.next())
      if (e.kind == hal::PairEvent::Kind::Pair)
        max_pair_dt_us = std::max<std::int64_t>(max_pair_dt_us, std::llabs(e.depth_t_us - e.color_t_us));
  };
  std::int64_t t0 = -1;  // the first frame's time: t is printed relative to it
  while ((depth.active && depth.got < frames) || (color.active && color.got < frames)) {
    pollfd fds[2];
    StreamState* who[2];
    int n = 0;
    for (StreamState* s : {&depth, &color}) {
      if (!s->active || s->got >= frames) continue;
      fds[n] = {s->cam->fd(), POLLIN, 0};
      who[n++] = s;
    }
    const int r = ::poll(fds, static_cast<nfds_t>(n), 100);
    const std::int64_t now = hal::monotonic_now_us();
    for (int i = 0; i < n; ++i) {
      StreamState& s = *who[i];
      if (r > 0 && fds[i].revents != 0) {
        hal::FrameStatus st;
        std::int64_t t_us = 0;
        std::uint32_t seq = 0;
        if (&s == &depth) {
          st = cams.depth->read(depth_frame);
          t_us = depth_frame.t_us, seq = depth_frame.sequence;
        } else {
          st = cams.color->read(color_frame);
          t_us = color_frame.t_us, seq = color_frame.sequence;
        }
        if (st == hal::FrameStatus::Ok) {
          on_frame(s, t_us, seq, t0);
          s.last_progress_us = now;
          if (&s == &depth) pairer.add_depth(slot++, t_us);
          else pairer.add_color(slot++, t_us);
          drain();
        } else if (st == hal::FrameStatus::BadFrame) {
          ++s.bad;
          std::printf("  %-6s bad frame: %.*s\n", s.what, static_cast<int>(s.cam->last_error().size()),
                      s.cam->last_error().data());
        } else if (st != hal::FrameStatus::Again) {
          report.problem(std::string(s.what) + ": " + hal::frame_status_name(st) + ": " + std::string(s.cam->last_error()));
          s.active = false;
        }
      }
      if (s.active && s.cam->check_stall(now) == hal::FrameStatus::Timeout) {
        report.problem(std::string(s.what) + ": " + std::string(s.cam->last_error()) + " after " +
                       std::to_string(s.got) + " frames");
        s.active = false;
      } else if (s.active && now - s.last_progress_us > s.timeout_us) {
        // A replay without loop ends; any backend may go quiet without a stall check of its own.
        report.problem(std::string(s.what) + ": no frame for " + std::to_string(s.timeout_us / 1000) +
                       " ms (camera.*.timeout_ms) after " + std::to_string(s.got) + " frames");
        s.active = false;
      }
    }
  }
  pairer.flush();
  drain();
  for (StreamState* s : {&depth, &color})
    if (s->cam) s->cam->stop();
  std::printf("\n");
  summarise(depth, frames);
  summarise(color, frames);
  if (depth.cam && color.cam) {
    const auto& ps = pairer.stats();
    std::printf("pairing (tolerance %.1f ms): %" PRIu64 " pairs, %" PRIu64 " depth and %" PRIu64
                " colour frames unmatched, largest pair offset %.1f ms\n",
                static_cast<double>(pairing.tolerance_us) / 1000.0, ps.pairs, ps.unmatched_depth, ps.unmatched_color,
                static_cast<double>(max_pair_dt_us) / 1000.0);
    if (ps.pairs == 0 && depth.got > 0 && color.got > 0)
      report.problem("no depth and colour frames within registration.pair_tolerance_ms of each other");
  }
  for (StreamState* s : {&depth, &color})
    if (s->cam) s->cam->close();
}

}  // namespace

int run_hal_probe(std::span<char*> args) {
  ProbeOptions o;
  if (const std::string err = parse(args, o); !err.empty()) {
    std::fprintf(stderr, "boothscan hal-probe: %s (try boothscan hal-probe --help)\n", err.c_str());
    return kExitUsage;
  }
  if (o.help) {
    print_help();
    return kExitOk;
  }
  auto loaded = config::load_config(o.config);
  if (loaded) {
    if (auto applied = config::apply_overrides(*loaded, o.overrides); !applied)
      loaded = std::unexpected(applied.error());
  }
  if (!loaded) {
    std::fprintf(stderr, "boothscan hal-probe: %s\n", loaded.error().message.c_str());
    return kExitUsage;
  }
  const config::Config& config = *loaded;
  const hal::CameraSetup setup = daemon::camera_setup(config);
  Report report;
  std::printf("configuration %s\n", o.config.c_str());

  // depth
  bool depth_ok = true, color_ok = true;
  const auto& dc = config.camera.depth;
  std::printf("\ndepth camera: %s", std::string(config::backend_name(dc.backend)).c_str());
  if (setup.depth_backend == hal::DepthBackend::V4L2) {
    const std::uint32_t fourcc = setup.v4l2_depth.device.fourcc ? setup.v4l2_depth.device.fourcc
                                                                : hal::default_fourcc(setup.v4l2_depth.format);
    std::printf(" %s, format %s %dx%d at %d fps\n", dc.device.c_str(), hal::format_name(setup.v4l2_depth.format),
                dc.width, dc.height, dc.fps);
    list_v4l2(setup.v4l2_depth.device, fourcc, hal::format_name(setup.v4l2_depth.format), report, depth_ok);
  } else {
    std::printf("\n");
    list_replay(config, report, depth_ok);
  }

  // colour
  const auto& cc = config.camera.color;
  std::printf("\ncolour camera: %s", std::string(config::backend_name(cc.backend)).c_str());
  if (setup.color_backend == hal::ColorBackend::V4L2) {
    const std::uint32_t fourcc = setup.v4l2_color.device.fourcc ? setup.v4l2_color.device.fourcc
                                                                : hal::default_fourcc(setup.v4l2_color.format);
    std::printf(" %s, format %s %dx%d at %d fps\n", cc.device.c_str(), hal::format_name(setup.v4l2_color.format),
                cc.width, cc.height, cc.fps);
    list_v4l2(setup.v4l2_color.device, fourcc, hal::format_name(setup.v4l2_color.format), report, color_ok);
  } else if (setup.color_backend == hal::ColorBackend::Libcamera) {
    std::printf(" camera %s, %dx%d (this build %s libcamera)\n", cc.device.empty() ? "(the first)" : cc.device.c_str(),
                cc.width, cc.height, hal::have_libcamera() ? "has" : "has no");
    if (!hal::have_libcamera()) {
      report.problem("camera.color.backend = libcamera, but this build has no libcamera");
      color_ok = false;
    }
  } else {
    std::printf("\n");
    list_replay(config, report, color_ok);
  }

  // button and LED: requested as the daemon requests them, then released.
  std::printf("\nbutton: ");
  if (auto bp = daemon::button_params(config)) {
    std::printf("chip %s line %s (edge events, pull-up, active-low, debounce %d ms)\n", bp->chip.c_str(),
                bp->line.c_str(), bp->debounce.debounce_ms);
    hal::GpioButton button(*bp);
    auto b = button.open();
    if (b) b = button.start();
    if (b) std::printf("  requested\n");
    else report.problem("button: " + b.error().message);
    button.close();
  } else {
    std::printf("none configured (trigger.gpio_chip is empty)\n");
  }
  std::printf("led: ");
  if (auto lp = daemon::led_params(config)) {
    std::printf("chip %s line %s\n", lp->chip.c_str(), lp->line.c_str());
    hal::GpioLed led(*lp);
    auto l = led.open();
    if (l) l = led.start();
    if (l) std::printf("  requested (left dark)\n");
    else report.problem("led: " + l.error().message);
    led.stop();
    led.close();
  } else {
    std::printf("none configured (trigger.led_chip is empty)\n");
  }

  if (o.frames > 0 && (depth_ok || color_ok)) {
    auto cams = hal::make_cameras(setup);
    if (!cams) report.problem(cams.error().message);
    else stream(*cams, depth_ok, color_ok, daemon::pairing_params(config), config, o.frames, report);
  }

  if (report.problems == 0) {
    std::printf("\nresult: ok\n");
    return kExitOk;
  }
  std::printf("\nresult: %d problem%s\n", report.problems, report.problems == 1 ? "" : "s");
  return kExitFailure;
}

}  // namespace boothscan::tools
