#include "tools/synth/ray_cast.h"

#include <algorithm>
#include <cmath>

namespace boothscan::synth {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// Per-primitive constants of the ray equations (the camera centre is the
// origin of every ray, so everything that depends only on it is hoisted).
struct Prepared {
  Shape shape;
  // Ellipsoid in its unit-sphere space: q(t) = o + t M d, |q| = 1.
  Mat3 to_unit;
  Vec3 o_unit;
  double o_unit_c = 0;  // |o|^2 - 1
  // Capsule: segment a..b, radius r.
  Vec3 a, b, ba;
  double r = 0, r2 = 0, baba = 0, baoa = 0, oaoa = 0;
};

Prepared prepare(const Primitive& p) {
  Prepared q;
  q.shape = p.shape;
  if (p.shape == Shape::Ellipsoid) {
    const Mat3 rt = p.axes.transposed();
    Mat3 s_inv;
    s_inv.m[0][0] = 1.0 / p.radii.x;
    s_inv.m[1][1] = 1.0 / p.radii.y;
    s_inv.m[2][2] = 1.0 / p.radii.z;
    q.to_unit = s_inv * rt;
    q.o_unit = q.to_unit * (-p.a);
    q.o_unit_c = dot(q.o_unit, q.o_unit) - 1.0;
  } else {
    q.a = p.a;
    q.b = p.b;
    q.ba = p.b - p.a;
    q.r = p.radius;
    q.r2 = p.radius * p.radius;
    q.baba = dot(q.ba, q.ba);
    const Vec3 oa = -p.a;
    q.baoa = dot(q.ba, oa);
    q.oaoa = dot(oa, oa);
  }
  return q;
}

// Nearest hit in front of the camera along d, or +inf.
double intersect(const Prepared& q, Vec3 d) {
  if (q.shape == Shape::Ellipsoid) {
    const Vec3 du = q.to_unit * d;
    const double A = dot(du, du), B = dot(q.o_unit, du);
    const double h = B * B - A * q.o_unit_c;
    if (h < 0) return kInf;
    const double t = (-B - std::sqrt(h)) / A;
    return t > 0 ? t : kInf;
  }
  // Capsule = infinite cylinder clipped to the segment, plus two end spheres.
  // The capsule lies inside the cylinder, so a cylinder miss is a capsule miss.
  const Vec3 oa = -q.a;
  const double bard = dot(q.ba, d), rdoa = dot(d, oa), dd = dot(d, d);
  const double A = q.baba * dd - bard * bard;
  const double B = q.baba * rdoa - q.baoa * bard;
  const double C = q.baba * q.oaoa - q.baoa * q.baoa - q.r2 * q.baba;
  const double h = B * B - A * C;
  if (h < 0) return kInf;
  if (A > 1e-12) {
    const double t = (-B - std::sqrt(h)) / A;
    const double y = q.baoa + t * bard;
    if (y > 0 && y < q.baba) return t > 0 ? t : kInf;
  }
  // Nearest end sphere: which cap the ray meets first depends on where it left the cylinder.
  double best = kInf;
  for (const Vec3& c : {q.a, q.b}) {
    const Vec3 oc = -c;
    const double b2 = dot(d, oc), c2 = dot(oc, oc) - q.r2;
    const double h2 = b2 * b2 - dd * c2;
    if (h2 < 0) continue;
    const double t = (-b2 - std::sqrt(h2)) / dd;
    if (t > 0 && t < best) best = t;
  }
  return best;
}

Hit booth_hit(const Booth& booth, Vec3 d) {
  Hit hit;
  if (booth.wall) hit = {static_cast<float>(booth.wall_z_m), kHitWall};
  if (booth.floor && d.y > 1e-9) {
    const double t = booth.floor_y_m / d.y;
    if (t < hit.z_m) hit = {static_cast<float>(t), kHitFloor};
  }
  return hit;
}

}  // namespace

ScreenBox screen_box(const Primitive& p, const core::Intrinsics& k) {
  Vec3 lo, hi;
  if (p.shape == Shape::Ellipsoid) {
    // Half extent of a rotated ellipsoid along world axis i: |row_i(R S)|.
    double e[3];
    for (int i = 0; i < 3; ++i) {
      const double x = p.axes.m[i][0] * p.radii.x, y = p.axes.m[i][1] * p.radii.y, z = p.axes.m[i][2] * p.radii.z;
      e[i] = std::sqrt(x * x + y * y + z * z);
    }
    lo = p.a - Vec3{e[0], e[1], e[2]};
    hi = p.a + Vec3{e[0], e[1], e[2]};
  } else {
    lo = {std::min(p.a.x, p.b.x) - p.radius, std::min(p.a.y, p.b.y) - p.radius, std::min(p.a.z, p.b.z) - p.radius};
    hi = {std::max(p.a.x, p.b.x) + p.radius, std::max(p.a.y, p.b.y) + p.radius, std::max(p.a.z, p.b.z) + p.radius};
  }
  ScreenBox box{0, 0, k.width - 1, k.height - 1};
  if (lo.z <= 1e-3) return box;
  double u0 = 1e30, u1 = -1e30, v0 = 1e30, v1 = -1e30;
  for (int c = 0; c < 8; ++c) {
    const Vec3 q{(c & 1) ? hi.x : lo.x, (c & 2) ? hi.y : lo.y, (c & 4) ? hi.z : lo.z};
    const double u = k.fx * q.x / q.z + k.cx, v = k.fy * q.y / q.z + k.cy;
    u0 = std::min(u0, u);
    u1 = std::max(u1, u);
    v0 = std::min(v0, v);
    v1 = std::max(v1, v);
  }
  box.x0 = std::max(0, static_cast<int>(std::floor(u0)) - 1);
  box.y0 = std::max(0, static_cast<int>(std::floor(v0)) - 1);
  box.x1 = std::min(k.width - 1, static_cast<int>(std::ceil(u1)) + 1);
  box.y1 = std::min(k.height - 1, static_cast<int>(std::ceil(v1)) + 1);
  return box;
}

void cast_scene(const Scene& scene, const core::Intrinsics& k, PrimitiveMask skip, HitBuffer& out) {
  out.width = k.width;
  out.height = k.height;
  out.hits.resize(static_cast<std::size_t>(k.width) * static_cast<std::size_t>(k.height));
  const bool any_booth = scene.booth.wall || scene.booth.floor;
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u)
      out.hits[static_cast<std::size_t>(v) * k.width + u] = any_booth ? booth_hit(scene.booth, pixel_ray(k, u, v)) : Hit{};
  const int n = static_cast<int>(std::min<std::size_t>(scene.primitives.size(), kMaxPrimitives));
  for (int i = 0; i < n; ++i) {
    if (skip & (PrimitiveMask{1} << i)) continue;
    const Primitive& p = scene.primitives[static_cast<std::size_t>(i)];
    const Prepared q = prepare(p);
    const ScreenBox box = screen_box(p, k);
    for (int v = box.y0; v <= box.y1; ++v) {
      Hit* row = &out.hits[static_cast<std::size_t>(v) * k.width];
      for (int u = box.x0; u <= box.x1; ++u) {
        const double t = intersect(q, pixel_ray(k, u, v));
        if (t < row[u].z_m) row[u] = {static_cast<float>(t), static_cast<std::uint8_t>(i)};
      }
    }
  }
}

Hit cast_pixel(const Scene& scene, const core::Intrinsics& k, int u, int v, PrimitiveMask skip) {
  const Vec3 d = pixel_ray(k, u, v);
  Hit hit = booth_hit(scene.booth, d);
  const int n = static_cast<int>(std::min<std::size_t>(scene.primitives.size(), kMaxPrimitives));
  for (int i = 0; i < n; ++i) {
    if (skip & (PrimitiveMask{1} << i)) continue;
    const double t = intersect(prepare(scene.primitives[static_cast<std::size_t>(i)]), d);
    if (t < hit.z_m) hit = {static_cast<float>(t), static_cast<std::uint8_t>(i)};
  }
  return hit;
}

Vec3 surface_normal(const Primitive& p, Vec3 x) {
  if (p.shape == Shape::Ellipsoid) {
    const Vec3 l = p.axes.transposed() * (x - p.a);
    const Vec3 g{l.x / (p.radii.x * p.radii.x), l.y / (p.radii.y * p.radii.y), l.z / (p.radii.z * p.radii.z)};
    return normalized(p.axes * g);
  }
  const Vec3 ba = p.b - p.a;
  const double h = std::clamp(dot(x - p.a, ba) / dot(ba, ba), 0.0, 1.0);
  return normalized(x - (p.a + h * ba));
}

PrimitiveMask mask_of(const std::vector<Primitive>& primitives, const std::vector<Part>& parts) {
  PrimitiveMask m = 0;
  for (std::size_t i = 0; i < primitives.size() && i < kMaxPrimitives; ++i)
    for (Part p : parts)
      if (primitives[i].part == p) m |= PrimitiveMask{1} << i;
  return m;
}

}  // namespace boothscan::synth
