// core/frame.h — frame types shared by core/, hal/, daemon/ and tools/.
//
// Depth is uint16 millimetres, 0 = no data. Colour is 8-bit BGR (OpenCV's
// order). ImageView is a non-owning, non-copying window onto pixels (any
// stride); Image owns its pixels and is sized once, then reused: reshape()
// never allocates, so a preallocated Image keeps fixed memory.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <vector>

namespace boothscan::core {

struct Bgr8 {
  std::uint8_t b = 0, g = 0, r = 0;
  friend bool operator==(const Bgr8&, const Bgr8&) = default;
};
static_assert(sizeof(Bgr8) == 3, "Bgr8 must be packed for interop with CV_8UC3");

// An integer pixel position (x right, y down).
struct PixelPoint {
  std::int32_t x = 0, y = 0;
  friend bool operator==(const PixelPoint&, const PixelPoint&) = default;
};

// A window onto width x height pixels; row y starts at data + y * stride_bytes.
// Pixel may be const-qualified for read-only views.
template <class Pixel>
struct ImageView {
  Pixel* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride_bytes = 0;  // >= width * sizeof(Pixel)

  bool empty() const noexcept { return data == nullptr || width <= 0 || height <= 0; }
  Pixel* row(int y) const noexcept {
    using Byte = std::conditional_t<std::is_const_v<Pixel>, const std::byte, std::byte>;
    return reinterpret_cast<Pixel*>(reinterpret_cast<Byte*>(data) + y * stride_bytes);
  }
  Pixel& at(int x, int y) const noexcept { return row(y)[x]; }
  // A read-only view of the same pixels.
  operator ImageView<const Pixel>() const noexcept { return {data, width, height, stride_bytes}; }
};

using DepthView = ImageView<const std::uint16_t>;
using DepthMutView = ImageView<std::uint16_t>;
using ColorView = ImageView<const Bgr8>;
using ColorMutView = ImageView<Bgr8>;
using GreyView = ImageView<const std::uint8_t>;
using GreyMutView = ImageView<std::uint8_t>;

// Owning image with tightly packed rows. allocate() sets the capacity (the
// only call that allocates); reshape() changes the size within it.
template <class Pixel>
class Image {
 public:
  Image() = default;
  Image(int width, int height) { allocate(width, height); }

  // Allocates exactly width*height pixels (zeroed) and sets that size.
  void allocate(int width, int height) {
    pixels_.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), Pixel{});
    width_ = width;
    height_ = height;
  }
  // Sets the size without allocating. Returns false (and changes nothing)
  // when width*height exceeds the capacity. Pixel values are unspecified.
  [[nodiscard]] bool reshape(int width, int height) noexcept {
    if (width < 0 || height < 0 ||
        static_cast<std::size_t>(width) * static_cast<std::size_t>(height) > pixels_.size())
      return false;
    width_ = width;
    height_ = height;
    return true;
  }
  std::size_t capacity() const noexcept { return pixels_.size(); }
  int width() const noexcept { return width_; }
  int height() const noexcept { return height_; }
  bool empty() const noexcept { return width_ <= 0 || height_ <= 0; }

  ImageView<Pixel> view() noexcept { return {pixels_.data(), width_, height_, stride()}; }
  ImageView<const Pixel> view() const noexcept { return {pixels_.data(), width_, height_, stride()}; }
  Pixel& at(int x, int y) noexcept { return pixels_[static_cast<std::size_t>(y) * width_ + x]; }
  const Pixel& at(int x, int y) const noexcept { return pixels_[static_cast<std::size_t>(y) * width_ + x]; }
  Pixel* data() noexcept { return pixels_.data(); }
  const Pixel* data() const noexcept { return pixels_.data(); }

 private:
  std::ptrdiff_t stride() const noexcept { return static_cast<std::ptrdiff_t>(width_ * sizeof(Pixel)); }
  std::vector<Pixel> pixels_;
  int width_ = 0;
  int height_ = 0;
};

using DepthImage = Image<std::uint16_t>;
using ColorImage = Image<Bgr8>;
using GreyImage = Image<std::uint8_t>;

// Pinhole intrinsics in pixels. Distortion (k1, k2, p1, p2, k3, OpenCV's
// order) is optional; all zero means none.
struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;
  std::array<double, 5> distortion{};

  // True when focal lengths are finite and positive, the centre finite and
  // the size positive.
  bool valid() const noexcept;
  // The pixel {column, row} nearest to where the camera-frame point (x, y, z)
  // projects (pinhole, no distortion; any length unit). Precondition: z > 0.
  // Not checked against width x height.
  std::array<int, 2> nearest_pixel(double x, double y, double z) const noexcept;
  friend bool operator==(const Intrinsics&, const Intrinsics&) = default;
};

// How colour relates to depth: either the same pixel grid (registered), or a
// rigid transform X_color = R * X_depth + t (metres, row-major R).
struct Registration {
  bool registered = true;
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::array<double, 3> translation_m{0, 0, 0};
  friend bool operator==(const Registration&, const Registration&) = default;
};

// One depth frame with its capture metadata (timestamps monotonic, microseconds).
struct DepthFrame {
  DepthImage depth_mm;
  std::int64_t t_us = 0;
  std::uint32_t sequence = 0;
};

struct ColorFrame {
  ColorImage bgr;
  std::int64_t t_us = 0;
  std::uint32_t sequence = 0;
};

}  // namespace boothscan::core
