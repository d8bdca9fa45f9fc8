#include "tools/synth/shading.h"

#include <algorithm>
#include <cmath>

namespace boothscan::synth {
namespace {

struct Rgb {
  double r, g, b;
};
Rgb scale(Rgb a, double s) { return {a.r * s, a.g * s, a.b * s}; }

// x modulo period, in [0, period).
double wrap(double x, double period) { return x - period * std::floor(x / period); }

// 1 inside the first half of each period of x (metres), else 0.
double band(double x, double period_m) {
  const double f = x / period_m - std::floor(x / period_m);
  return f < 0.5 ? 1.0 : 0.0;
}

constexpr Rgb kSkin{0.86, 0.64, 0.52};
constexpr Rgb kHandSkin{0.90, 0.62, 0.55};
constexpr Rgb kHair{0.22, 0.14, 0.08};
constexpr Rgb kShirtLight{0.95, 0.92, 0.82};
constexpr Rgb kShirtMid{0.85, 0.35, 0.30};
constexpr Rgb kShirtDark{0.60, 0.08, 0.10};
constexpr Rgb kSleeve{0.20, 0.55, 0.30};
constexpr Rgb kSleeveRing{0.90, 0.90, 0.60};
constexpr Rgb kDenim{0.18, 0.26, 0.50};
constexpr Rgb kDenimLight{0.28, 0.38, 0.64};
constexpr Rgb kShoe{0.12, 0.12, 0.13};
constexpr Rgb kWall{0.78, 0.76, 0.70};
constexpr Rgb kWallLine{0.62, 0.60, 0.56};
constexpr Rgb kFloor{0.55, 0.40, 0.25};
constexpr Rgb kFloorLine{0.35, 0.24, 0.14};
constexpr Rgb kBackdrop{0.10, 0.10, 0.12};

Rgb albedo(Part part, Vec3 l) {
  switch (part) {
    case Part::Torso: {
      // Gingham: two crossing stripe sets, 5 cm period.
      const int n = static_cast<int>(band(l.x, 0.05) + band(l.y, 0.05));
      return n == 2 ? kShirtDark : n == 1 ? kShirtMid : kShirtLight;
    }
    case Part::UpperArmLeft:
    case Part::UpperArmRight:
      return wrap(l.y, 0.04) < 0.008 ? kSleeveRing : kSleeve;
    case Part::ForearmLeft:
    case Part::ForearmRight:
      // Soft bands along the forearm plus a darker stripe on one side.
      return scale(kSkin, (0.88 + 0.12 * std::sin(l.y * 2 * 3.14159265 / 0.05)) * (l.z > 0.02 ? 0.85 : 1.0));
    case Part::HandLeft:
    case Part::HandRight:
      return scale(kHandSkin, 0.9 + 0.1 * std::sin(l.y * 2 * 3.14159265 / 0.03));
    case Part::Head:
      // Hair above the brow and at the back (local z points forward out of the face).
      return (l.y > 0.035 || l.z < -0.04) ? kHair : kSkin;
    case Part::Neck:
      return scale(kSkin, 0.92);
    case Part::Pelvis:
    case Part::ThighLeft:
    case Part::ThighRight:
    case Part::ShinLeft:
    case Part::ShinRight:
      // Twill: a diagonal stripe.
      return band(l.x + l.y, 0.02) > 0 ? kDenim : kDenimLight;
    case Part::FootLeft:
    case Part::FootRight:
      return kShoe;
    case Part::Background:
      break;
  }
  return kBackdrop;
}

core::Bgr8 to_bgr(Rgb c) {
  const auto q = [](double x) { return static_cast<std::uint8_t>(std::clamp(x, 0.0, 1.0) * 255.0 + 0.5); };
  return {q(c.b), q(c.g), q(c.r)};
}

// The albedo at point p (camera frame, metres) of what `hit` struck.
Rgb albedo_at(const Scene& scene, const Hit& hit, Vec3 p) {
  if (hit.id == kHitWall) {
    const bool line = wrap(p.x, 0.5) < 0.01 || wrap(p.y, 0.5) < 0.01;
    return line ? kWallLine : kWall;
  }
  if (hit.id == kHitFloor) return wrap(p.x, 0.15) < 0.006 ? kFloorLine : kFloor;
  const Primitive& prim = scene.primitives[hit.id];
  return albedo(prim.part, prim.tex_axes.transposed() * (p - prim.tex_origin));
}

// The outward surface normal of what `hit` struck, at p.
Vec3 normal_at(const Scene& scene, const Hit& hit, Vec3 p) {
  if (hit.id == kHitWall) return {0, 0, -1};
  if (hit.id == kHitFloor) return {0, -1, 0};
  return surface_normal(scene.primitives[hit.id], p);
}

}  // namespace

core::Bgr8 shade(const Scene& scene, const core::Intrinsics& k, const Hit& hit, int u, int v, double exposure) {
  // Light from the upper left of the camera, in front of the person.
  static const Vec3 to_light = normalized({-0.4, -0.6, -1.0});
  constexpr double kAmbient = 0.35, kDiffuse = 0.65;
  if (hit.id == kHitNone) return to_bgr(scale(kBackdrop, exposure));
  const Vec3 p = static_cast<double>(hit.z_m) * pixel_ray(k, u, v);
  const Vec3 n = normal_at(scene, hit, p);
  // The pixel's footprint: kSubsamples x kSubsamples rays across the pixel
  // meet the surface's tangent plane at p (rays are (x, y, 1), so the ray
  // parameter is the depth). A footprint point farther from p than
  // kMaxFootprintPx pixels' width (a grazing view) is taken at p.
  constexpr int kSubsamples = 4;
  constexpr double kMaxFootprintPx = 3;
  const double max_step_m = kMaxFootprintPx * p.z / k.fx;
  const double pn = dot(p, n);
  Rgb base{0, 0, 0};
  for (int j = 0; j < kSubsamples; ++j)
    for (int i = 0; i < kSubsamples; ++i) {
      const Vec3 r = pixel_ray(k, u + (i + 0.5) / kSubsamples - 0.5, v + (j + 0.5) / kSubsamples - 0.5);
      const double rn = dot(r, n);
      Vec3 q = p;
      if (std::fabs(rn) > 1e-9) {
        const Vec3 on_plane = (pn / rn) * r;
        if (norm(on_plane - p) <= max_step_m) q = on_plane;
      }
      const Rgb a = albedo_at(scene, hit, q);
      base = {base.r + a.r, base.g + a.g, base.b + a.b};
    }
  base = scale(base, 1.0 / (kSubsamples * kSubsamples));
  const double light = kAmbient + kDiffuse * std::max(0.0, dot(n, to_light));
  return to_bgr(scale(base, light * exposure));
}

void shade_image(const Scene& scene, const core::Intrinsics& k, const HitBuffer& hits, double exposure,
                 core::ColorImage& out) {
  if (out.width() != k.width || out.height() != k.height) {
    if (!out.reshape(k.width, k.height)) out.allocate(k.width, k.height);
  }
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u) out.at(u, v) = shade(scene, k, hits.at(u, v), u, v, exposure);
}

}  // namespace boothscan::synth
