// tests/fuzz/fuzz_input.h — reads structured choices (sizes, strides,
// formats, numbers) off the front of a libFuzzer input; what is left is the
// payload. Running out of bytes yields zeros, never an error.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>

namespace boothscan::fuzz {

class FuzzInput {
 public:
  FuzzInput(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  template <class T>
  T take() {
    T v{};
    const std::size_t n = size_ < sizeof(T) ? size_ : sizeof(T);
    if (n) std::memcpy(&v, data_, n);
    data_ += n;
    size_ -= n;
    return v;
  }
  // An integer in [lo, hi].
  int take_int(int lo, int hi) {
    const auto v = take<std::uint32_t>();
    return lo + static_cast<int>(v % static_cast<std::uint32_t>(hi - lo + 1));
  }
  // Any double, including NaN, infinities and denormals.
  double take_double() { return take<double>(); }
  std::span<const std::uint8_t> rest() const { return {data_, size_}; }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
};

}  // namespace boothscan::fuzz
