// tools/synth/rng.h — counter-based random numbers: every draw is a pure
// function of (seed, frame, stream, index), so a pixel's noise does not depend
// on which other effects are switched on or on the order of evaluation, and the
// same seed always gives the same bytes on every platform (no std::
// distributions, whose algorithms are implementation-defined).
#pragma once

#include <cmath>
#include <cstdint>

namespace boothscan::synth {

// Independent streams, one per effect.
enum class Stream : std::uint32_t {
  DepthNoise = 1,
  Dropout = 2,
  Edge = 3,
  EdgeMix = 4,
  BadPixel = 5,
  BadPixelValue = 6,
  ColorNoise = 7,
  Exposure = 8,
  Sway = 9,
};

// splitmix64's finaliser: a bijective 64-bit mix with full avalanche.
inline std::uint64_t mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// The draws of one (seed, frame, stream); index is usually the pixel.
class Rng {
 public:
  Rng(std::uint64_t seed, std::uint32_t frame, Stream stream)
      : key_(mix64(mix64(seed) ^ (static_cast<std::uint64_t>(frame) << 32 | static_cast<std::uint32_t>(stream)))) {}

  std::uint64_t bits(std::uint64_t index) const { return mix64(key_ ^ mix64(index)); }
  // Uniform in [0, 1) with 53 random bits.
  double uniform(std::uint64_t index) const { return static_cast<double>(bits(index) >> 11) * 0x1.0p-53; }
  // Standard normal: Box-Muller on the two 32-bit halves of one draw.
  double normal(std::uint64_t index) const {
    const std::uint64_t b = bits(index);
    const double u1 = (static_cast<double>(b >> 32) + 1.0) * 0x1.0p-32;  // (0, 1]
    const double u2 = static_cast<double>(b & 0xffffffffULL) * 0x1.0p-32;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  // Cheap near-normal (mean 0, variance 1): the sum of four 16-bit uniforms
  // (Irwin-Hall), for colour noise where the tails do not matter.
  double normal_approx(std::uint64_t index) const {
    const std::uint64_t b = bits(index);
    const double sum = static_cast<double>((b & 0xffff) + ((b >> 16) & 0xffff) + ((b >> 32) & 0xffff) + (b >> 48));
    return (sum * (1.0 / 65536.0) - 2.0) * 1.7320508075688772;
  }

 private:
  std::uint64_t key_;
};

}  // namespace boothscan::synth
