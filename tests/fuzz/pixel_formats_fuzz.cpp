// tests/fuzz/pixel_formats_fuzz.cpp — every V4L2 converter on arbitrary
// bytes, sizes, strides and depth scales: each must return BadFrame or write
// the destination, never touch memory outside `bytes` or the destination
// (ASan sees to that: the buffer is exactly as long as the input gave).
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "hal/pixel_formats.h"
#include "tests/fuzz/fuzz_input.h"

using namespace boothscan;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz::FuzzInput in(data, size);
  const int which = in.take_int(0, 10);
  hal::FrameLayout layout;
  layout.width = in.take_int(-2, 128);
  layout.height = in.take_int(-2, 64);
  layout.stride_bytes = in.take_int(-4, 1024);
  // The destination is sized as the converter requires most of the time, and
  // wrong now and then (the converters must refuse a mismatch).
  const bool mismatch = in.take_int(0, 15) == 0;
  const int out_w = mismatch ? in.take_int(1, 128) : layout.width;
  const int out_h = mismatch ? in.take_int(1, 64) : layout.height;
  hal::DepthScale scale;
  scale.scale = in.take_double();
  scale.offset_mm = in.take_double();
  scale.near_mm = in.take_int(-10, 70000);
  scale.far_mm = in.take_int(-10, 70000);
  const auto bytes = in.rest();
  // An exact-size copy, so any read past the end is an ASan report.
  const std::vector<std::uint8_t> buf(bytes.begin(), bytes.end());
  const std::span<const std::uint8_t> exact(buf.data(), buf.size());

  const int dw = out_w > 0 ? out_w : 1;
  const int dh = out_h > 0 ? out_h : 1;
  constexpr hal::DepthFormat kDepth[] = {hal::DepthFormat::Z16,      hal::DepthFormat::Y16,
                                         hal::DepthFormat::Y16Be,    hal::DepthFormat::Y10BPack,
                                         hal::DepthFormat::Y14Packed, hal::DepthFormat::Grey};
  constexpr hal::ColorPixelFormat kColor[] = {hal::ColorPixelFormat::Yuyv, hal::ColorPixelFormat::Rgb3,
                                              hal::ColorPixelFormat::Bgr3, hal::ColorPixelFormat::Mjpg};
  if (which < 6) {
    std::vector<std::uint16_t> out(static_cast<std::size_t>(dw) * static_cast<std::size_t>(dh));
    core::DepthMutView view{out.data(), out_w, out_h, static_cast<std::ptrdiff_t>(dw) * 2};
    (void)hal::convert_depth(kDepth[which], exact, layout, scale, view);
  } else if (which < 10) {
    std::vector<core::Bgr8> out(static_cast<std::size_t>(dw) * static_cast<std::size_t>(dh));
    core::ColorMutView view{out.data(), out_w, out_h, static_cast<std::ptrdiff_t>(dw) * 3};
    if (kColor[which - 6] == hal::ColorPixelFormat::Mjpg) {
      static hal::MjpegDecoder decoder;
      (void)decoder.decode(exact, view);
    } else {
      (void)hal::convert_color(kColor[which - 6], exact, layout, view);
    }
  } else {
    // NV12: the input split into a Y and a UV plane at a chosen point.
    const std::size_t cut = buf.empty() ? 0 : buf[0] * buf.size() / 256;
    std::vector<core::Bgr8> out(static_cast<std::size_t>(dw) * static_cast<std::size_t>(dh));
    core::ColorMutView view{out.data(), out_w, out_h, static_cast<std::ptrdiff_t>(dw) * 3};
    const std::vector<std::uint8_t> y(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(cut));
    const std::vector<std::uint8_t> uv(buf.begin() + static_cast<std::ptrdiff_t>(cut), buf.end());
    (void)hal::convert_nv12(y, uv, layout, view);
  }
  return 0;
}
