#include "tools/synth/sensor_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "tools/synth/rng.h"

namespace boothscan::synth {

SensorParams SensorParams::ideal() {
  SensorParams p;
  p.depth_noise = p.dropouts = p.edge_loss = p.flying_pixels = p.bad_pixels = false;
  p.color_noise = p.exposure_jitter = false;
  return p;
}

namespace {

bool in_range(double z_m, const SensorParams& p) { return std::isfinite(z_m) && z_m >= p.min_range_m && z_m <= p.max_range_m; }

// Box-Muller gives two independent normals per draw: pixels 2j and 2j+1 share
// draw j (halves the cost of log/cos, the bulk of the sensor's time).
class NormalPairs {
 public:
  explicit NormalPairs(const Rng& rng) : rng_(rng) {}
  double operator()(std::uint64_t i) {
    const std::uint64_t pair = i >> 1;
    if (pair != pair_) {
      pair_ = pair;
      const std::uint64_t b = rng_.bits(pair);
      const double u1 = (static_cast<double>(b >> 32) + 1.0) * 0x1.0p-32;  // (0, 1]
      const double u2 = static_cast<double>(b & 0xffffffffULL) * 0x1.0p-32;
      const double r = std::sqrt(-2.0 * std::log(u1)), a = 6.283185307179586 * u2;
      values_[0] = r * std::cos(a);
      values_[1] = r * std::sin(a);
    }
    return values_[i & 1];
  }

 private:
  const Rng& rng_;
  std::uint64_t pair_ = ~std::uint64_t{0};
  double values_[2] = {0, 0};
};

std::uint16_t to_mm(double z_mm, const SensorParams& p) {
  if (!(z_mm >= p.min_range_m * 1000.0 && z_mm <= p.max_range_m * 1000.0)) return 0;
  if (p.depth_8bit) {
    const double steps = std::round(z_mm / p.depth8_step_mm);
    if (steps < 1 || steps > 255) return 0;
    return static_cast<std::uint16_t>(steps * p.depth8_step_mm);
  }
  return static_cast<std::uint16_t>(std::min(65535.0, z_mm + 0.5));  // z_mm > 0: truncation rounds
}

}  // namespace

void ideal_depth(const float* z, int width, int height, const SensorParams& params, core::DepthMutView out) {
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const double zm = z[static_cast<std::size_t>(y) * width + x];
      // The same rounding as apply_depth_sensor, so an ideal sensor reproduces the truth exactly.
      out.at(x, y) = in_range(zm, params) ? static_cast<std::uint16_t>(std::min(65535.0, zm * 1000.0 + 0.5)) : 0;
    }
}

void apply_depth_sensor(const float* z, int width, int height, const SensorParams& p, std::uint64_t seed,
                        std::uint32_t frame, core::DepthMutView out) {
  // Range-gated millimetres first, so the neighbour tests read a plain buffer.
  thread_local std::vector<double> mm;
  mm.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
  for (std::size_t i = 0; i < mm.size(); ++i) mm[i] = in_range(z[i], p) ? z[i] * 1000.0 : 0.0;
  const auto at = [&](int x, int y) -> double { return mm[static_cast<std::size_t>(y) * width + x]; };

  const double bad_value_mm = 500.0 + 3000.0 * Rng(seed, 0, Stream::BadPixelValue).uniform(0);
  const Rng edge_rng(seed, frame, Stream::Edge), mix_rng(seed, frame, Stream::EdgeMix);
  const Rng noise_rng(seed, frame, Stream::DepthNoise), drop_rng(seed, frame, Stream::Dropout);
  // Frame 0 for every frame: the bad-pixel pattern belongs to the sensor, not the frame.
  const Rng bad_rng(seed, 0, Stream::BadPixel);
  NormalPairs noise(noise_rng);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const auto i = static_cast<std::uint64_t>(y) * static_cast<std::uint64_t>(width) + static_cast<std::uint64_t>(x);
      double zmm = at(x, y);
      if (zmm > 0 && (p.edge_loss || p.flying_pixels)) {
        // The neighbour across the largest jump decides whether this is an edge.
        double jump = 0, other = 0;
        bool beside_nothing = false;
        const int nx[4] = {x - 1, x + 1, x, x};
        const int ny[4] = {y, y, y - 1, y + 1};
        for (int n = 0; n < 4; ++n) {
          if (nx[n] < 0 || ny[n] < 0 || nx[n] >= width || ny[n] >= height) continue;
          const double zn = at(nx[n], ny[n]);
          if (zn == 0) {
            beside_nothing = true;
            continue;
          }
          if (std::abs(zn - zmm) > jump) {
            jump = std::abs(zn - zmm);
            other = zn;
          }
        }
        const bool edge = jump >= std::max(p.edge_jump_mm, 0.04 * zmm);
        if (edge || beside_nothing) {
          const double u = edge_rng.uniform(i);
          const double loss = p.edge_loss ? p.edge_loss_probability : 0.0;
          if (u < loss) {
            zmm = 0;
          } else if (edge && p.flying_pixels && u < loss + p.flying_probability) {
            // A mixed return: somewhere between the two surfaces.
            const double a = 0.15 + 0.7 * mix_rng.uniform(i);
            zmm = a * zmm + (1 - a) * other;
          }
        }
      }
      if (zmm > 0 && p.depth_noise) {
        const double zm = zmm / 1000.0;
        zmm += p.noise_sigma_mm_at_1m * zm * zm * noise(i);
      }
      if (zmm > 0 && p.dropouts && drop_rng.uniform(i) < p.dropout_fraction) zmm = 0;
      if (p.bad_pixels) {
        const double b = bad_rng.uniform(i);
        if (b < p.bad_pixel_fraction) zmm = b < 0.5 * p.bad_pixel_fraction ? 0.0 : bad_value_mm;
      }
      out.at(x, y) = zmm > 0 ? to_mm(zmm, p) : 0;
    }
}

std::uint8_t depth8_code(std::uint16_t depth_mm, double step_mm) noexcept {
  if (depth_mm == 0) return 0;
  const long steps = std::lround(depth_mm / step_mm);
  return steps >= 1 && steps <= 255 ? static_cast<std::uint8_t>(256 - steps) : 0;
}

void apply_color_sensor(core::ColorMutView image, const SensorParams& p, std::uint64_t seed, std::uint32_t frame) {
  if (!p.color_noise) return;
  const Rng rng(seed, frame, Stream::ColorNoise);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      core::Bgr8& c = image.at(x, y);
      std::uint8_t* ch[3] = {&c.b, &c.g, &c.r};
      for (int k = 0; k < 3; ++k) {
        const auto i = (static_cast<std::uint64_t>(y) * static_cast<std::uint64_t>(image.width) +
                        static_cast<std::uint64_t>(x)) * 3 + static_cast<std::uint64_t>(k);
        const double v = *ch[k] + p.color_noise_sigma * rng.normal_approx(i);
        *ch[k] = static_cast<std::uint8_t>(std::clamp(v + 0.5, 0.0, 255.0));  // truncation of v + 0.5 rounds
      }
    }
}

double frame_exposure(const SensorParams& p, std::uint64_t seed, std::uint32_t frame) {
  if (!p.exposure_jitter) return 1.0;
  return 1.0 + p.exposure_jitter_amount * (2.0 * Rng(seed, frame, Stream::Exposure).uniform(0) - 1.0);
}

}  // namespace boothscan::synth
