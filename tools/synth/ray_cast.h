// tools/synth/ray_cast.h — closed-form ray casting of the body primitives and
// the booth planes through a pinhole camera, one ray per pixel.
//
// The ray of pixel (u, v) is d = ((u - cx)/fx, (v - cy)/fy, 1) from the camera
// centre, so the ray parameter of a hit is its depth z in metres (the pixel
// convention of DESIGN.md §3: X = (u - cx) z / fx). Each primitive is only
// tested inside its projected screen-space bounding box.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "core/frame.h"
#include "tools/synth/body_model.h"

namespace boothscan::synth {

// The booth behind the person, camera frame. Planes are infinite.
struct Booth {
  bool wall = false;
  double wall_z_m = 0;   // the back wall is the plane z = wall_z_m
  bool floor = false;
  double floor_y_m = 0;  // the floor is the plane y = floor_y_m (y down: below the camera)
};

// Surface ids in a hit buffer besides primitive indices.
inline constexpr std::uint8_t kHitNone = 255;
inline constexpr std::uint8_t kHitWall = 254;
inline constexpr std::uint8_t kHitFloor = 253;
inline constexpr int kMaxPrimitives = 32;  // primitive indices fit a 32-bit mask

struct Scene {
  std::vector<Primitive> primitives;  // at most kMaxPrimitives
  Booth booth;
};

// Bit i set = primitive i is left out of the cast (hidden-surface renders).
using PrimitiveMask = std::uint32_t;

// The primitives (of the first kMaxPrimitives) whose part is one of `parts`.
PrimitiveMask mask_of(const std::vector<Primitive>& primitives, const std::vector<Part>& parts);

struct Hit {
  float z_m = std::numeric_limits<float>::infinity();
  std::uint8_t id = kHitNone;  // primitive index, kHitWall, kHitFloor or kHitNone
};

// Per-pixel nearest hits, row-major, width*height.
struct HitBuffer {
  int width = 0, height = 0;
  std::vector<Hit> hits;
  const Hit& at(int x, int y) const { return hits[static_cast<std::size_t>(y) * width + x]; }
};

// Inclusive pixel rectangle; empty when x0 > x1.
struct ScreenBox {
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;
};

// Bounding box of the primitive's projection, clipped to the image (a
// primitive reaching behind the camera gets the whole image).
ScreenBox screen_box(const Primitive& primitive, const core::Intrinsics& k);

// Casts every pixel of k.width x k.height against the scene minus `skip`.
// `out` is resized to fit (allocates only when it grows).
void cast_scene(const Scene& scene, const core::Intrinsics& k, PrimitiveMask skip, HitBuffer& out);

// One pixel, same rules as cast_scene.
Hit cast_pixel(const Scene& scene, const core::Intrinsics& k, int u, int v, PrimitiveMask skip);

// The ray direction of pixel (u, v) (z component 1).
inline Vec3 pixel_ray(const core::Intrinsics& k, double u, double v) {
  return {(u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0};
}

// Outward unit normal of a primitive at a point on (or very near) its surface.
Vec3 surface_normal(const Primitive& primitive, Vec3 p);

}  // namespace boothscan::synth
