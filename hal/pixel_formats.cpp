#include "hal/pixel_formats.h"

#include <turbojpeg.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <linux/videodev2.h>

namespace boothscan::hal {
namespace {

bool layout_ok(std::span<const std::uint8_t> bytes, FrameLayout layout, std::ptrdiff_t min_row, int out_width,
               int out_height) noexcept {
  if (layout.width <= 0 || layout.height <= 0) return false;
  if (layout.width != out_width || layout.height != out_height) return false;
  if (layout.stride_bytes < min_row || min_row <= 0) return false;
  // Compare in unsigned 64-bit so a huge stride cannot overflow into "enough".
  const auto needed = static_cast<unsigned long long>(layout.stride_bytes) *
                      static_cast<unsigned long long>(layout.height);
  return bytes.size() >= needed;
}

// Raw -> mm with scale/offset; the identity mapping is the common case (Z16 in mm).
struct MmMapper {
  double scale;
  double offset;
  bool identity;

  explicit MmMapper(const DepthScale& s) noexcept
      : scale(s.scale), offset(s.offset_mm), identity(s.scale == 1.0 && s.offset_mm == 0.0) {}

  std::uint16_t operator()(std::uint32_t raw) const noexcept {
    if (raw == 0) return 0;
    if (identity) return static_cast<std::uint16_t>(std::min<std::uint32_t>(raw, 65535));
    const double mm = static_cast<double>(raw) * scale + offset;
    if (!(mm >= 0.5)) return 0;  // also catches NaN
    if (mm >= 65534.5) return 65535;
    return static_cast<std::uint16_t>(mm + 0.5);
  }
};

template <class RowFn>
void for_rows(std::span<const std::uint8_t> bytes, FrameLayout layout, RowFn&& fn) noexcept {
  for (int y = 0; y < layout.height; ++y) fn(y, bytes.data() + static_cast<std::ptrdiff_t>(y) * layout.stride_bytes);
}

std::uint8_t clamp_u8(int v) noexcept { return static_cast<std::uint8_t>(std::clamp(v, 0, 255)); }

core::Bgr8 yuv_to_bgr(int y, int u, int v) noexcept {
  const int c = y - 16, d = u - 128, e = v - 128;
  return core::Bgr8{clamp_u8((298 * c + 516 * d + 128) >> 8), clamp_u8((298 * c - 100 * d - 208 * e + 128) >> 8),
                    clamp_u8((298 * c + 409 * e + 128) >> 8)};
}

}  // namespace

std::ptrdiff_t min_row_bytes(DepthFormat format, int width) noexcept {
  if (width <= 0) return 0;
  const auto w = static_cast<std::ptrdiff_t>(width);
  switch (format) {
    case DepthFormat::Z16:
    case DepthFormat::Y16:
    case DepthFormat::Y16Be: return 2 * w;
    case DepthFormat::Y10BPack: return (10 * w + 7) / 8;
    case DepthFormat::Y14Packed: return (14 * w + 7) / 8;
    case DepthFormat::Grey: return w;
  }
  return 0;
}

std::ptrdiff_t min_row_bytes(ColorPixelFormat format, int width) noexcept {
  if (width <= 0) return 0;
  const auto w = static_cast<std::ptrdiff_t>(width);
  switch (format) {
    case ColorPixelFormat::Yuyv: return 4 * ((w + 1) / 2);
    case ColorPixelFormat::Rgb3:
    case ColorPixelFormat::Bgr3: return 3 * w;
    case ColorPixelFormat::Mjpg: return 0;
  }
  return 0;
}

FrameStatus convert_depth(DepthFormat format, std::span<const std::uint8_t> bytes, FrameLayout layout,
                          const DepthScale& scale, core::DepthMutView out) noexcept {
  const std::ptrdiff_t min_row = min_row_bytes(format, layout.width);
  if (out.data == nullptr || !layout_ok(bytes, layout, min_row, out.width, out.height)) return FrameStatus::BadFrame;
  const MmMapper mm(scale);
  const int w = layout.width;

  switch (format) {
    case DepthFormat::Z16:
    case DepthFormat::Y16:
      for_rows(bytes, layout, [&](int y, const std::uint8_t* src) {
        std::uint16_t* dst = out.row(y);
        for (int x = 0; x < w; ++x) dst[x] = mm(static_cast<std::uint32_t>(src[2 * x] | (src[2 * x + 1] << 8)));
      });
      break;
    case DepthFormat::Y16Be:
      for_rows(bytes, layout, [&](int y, const std::uint8_t* src) {
        std::uint16_t* dst = out.row(y);
        for (int x = 0; x < w; ++x) dst[x] = mm(static_cast<std::uint32_t>((src[2 * x] << 8) | src[2 * x + 1]));
      });
      break;
    case DepthFormat::Y10BPack:
      // 10 bits starting at any bit always span exactly two bytes, both inside min_row.
      for_rows(bytes, layout, [&](int y, const std::uint8_t* src) {
        std::uint16_t* dst = out.row(y);
        for (int x = 0; x < w; ++x) {
          const std::ptrdiff_t bit = 10 * static_cast<std::ptrdiff_t>(x);
          const std::ptrdiff_t k = bit >> 3;
          const unsigned pair = (static_cast<unsigned>(src[k]) << 8) | src[k + 1];
          dst[x] = mm((pair >> (6 - (bit & 7))) & 0x3ffu);
        }
      });
      break;
    case DepthFormat::Y14Packed:
      // 14 bits span two or three bytes; a third byte is read only when it lies inside min_row
      // (when it does not, the pixel's bits are all in the first two).
      for_rows(bytes, layout, [&](int y, const std::uint8_t* src) {
        std::uint16_t* dst = out.row(y);
        for (int x = 0; x < w; ++x) {
          const std::ptrdiff_t bit = 14 * static_cast<std::ptrdiff_t>(x);
          const std::ptrdiff_t k = bit >> 3;
          unsigned v = static_cast<unsigned>(src[k]) | (static_cast<unsigned>(src[k + 1]) << 8);
          if (k + 2 < min_row) v |= static_cast<unsigned>(src[k + 2]) << 16;
          dst[x] = mm((v >> (bit & 7)) & 0x3fffu);
        }
      });
      break;
    case DepthFormat::Grey: {
      std::array<std::uint16_t, 256> lut{};
      const double near = scale.near_mm, far = scale.far_mm;
      for (int v = 1; v < 256; ++v) {
        const double d = far + (near - far) * (v - 1) / 254.0;
        lut[v] = (d >= 0.5) ? static_cast<std::uint16_t>(std::min(d, 65535.0) + 0.5) : 0;
      }
      for_rows(bytes, layout, [&](int y, const std::uint8_t* src) {
        std::uint16_t* dst = out.row(y);
        for (int x = 0; x < w; ++x) dst[x] = lut[src[x]];
      });
      break;
    }
  }
  return FrameStatus::Ok;
}

FrameStatus convert_color(ColorPixelFormat format, std::span<const std::uint8_t> bytes, FrameLayout layout,
                          core::ColorMutView out) noexcept {
  if (format == ColorPixelFormat::Mjpg) return FrameStatus::Unsupported;
  const std::ptrdiff_t min_row = min_row_bytes(format, layout.width);
  if (out.data == nullptr || !layout_ok(bytes, layout, min_row, out.width, out.height)) return FrameStatus::BadFrame;
  const int w = layout.width;
  switch (format) {
    case ColorPixelFormat::Yuyv:
      for_rows(bytes, layout, [&](int y, const std::uint8_t* src) {
        core::Bgr8* dst = out.row(y);
        for (int x = 0; x < w; x += 2) {
          const std::uint8_t* q = src + 2 * x;  // Y0 U Y1 V
          dst[x] = yuv_to_bgr(q[0], q[1], q[3]);
          if (x + 1 < w) dst[x + 1] = yuv_to_bgr(q[2], q[1], q[3]);
        }
      });
      break;
    case ColorPixelFormat::Rgb3:
      for_rows(bytes, layout, [&](int y, const std::uint8_t* src) {
        core::Bgr8* dst = out.row(y);
        for (int x = 0; x < w; ++x) dst[x] = core::Bgr8{src[3 * x + 2], src[3 * x + 1], src[3 * x]};
      });
      break;
    case ColorPixelFormat::Bgr3:
      for_rows(bytes, layout, [&](int y, const std::uint8_t* src) {
        core::Bgr8* dst = out.row(y);
        for (int x = 0; x < w; ++x) dst[x] = core::Bgr8{src[3 * x], src[3 * x + 1], src[3 * x + 2]};
      });
      break;
    case ColorPixelFormat::Mjpg: break;
  }
  return FrameStatus::Ok;
}

FrameStatus convert_nv12(std::span<const std::uint8_t> y_plane, std::span<const std::uint8_t> uv_plane,
                         FrameLayout layout, core::ColorMutView out) noexcept {
  const std::ptrdiff_t min_row = 2 * ((static_cast<std::ptrdiff_t>(layout.width) + 1) / 2);
  if (out.data == nullptr || !layout_ok(y_plane, layout, min_row, out.width, out.height)) return FrameStatus::BadFrame;
  const FrameLayout chroma{layout.width, (layout.height + 1) / 2, layout.stride_bytes};
  if (!layout_ok(uv_plane, chroma, min_row, out.width, (out.height + 1) / 2)) return FrameStatus::BadFrame;
  for (int y = 0; y < layout.height; ++y) {
    const std::uint8_t* luma = y_plane.data() + static_cast<std::ptrdiff_t>(y) * layout.stride_bytes;
    const std::uint8_t* uv = uv_plane.data() + static_cast<std::ptrdiff_t>(y / 2) * layout.stride_bytes;
    core::Bgr8* dst = out.row(y);
    for (int x = 0; x < layout.width; ++x) dst[x] = yuv_to_bgr(luma[x], uv[x & ~1], uv[(x & ~1) + 1]);
  }
  return FrameStatus::Ok;
}

MjpegDecoder::MjpegDecoder() noexcept : handle_(tjInitDecompress()) {}

MjpegDecoder::~MjpegDecoder() {
  if (handle_ != nullptr) tjDestroy(static_cast<tjhandle>(handle_));
}

MjpegDecoder::MjpegDecoder(MjpegDecoder&& other) noexcept : handle_(other.handle_) { other.handle_ = nullptr; }

MjpegDecoder& MjpegDecoder::operator=(MjpegDecoder&& other) noexcept {
  if (this != &other) {
    if (handle_ != nullptr) tjDestroy(static_cast<tjhandle>(handle_));
    handle_ = other.handle_;
    other.handle_ = nullptr;
  }
  return *this;
}

FrameStatus MjpegDecoder::decode(std::span<const std::uint8_t> bytes, core::ColorMutView out) noexcept {
  if (handle_ == nullptr) return FrameStatus::Unsupported;
  if (out.data == nullptr || out.width <= 0 || out.height <= 0 ||
      out.stride_bytes < static_cast<std::ptrdiff_t>(out.width) * 3)
    return FrameStatus::BadFrame;
  if (bytes.size() < 4 || bytes[0] != 0xff || bytes[1] != 0xd8) return FrameStatus::BadFrame;
  // UVC drivers pad a frame after EOI; a frame cut short has none. Inside
  // entropy-coded data FF is always followed by 00 or a restart marker, so FF D9
  // found from the end is the real EOI.
  bool has_eoi = false;
  for (std::size_t i = bytes.size() - 1; i >= 2; --i) {
    if (bytes[i] == 0xd9 && bytes[i - 1] == 0xff) {
      has_eoi = true;
      break;
    }
  }
  if (!has_eoi) return FrameStatus::BadFrame;

  auto* handle = static_cast<tjhandle>(handle_);
  auto* src = const_cast<unsigned char*>(bytes.data());  // libturbojpeg 2.1 takes non-const but does not write
  const auto size = static_cast<unsigned long>(bytes.size());
  int width = 0, height = 0, subsamp = 0, colorspace = 0;
  if (tjDecompressHeader3(handle, src, size, &width, &height, &subsamp, &colorspace) != 0) return FrameStatus::BadFrame;
  if (width != out.width || height != out.height) return FrameStatus::BadFrame;
  if (tjDecompress2(handle, src, size, reinterpret_cast<unsigned char*>(out.data), out.width,
                    static_cast<int>(out.stride_bytes), out.height, TJPF_BGR, 0) != 0) {
    if (tjGetErrorCode(handle) != TJERR_WARNING) return FrameStatus::BadFrame;
  }
  return FrameStatus::Ok;
}

std::uint32_t default_fourcc(DepthFormat format) noexcept {
  switch (format) {
    case DepthFormat::Z16: return V4L2_PIX_FMT_Z16;
    case DepthFormat::Y16: return V4L2_PIX_FMT_Y16;
    case DepthFormat::Y16Be: return V4L2_PIX_FMT_Y16_BE;
    case DepthFormat::Y10BPack: return V4L2_PIX_FMT_Y10BPACK;
    case DepthFormat::Y14Packed: return 0;
    case DepthFormat::Grey: return V4L2_PIX_FMT_GREY;
  }
  return 0;
}

std::uint32_t default_fourcc(ColorPixelFormat format) noexcept {
  switch (format) {
    case ColorPixelFormat::Yuyv: return V4L2_PIX_FMT_YUYV;
    case ColorPixelFormat::Mjpg: return V4L2_PIX_FMT_MJPEG;
    case ColorPixelFormat::Rgb3: return V4L2_PIX_FMT_RGB24;
    case ColorPixelFormat::Bgr3: return V4L2_PIX_FMT_BGR24;
  }
  return 0;
}

namespace {
struct DepthName {
  const char* name;
  DepthFormat format;
};
constexpr DepthName kDepthNames[] = {{"Z16", DepthFormat::Z16},           {"Y16", DepthFormat::Y16},
                                     {"Y16_BE", DepthFormat::Y16Be},      {"Y10BPACK", DepthFormat::Y10BPack},
                                     {"Y14_PACKED", DepthFormat::Y14Packed}, {"GREY", DepthFormat::Grey}};
struct ColorName {
  const char* name;
  ColorPixelFormat format;
};
constexpr ColorName kColorNames[] = {{"YUYV", ColorPixelFormat::Yuyv},
                                     {"MJPG", ColorPixelFormat::Mjpg},
                                     {"RGB3", ColorPixelFormat::Rgb3},
                                     {"BGR3", ColorPixelFormat::Bgr3}};
}  // namespace

std::optional<DepthFormat> depth_format_from_name(std::string_view name) noexcept {
  for (const auto& n : kDepthNames)
    if (name == n.name) return n.format;
  return std::nullopt;
}

std::optional<ColorPixelFormat> color_format_from_name(std::string_view name) noexcept {
  for (const auto& n : kColorNames)
    if (name == n.name) return n.format;
  return std::nullopt;
}

const char* format_name(DepthFormat format) noexcept {
  for (const auto& n : kDepthNames)
    if (n.format == format) return n.name;
  return "?";
}

const char* format_name(ColorPixelFormat format) noexcept {
  for (const auto& n : kColorNames)
    if (n.format == format) return n.name;
  return "?";
}

FourccText fourcc_text(std::uint32_t fourcc) noexcept {
  FourccText t{};
  for (int i = 0; i < 4; ++i) {
    const auto c = static_cast<char>((fourcc >> (8 * i)) & 0x7f);
    t.text[i] = (c >= 0x20 && c < 0x7f) ? c : '.';
  }
  if (fourcc & (1u << 31)) {
    t.text[4] = '-';
    t.text[5] = 'B';
    t.text[6] = 'E';
    t.text[7] = '\0';
  } else {
    t.text[4] = '\0';
  }
  return t;
}

}  // namespace boothscan::hal
