#include "config/config.h"

namespace boothscan::config {

std::string_view backend_name(Backend backend) noexcept {
  switch (backend) {
    case Backend::V4l2: return "v4l2";
    case Backend::Libcamera: return "libcamera";
    case Backend::Replay: return "replay";
  }
  return "?";
}

std::string_view format_name(DepthPixelFormat format) noexcept {
  switch (format) {
    case DepthPixelFormat::Z16: return "Z16";
    case DepthPixelFormat::Y16: return "Y16";
    case DepthPixelFormat::Y16Be: return "Y16_BE";
    case DepthPixelFormat::Y10BPack: return "Y10BPACK";
    case DepthPixelFormat::Y14: return "Y14";
    case DepthPixelFormat::Grey: return "GREY";
  }
  return "?";
}

std::string_view format_name(ColorPixelFormat format) noexcept {
  switch (format) {
    case ColorPixelFormat::Yuyv: return "YUYV";
    case ColorPixelFormat::Mjpg: return "MJPG";
    case ColorPixelFormat::Rgb3: return "RGB3";
    case ColorPixelFormat::Bgr3: return "BGR3";
  }
  return "?";
}

std::string_view log_level_name(LogLevel level) noexcept {
  switch (level) {
    case LogLevel::Debug: return "debug";
    case LogLevel::Info: return "info";
    case LogLevel::Notice: return "notice";
    case LogLevel::Warning: return "warning";
    case LogLevel::Err: return "err";
  }
  return "?";
}

}  // namespace boothscan::config
