// tests/fuzz/image_decode_fuzz.cpp — arbitrary bytes to the PNG and JPEG
// decoders: decode_png16 (depth), decode_color (PNG or JPEG by magic) and
// decode_jpeg_into a caller's view sized from the first bytes. A decoded
// image must have a positive size within the view or image it reports.
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "core/image_io.h"
#include "tests/fuzz/fuzz_input.h"

using namespace boothscan;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz::FuzzInput in(data, size);
  const int w = in.take_int(1, 256);
  const int h = in.take_int(1, 256);
  const int pad = in.take_int(0, 16);
  const auto bytes = in.rest();

  core::DepthImage depth;
  if (auto r = core::decode_png16(bytes, depth, "fuzz.png"); r && (depth.width() <= 0 || depth.height() <= 0))
    std::abort();
  core::ColorImage color;
  if (auto r = core::decode_color(bytes, color, "fuzz"); r && (color.width() <= 0 || color.height() <= 0))
    std::abort();

  // Caller-owned destination with a padded stride, as the MJPG path uses it.
  const std::ptrdiff_t stride = static_cast<std::ptrdiff_t>(w) * 3 + pad;
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(stride) * static_cast<std::size_t>(h));
  core::ColorMutView view{reinterpret_cast<core::Bgr8*>(buf.data()), w, h, stride};
  (void)core::decode_jpeg_into(bytes, view, "fuzz.jpg");
  return 0;
}
