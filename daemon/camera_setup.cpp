#include "daemon/camera_setup.h"

#include <algorithm>
#include <string>

namespace boothscan::daemon {
namespace {

hal::DepthFormat depth_format(config::DepthPixelFormat f) {
  switch (f) {
    case config::DepthPixelFormat::Z16: return hal::DepthFormat::Z16;
    case config::DepthPixelFormat::Y16: return hal::DepthFormat::Y16;
    case config::DepthPixelFormat::Y16Be: return hal::DepthFormat::Y16Be;
    case config::DepthPixelFormat::Y10BPack: return hal::DepthFormat::Y10BPack;
    case config::DepthPixelFormat::Y14: return hal::DepthFormat::Y14Packed;
    case config::DepthPixelFormat::Grey: return hal::DepthFormat::Grey;
  }
  return hal::DepthFormat::Z16;
}

hal::ColorPixelFormat color_format(config::ColorPixelFormat f) {
  switch (f) {
    case config::ColorPixelFormat::Yuyv: return hal::ColorPixelFormat::Yuyv;
    case config::ColorPixelFormat::Mjpg: return hal::ColorPixelFormat::Mjpg;
    case config::ColorPixelFormat::Rgb3: return hal::ColorPixelFormat::Rgb3;
    case config::ColorPixelFormat::Bgr3: return hal::ColorPixelFormat::Bgr3;
  }
  return hal::ColorPixelFormat::Yuyv;
}

hal::V4L2DeviceParams device_params(const config::CameraConfig& c) {
  hal::V4L2DeviceParams p;
  p.device = c.device;
  p.width = c.width;
  p.height = c.height;
  p.buffer_count = c.buffers;
  p.stall_timeout_ms = c.timeout_ms;
  p.fps = c.fps;
  return p;
}

std::string line_text(const config::GpioLine& line) {
  return line.name.empty() ? std::to_string(line.offset) : line.name;
}

}  // namespace

hal::CameraSetup camera_setup(const config::Config& config) {
  hal::CameraSetup s;
  const auto& d = config.camera.depth;
  const auto& c = config.camera.color;
  s.depth_backend = d.backend == config::Backend::Replay ? hal::DepthBackend::Replay : hal::DepthBackend::V4L2;
  s.color_backend = c.backend == config::Backend::Replay      ? hal::ColorBackend::Replay
                    : c.backend == config::Backend::Libcamera ? hal::ColorBackend::Libcamera
                                                              : hal::ColorBackend::V4L2;
  s.v4l2_depth.device = device_params(d);
  s.v4l2_depth.format = depth_format(d.format);
  s.v4l2_depth.scale = {d.scale_mm, d.offset_mm, d.grey_near_mm, d.grey_far_mm};
  s.v4l2_color.device = device_params(c);
  s.v4l2_color.format = color_format(c.format);
  s.libcamera_color.camera_id = c.device;
  s.libcamera_color.width = c.width;
  s.libcamera_color.height = c.height;
  s.libcamera_color.buffer_count = std::min(c.buffers, 16);
  s.libcamera_color.stall_timeout_ms = c.timeout_ms;
  s.replay = {config.replay.recording, config.replay.realtime, config.replay.loop};
  s.fault = fault_params(config);
  return s;
}

hal::FaultParams fault_params(const config::Config& config) {
  const auto& f = config.replay.fault;
  hal::FaultParams p;
  switch (f.kind) {
    case config::FaultKind::None: p.kind = hal::FaultKind::None; break;
    case config::FaultKind::Stop: p.kind = hal::FaultKind::Stop; break;
    case config::FaultKind::Late: p.kind = hal::FaultKind::Late; break;
    case config::FaultKind::Truncate: p.kind = hal::FaultKind::Truncate; break;
    case config::FaultKind::Reorder: p.kind = hal::FaultKind::Reorder; break;
    case config::FaultKind::Vanish: p.kind = hal::FaultKind::Vanish; break;
  }
  const bool depth = f.stream == config::FaultStream::Depth;
  p.stream = depth ? hal::FaultStream::Depth : hal::FaultStream::Color;
  p.start_file = f.start_file;
  p.after_frames = f.after_frames;
  p.frames = f.frames;
  p.duration_ms = f.duration_ms;
  p.delay_ms = f.delay_ms;
  p.keep_percent = f.keep_percent;
  p.stall_timeout_ms = depth ? config.camera.depth.timeout_ms : config.camera.color.timeout_ms;
  return p;
}

std::optional<hal::GpioButtonParams> button_params(const config::Config& config) {
  if (config.trigger.gpio_chip.empty()) return std::nullopt;
  hal::GpioButtonParams p;
  p.chip = config.trigger.gpio_chip;
  p.line = line_text(config.trigger.gpio_line);
  p.debounce.debounce_ms = config.trigger.debounce_ms;
  return p;
}

std::optional<hal::GpioLedParams> led_params(const config::Config& config) {
  if (config.trigger.led_chip.empty()) return std::nullopt;
  hal::GpioLedParams p;
  p.chip = config.trigger.led_chip;
  p.line = line_text(config.trigger.led_line);
  return p;
}

hal::PairingParams pairing_params(const config::Config& config) {
  hal::PairingParams p;
  p.tolerance_us = std::int64_t{config.registration.pair_tolerance_ms} * 1000;
  p.capacity = 8;
  return p;
}

}  // namespace boothscan::daemon
