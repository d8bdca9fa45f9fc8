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
//                 ("8-bit PNG where 16-bit depth is expected"), wrong channels
//   LimitExceeded larger than the destination's capacity
// Writers write to "<path>.tmp", fsync, then rename, so no reader ever sees a
// half-written file.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "core/error.h"
#include "core/frame.h"

namespace boothscan::core {

// 16-bit greyscale PNG, values as stored (millimetres for depth).
Result<void> read_png16(const std::filesystem::path& path, DepthImage& into);
Result<void> write_png16(const std::filesystem::path& path, DepthView image);

// 8-bit greyscale PNG (labels, masks, 8-bit depth).
Result<void> read_png8(const std::filesystem::path& path, GreyImage& into);
Result<void> write_png8(const std::filesystem::path& path, GreyView image);

// Colour: PNG (8-bit RGB, RGBA or grey, expanded to BGR) or JPEG, told apart by
// their magic bytes, not the file name.
Result<void> read_color(const std::filesystem::path& path, ColorImage& into);
Result<void> write_png_color(const std::filesystem::path& path, ColorView image);
Result<void> write_jpeg_color(const std::filesystem::path& path, ColorView image, int quality = 92);

// In-memory decoders (for MJPG frames and fuzzing). `what` names the source in errors.
Result<void> decode_png16(std::span<const std::uint8_t> bytes, DepthImage& into, const char* what = "<memory>");
Result<void> decode_color(std::span<const std::uint8_t> bytes, ColorImage& into, const char* what = "<memory>");
// JPEG into a caller-owned view of exactly the JPEG's size (InvalidInput otherwise).
Result<void> decode_jpeg_into(std::span<const std::uint8_t> bytes, ColorMutView into, const char* what = "<memory>");

}  // namespace boothscan::core
