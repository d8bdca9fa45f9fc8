// hal/pixel_formats.h — camera pixel formats to boothscan's frame types.
//
// Pure functions over one captured buffer: `bytes` holds `layout.height` rows
// of `layout.stride_bytes` bytes each (V4L2's bytesperline; bytes past a row's
// pixels are padding and ignored). Every converter checks, before touching a
// pixel, that
//   - layout.width/height are positive and equal the destination view's size,
//   - layout.stride_bytes >= the format's minimal row bytes (min_row_bytes()),
//   - bytes.size() >= stride_bytes * height,
// and returns FrameStatus::BadFrame otherwise, reading and writing nothing out
// of bounds. They return Ok when every pixel of the destination was written.
// Nothing allocates.
//
// Depth formats (all to uint16 millimetres, 0 = no data):
//   Z16, Y16   16-bit little-endian (Z16 is the UVC depth fourcc 'Z16 ').
//   Y16_BE     16-bit big-endian ('Y16 ' with V4L2's big-endian bit).
//   Y10BPACK   10-bit, bit-packed big-endian (Kinect v1, 'Y10B'): the row is a
//              bit stream read most significant bit first; pixel i is bits
//              [10i, 10i+10). Four pixels fill five bytes:
//                p0 = b0<<2 | b1>>6,  p1 = (b1&0x3f)<<4 | b2>>4,
//                p2 = (b2&0x0f)<<6 | b3>>2,  p3 = (b3&0x03)<<8 | b4.
//              Minimal row bytes ceil(10*width/8).
//   Y14_PACKED 14-bit, bit-packed little-endian (Orbbec): the row is a bit
//              stream read least significant bit first; pixel i is bits
//              [14i, 14i+14) of the little-endian integer b0 | b1<<8 | ...
//              Four pixels fill seven bytes:
//                p0 = b0 | (b1&0x3f)<<8,  p1 = b1>>6 | b2<<2 | (b3&0x0f)<<10,
//                p2 = b3>>4 | b4<<4 | (b5&0x03)<<12,  p3 = b5>>2 | b6<<6.
//              Minimal row bytes ceil(14*width/8). (Not the kernel's 'Y14P',
//              which is MIPI CSI-2 packing: high bytes first, low bits last.)
//   GREY       8-bit, near = bright (the paper's Z-Cam): 0 = no data, 255 =
//              near_mm, 1 = far_mm, linear in between, rounded.
// Every format but GREY maps raw -> mm = raw*scale + offset_mm, rounded to the
// nearest integer and clamped to [0, 65535]; raw 0 stays 0 (no data), and a
// non-zero raw that maps below 0.5 mm becomes 0 too (no data).
//
// Colour formats (all to 8-bit BGR):
//   YUYV  4:2:2 Y0 U Y1 V; BT.601 limited range (Y 16..235, Cb/Cr 16..240) in
//         8-bit fixed point: C=Y-16, D=U-128, E=V-128,
//         R=(298C+409E+128)>>8, G=(298C-100D-208E+128)>>8, B=(298C+516D+128)>>8,
//         clamped to 0..255. An odd width uses the last pair's first sample;
//         minimal row bytes 4*ceil(width/2).
//   RGB3  R G B bytes; BGR3  B G R bytes; minimal row bytes 3*width.
//   MJPG  one JPEG per frame (MjpegDecoder below).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "core/frame.h"
#include "hal/camera.h"

namespace boothscan::hal {

enum class DepthFormat { Z16, Y16, Y16Be, Y10BPack, Y14Packed, Grey };
enum class ColorPixelFormat { Yuyv, Mjpg, Rgb3, Bgr3 };

struct FrameLayout {
  int width = 0;                  // pixels
  int height = 0;                 // pixels
  std::ptrdiff_t stride_bytes = 0;  // bytes from one row's start to the next's
};

// Raw depth to millimetres (config: camera.depth.scale, .offset_mm, .near_mm, .far_mm).
struct DepthScale {
  double scale = 1.0;      // mm per raw unit (Z16 of most cameras: 1.0; Kinect v1 raw disparity needs its own table)
  double offset_mm = 0.0;  // added after scaling
  int near_mm = 500;       // GREY only: the distance of value 255
  int far_mm = 4000;       // GREY only: the distance of value 1
};

// Bytes one row of `width` pixels needs at least (0 for a non-positive width).
std::ptrdiff_t min_row_bytes(DepthFormat format, int width) noexcept;
// For MJPG there is no row structure: 0.
std::ptrdiff_t min_row_bytes(ColorPixelFormat format, int width) noexcept;

// Converts one depth buffer into `out` (out.width/height must equal layout's).
FrameStatus convert_depth(DepthFormat format, std::span<const std::uint8_t> bytes, FrameLayout layout,
                          const DepthScale& scale, core::DepthMutView out) noexcept;

// Converts YUYV, RGB3 or BGR3 into `out`. MJPG returns Unsupported here: use MjpegDecoder.
FrameStatus convert_color(ColorPixelFormat format, std::span<const std::uint8_t> bytes, FrameLayout layout,
                          core::ColorMutView out) noexcept;

// NV12 (libcamera's usual CSI output): a Y plane of `height` rows, then an
// interleaved Cb Cr plane of ceil(height/2) rows, both with
// layout.stride_bytes per row (>= 2*ceil(width/2)); each chroma pair serves a
// 2x2 block. Same BT.601 limited-range arithmetic as YUYV. The planes may be
// separate spans (separate dma-bufs or offsets in one). BadFrame when either
// plane is shorter than stride * its rows.
FrameStatus convert_nv12(std::span<const std::uint8_t> y_plane, std::span<const std::uint8_t> uv_plane,
                         FrameLayout layout, core::ColorMutView out) noexcept;

// MJPG through libturbojpeg. The decompressor handle is created once, in the
// constructor (valid() is false if that failed); decode() allocates nothing
// of ours (libjpeg's own per-image pools aside). Frames of UVC cameras that
// omit Huffman tables decode with libjpeg-turbo's standard tables.
// decode() returns BadFrame when the buffer does not start with SOI (FF D8),
// holds no EOI (FF D9, a truncated frame; trailing padding after it is
// allowed), its header is corrupt, or its size differs from out's; libjpeg
// warnings on otherwise complete frames (extraneous bytes) are tolerated, as
// cheap UVC cameras produce them.
class MjpegDecoder {
 public:
  MjpegDecoder() noexcept;
  ~MjpegDecoder();
  MjpegDecoder(const MjpegDecoder&) = delete;
  MjpegDecoder& operator=(const MjpegDecoder&) = delete;
  MjpegDecoder(MjpegDecoder&& other) noexcept;
  MjpegDecoder& operator=(MjpegDecoder&& other) noexcept;

  bool valid() const noexcept { return handle_ != nullptr; }
  FrameStatus decode(std::span<const std::uint8_t> bytes, core::ColorMutView out) noexcept;

 private:
  void* handle_ = nullptr;  // tjhandle
};

// V4L2 fourcc of a format ('Z16 ', 'Y16 ', ...). Y14_PACKED has no standard
// fourcc: 0, and the camera's configuration must name the device's one.
std::uint32_t default_fourcc(DepthFormat format) noexcept;
std::uint32_t default_fourcc(ColorPixelFormat format) noexcept;

// Config names: "Z16", "Y16", "Y16_BE", "Y10BPACK", "Y14_PACKED", "GREY";
// "YUYV", "MJPG", "RGB3", "BGR3" (case-sensitive). nullopt for anything else.
std::optional<DepthFormat> depth_format_from_name(std::string_view name) noexcept;
std::optional<ColorPixelFormat> color_format_from_name(std::string_view name) noexcept;
const char* format_name(DepthFormat format) noexcept;
const char* format_name(ColorPixelFormat format) noexcept;

// A fourcc as its four characters, with "-BE" appended when the big-endian bit is set: "Y16 -BE".
struct FourccText {
  char text[8];
};
FourccText fourcc_text(std::uint32_t fourcc) noexcept;

}  // namespace boothscan::hal
