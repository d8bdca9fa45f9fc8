// config/config.h — the boothscand configuration: one plain struct per TOML
// table, defaults in one place (here). config/boothscan.toml documents every
// key; config/load.h reads and validates, config/print.h writes it back.
//
// Key names follow the TOML file: `ring.frames` is Config::ring.frames,
// `camera.depth.intrinsics.fx` is Config::camera.depth.intrinsics.fx, and so on.
// Paths are stored resolved: a relative path in a file is taken relative to
// that file's directory (see load.h).
//
// Config{} alone does not pass validation: its cameras are V4L2 devices, which
// need calibrated intrinsics (camera.*.intrinsics.fx/fy); the example file
// selects the replay backend instead.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/frame.h"
#include "core/limits.h"
#include "core/source_rule.h"

namespace boothscan::config {

// Where frames come from. libcamera is colour-only (CSI camera modules);
// replay plays [replay].recording and then must be the backend of both cameras.
enum class Backend { V4l2, Libcamera, Replay };

// V4L2 depth formats (DESIGN.md §6), named as in the file: Z16, Y16, Y16_BE,
// Y10BPACK (Kinect v1), Y14 (packed, Orbbec), GREY (8-bit depth).
enum class DepthPixelFormat { Z16, Y16, Y16Be, Y10BPack, Y14, Grey };

// Colour formats as in the file: YUYV, MJPG, RGB3, BGR3.
enum class ColorPixelFormat { Yuyv, Mjpg, Rgb3, Bgr3 };

// syslog / sd-daemon priorities, as in the file: debug, info, notice, warning, err.
enum class LogLevel { Debug, Info, Notice, Warning, Err };

// The spelling used in the file (e.g. "v4l2", "Y10BPACK", "warning").
std::string_view backend_name(Backend backend) noexcept;
std::string_view format_name(DepthPixelFormat format) noexcept;
std::string_view format_name(ColorPixelFormat format) noexcept;
std::string_view log_level_name(LogLevel level) noexcept;

// Fields common to both cameras.
struct CameraConfig {
  Backend backend = Backend::V4l2;
  // V4L2: device node, best a stable /dev/v4l/by-id/... path. libcamera: camera
  // id ("" = the first camera). replay: unused.
  std::string device;
  int width = 640;          // pixels, 1..8192
  int height = 480;         // pixels, 1..8192
  int fps = 30;             // frames per second, 1..240
  // fx, fy, cx, cy in pixels from [camera.*.intrinsics]; width/height always
  // equal the camera's width/height. fx = fy = 0 means unset, allowed only with
  // replay (the recording carries its own).
  core::Intrinsics intrinsics{0, 0, 0, 0, 640, 480, {}};
  int buffers = 4;          // V4L2 mmap buffers, 2..32
  int timeout_ms = 2000;    // a frame not arriving within this is a device error, 10..60000

  friend bool operator==(const CameraConfig&, const CameraConfig&) = default;
};

struct DepthCameraConfig : CameraConfig {
  DepthPixelFormat format = DepthPixelFormat::Z16;
  // depth_mm = raw * scale_mm + offset_mm for the 16-bit formats (raw 0 stays 0 = no data).
  double scale_mm = 1.0;    // 0.001..100
  double offset_mm = 0.0;   // -10000..10000
  // GREY only: grey 1..255 maps linearly onto grey_near_mm..grey_far_mm (0 = no data).
  int grey_near_mm = 500;   // 0..65535, < grey_far_mm
  int grey_far_mm = 4000;   // 0..65535

  DepthCameraConfig() { device = "/dev/video0"; }
  friend bool operator==(const DepthCameraConfig&, const DepthCameraConfig&) = default;
};

struct ColorCameraConfig : CameraConfig {
  ColorPixelFormat format = ColorPixelFormat::Yuyv;

  ColorCameraConfig() { device = "/dev/video1"; }
  friend bool operator==(const ColorCameraConfig&, const ColorCameraConfig&) = default;
};

struct CamerasConfig {
  DepthCameraConfig depth;
  ColorCameraConfig color;
  friend bool operator==(const CamerasConfig&, const CamerasConfig&) = default;
};

// [replay.fault]: a camera fault injected into one replayed stream, for
// tests of the daemon's fault handling (hal/fault_camera.h says what each
// kind does). kind = none (the default) injects nothing, and the other keys
// are then reset to their defaults after loading (the table is not printed).
enum class FaultKind { None, Stop, Late, Truncate, Reorder, Vanish };
enum class FaultStream { Depth, Color };

struct ReplayFaultConfig {
  FaultKind kind = FaultKind::None;       // "none", "stop", "late", "truncate", "reorder", "vanish"
  FaultStream stream = FaultStream::Depth;  // "depth" or "color"
  std::filesystem::path start_file;       // "" = count after_frames from the first open; else from when it exists
  int after_frames = 30;                  // frames delivered before the fault, 0..1000000
  int frames = 1;                         // truncate/reorder: frames affected, 1..1000000
  int duration_ms = 3000;                 // stop: silence; vanish: time gone; 0 = for good, 0..3600000
  int delay_ms = 500;                     // late: how late the queued frames arrive, 1..60000
  int keep_percent = 50;                  // truncate: bytes delivered, percent of the frame's size, 0..99
  friend bool operator==(const ReplayFaultConfig&, const ReplayFaultConfig&) = default;
};

struct ReplayConfig {
  std::filesystem::path recording;  // recording directory (core/recording.h); required with replay
  bool realtime = true;             // true: at the recorded timestamps; false: as fast as read
  bool loop = true;                 // start over at the end
  ReplayFaultConfig fault;          // [replay.fault]
  friend bool operator==(const ReplayConfig&, const ReplayConfig&) = default;
};

// registered = true: colour is on the depth pixel grid. Otherwise
// X_color = R * X_depth + t (file keys depth_to_color.R, row-major, and
// depth_to_color.t_m, metres). Giving depth_to_color in a file implies
// registered = false. Invariant after loading: registered => R = I, t = 0.
struct RegistrationConfig : core::Registration {
  int pair_tolerance_ms = 20;  // max |t_depth - t_color| of a frame pair, 0..1000
  friend bool operator==(const RegistrationConfig&, const RegistrationConfig&) = default;
};

// A GPIO line given by offset or by name: at most one of them is set.
struct GpioLine {
  int offset = -1;   // 0..1023, -1 = not by offset
  std::string name;  // line name, "" = not by name
  bool is_set() const noexcept { return offset >= 0 || !name.empty(); }
  friend bool operator==(const GpioLine&, const GpioLine&) = default;
};

struct TriggerConfig {
  std::string gpio_chip;     // chip name, /dev path or label; "" = no button
  GpioLine gpio_line;        // required when gpio_chip is set
  int debounce_ms = 30;      // 0..1000
  int countdown_s = 0;       // seconds between trigger and capture, 0 = none, 0..30
  int post_frames = 0;       // frame pairs recorded after the trigger, 0..capture_frames
  std::string led_chip;      // status LED chip, "" = no LED
  GpioLine led_line;         // required when led_chip is set
  bool signal_usr1 = true;   // SIGUSR1 triggers a capture
  friend bool operator==(const TriggerConfig&, const TriggerConfig&) = default;
};

struct RingConfig {
  int frames = 60;           // frame pairs kept in the ring, 1..600
  int capture_frames = 30;   // frame pairs handed to one reconstruction, 1..frames and <= core.limits.max_frames
  // Age of the newest frame pair when the ring is frozen, ms: above
  // warn_age_ms the scan is written with a warning (a stream held up), above
  // max_age_ms the capture fails (it cannot show the moment of the trigger).
  // 1..60000, warn_age_ms < max_age_ms.
  int warn_age_ms = 400;
  int max_age_ms = 1000;
  friend bool operator==(const RingConfig&, const RingConfig&) = default;
};

// Parameters of the pipeline stages (DESIGN.md §3), one table per stage under
// [core.<stage>]; a stage's own parameter struct is filled from its table.
// Each default is the core stage's own default (core::ReconstructParams{}),
// the values the quality figures are measured with; tests/unit/
// worker_params_test.cpp holds them equal.
struct FilterConfig {
  int near_mm = 300;         // depth range gate, 0..65535, < far_mm
  int far_mm = 4000;
  friend bool operator==(const FilterConfig&, const FilterConfig&) = default;
};

struct SegmentConfig {
  int far_mm = 3000;                 // the person is nearer than this, 1..65535, > filter.near_mm
  int background_tolerance_mm = 30;  // nearer than the background by this = person, 1..2000
                                     // (grows with depth: 10 mm per m^2 of the background's depth)
  friend bool operator==(const SegmentConfig&, const SegmentConfig&) = default;
};

struct SampleConfig {
  int min_block_px = 4;        // smallest quadtree block, 1..256, <= max_block_px
  int max_block_px = 32;       // largest quadtree block, 1..256, min_block_px times a power of two
  int depth_tolerance_mm = 15; // a block splits while its depth variation exceeds this, 0..1000
  friend bool operator==(const SampleConfig&, const SampleConfig&) = default;
};

struct SilhouetteConfig {
  int resample_px = 4;  // spacing of constraint points along the contour, 1..16
  friend bool operator==(const SilhouetteConfig&, const SilhouetteConfig&) = default;
};

struct SmoothConfig {
  int taubin_iterations = 4;    // 0..100, 0 = off
  double taubin_lambda = 0.5;   // 0.01..1
  double taubin_mu = -0.53;     // -1..-0.01, with -mu > lambda (no shrinkage)
  friend bool operator==(const SmoothConfig&, const SmoothConfig&) = default;
};

struct TrackConfig {
  // Where a recovered face's colour comes from: "visibility" (per face, the
  // latest frame whose depth sees it), "scout" (the paper's scouting point, one
  // frame per hole) or "displacement" (colour only).
  core::SourceRule source_rule = core::SourceRule::Visibility;
  friend bool operator==(const TrackConfig&, const TrackConfig&) = default;
};

struct CoreConfig {
  core::Limits limits;  // [core.limits], keys as in core/limits.h
  FilterConfig filter;
  SegmentConfig segment;
  SampleConfig sample;
  SilhouetteConfig silhouette;
  SmoothConfig smooth;
  TrackConfig track;
  friend bool operator==(const CoreConfig&, const CoreConfig&) = default;
};

struct StorageConfig {
  std::filesystem::path scans_dir = "/var/lib/boothscan/scans";
  std::filesystem::path state_dir = "/var/lib/boothscan";
  int min_free_mb = 200;          // refuse to write a scan below this free space, 0..10000000
  int keep_last = 0;              // delete older scans beyond this many, 0 = keep all, 0..10000000
  bool keep_recording = false;    // store the capture's frames as recording/ in the scan
  // Post-scan hook, run without a shell: argv[0] an absolute path; "{path}"
  // and "{id}" in any element are replaced by the scan directory and scan id.
  // Empty = no hook.
  std::vector<std::string> on_scan;
  friend bool operator==(const StorageConfig&, const StorageConfig&) = default;
};

struct ControlConfig {
  std::filesystem::path socket = "/run/boothscan/control.sock";  // at most 107 bytes (sun_path)
  std::string group = "boothscan";  // group owning the socket, "" = leave as created
  int mode = 0660;                  // socket permission bits, 0..0777
  int max_clients = 8;              // 1..256
  int max_line_bytes = 4096;        // longest request line, 64..1048576
  int idle_timeout_ms = 30000;      // a silent client is dropped after this, 100..3600000
  friend bool operator==(const ControlConfig&, const ControlConfig&) = default;
};

struct LoggingConfig {
  LogLevel level = LogLevel::Info;
  friend bool operator==(const LoggingConfig&, const LoggingConfig&) = default;
};

struct DaemonConfig {
  bool exit_on_device_error = false;  // exit (for systemd to restart) instead of degraded + reopen
  int shutdown_grace_ms = 10000;      // time a scan in progress gets to finish on TERM, 0..600000
  int reopen_interval_ms = 3000;      // degraded: retry a lost camera this often, 100..600000
  bool watchdog = true;               // send WATCHDOG=1 when systemd asks for it
  int reconstruct_threads = -1;       // threads of a reconstruction's image stages, -1 = one per core, 0..64
  friend bool operator==(const DaemonConfig&, const DaemonConfig&) = default;
};

struct Config {
  CamerasConfig camera;
  ReplayConfig replay;
  RegistrationConfig registration;
  TriggerConfig trigger;
  RingConfig ring;
  CoreConfig core;
  StorageConfig storage;
  ControlConfig control;
  LoggingConfig logging;
  DaemonConfig daemon;
  friend bool operator==(const Config&, const Config&) = default;
};

}  // namespace boothscan::config
