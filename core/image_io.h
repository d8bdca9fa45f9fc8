// core/image_io.h — PNG and JPEG files and buffers through libpng and
// libjpeg-turbo directly (not OpenCV's imgcodecs, which drags in GDAL/OpenEXR
// and has no arm64 -dev package that installs beside the host's).
//
// Destination rule for every reader: an empty Image (capacity 0) is allocated
// to fit; a preallocated Image is reshaped within its capacity and never
// grows — a larger file is Errc::LimitExceeded. On any error the destination's
// size and pixels are unspecified but valid.
//
// Errors name the file (or "<memory>" for buffers) and what is wrong:
//   Io            missing / unreadable / unwritable file
//   InvalidInput  not a PNG/JPEG, truncated or corrupt data, wrong bit depth
//                 ("8-bit PNG where 16-bit depth is expected"), wrong channels,
//                 a size other than the caller's ExpectedSize
//   LimitExceeded larger than the destination's capacity, or (for an empty
//                 destination) more than kMaxDecodePixels
// Writers write to "<path>.tmp", fsync, then rename (and fsync the directory),
// so no reader ever sees a half-written file; the tmp file is removed on
// failure. Output is deterministic: the same pixels give the same bytes.
//
// Thread-safety: every function may be called from several threads at once.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>

#include "core/atomic_file.h"  // write_file_atomically, for callers writing JSON beside images
#include "core/error.h"
#include "core/frame.h"

namespace boothscan::core {

// Refuse to allocate more than this for an empty destination (a corrupt
// header must not turn into a multi-gigabyte allocation).
inline constexpr std::size_t kMaxDecodePixels = std::size_t{1} << 26;

// Optional size check made from the header, before any pixel is decoded.
// 0 = any. `by` names who expects the size in the message
// ("x.png: image is 320x240 but the depth intrinsics say 640x480").
struct ExpectedSize {
  int width = 0;
  int height = 0;
  const char* by = nullptr;  // e.g. "the depth intrinsics"; nullptr = "the caller"
};

// 16-bit greyscale PNG, values as stored (millimetres for depth). PNG keeps
// 16-bit samples big-endian; they are returned in host order.
Result<void> read_png16(const std::filesystem::path& path, DepthImage& into, ExpectedSize expect = {});
Result<void> write_png16(const std::filesystem::path& path, DepthView image);

// 8-bit greyscale PNG (labels, masks, 8-bit depth); 1/2/4-bit grey is widened
// to 0..255.
Result<void> read_png8(const std::filesystem::path& path, GreyImage& into, ExpectedSize expect = {});
Result<void> write_png8(const std::filesystem::path& path, GreyView image);

// Colour: PNG or JPEG, told apart by their magic bytes, not the file name.
// Every PNG colour type is expanded to BGR8: grey (any bit depth) is copied to
// all three channels, palette is looked up, alpha is dropped (not composited),
// 16-bit samples are scaled to 8 bits. Interlaced PNGs are accepted.
// write_png_color writes 8-bit RGB; write_jpeg_color baseline 4:2:0 JPEG.
Result<void> read_color(const std::filesystem::path& path, ColorImage& into, ExpectedSize expect = {});
Result<void> write_png_color(const std::filesystem::path& path, ColorView image);
Result<void> write_jpeg_color(const std::filesystem::path& path, ColorView image, int quality = 92);

// In-memory decoders (for MJPG frames and fuzzing). `what` names the source in errors.
Result<void> decode_png16(std::span<const std::uint8_t> bytes, DepthImage& into, const char* what = "<memory>");
Result<void> decode_color(std::span<const std::uint8_t> bytes, ColorImage& into, const char* what = "<memory>");
// JPEG into a caller-owned view of exactly the JPEG's size (InvalidInput
// otherwise); any stride >= width * 3. Allocates nothing after the first call
// on a thread (the decompressor handle is kept per thread).
Result<void> decode_jpeg_into(std::span<const std::uint8_t> bytes, ColorMutView into, const char* what = "<memory>");


}  // namespace boothscan::core
