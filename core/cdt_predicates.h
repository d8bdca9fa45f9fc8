// core/cdt_predicates.h — exact orientation and in-circle tests on integer
// pixel points, the only geometric decisions the triangulation makes.
//
// Coordinates are pixels of the depth image, x right, y down, each in
// 0..kMaxPixelCoordinate. In that range every value below is computed exactly
// (orientation in int64, in-circle in __int128), so ties (collinear,
// cocircular) are reported as ties, never as a rounding accident.
//
// Signs are those of the usual determinants in the (x, y) coordinates given:
// orient2d(a, b, c) > 0 when a, b, c turn from +x toward +y — clockwise as
// seen on screen, where y points down.
#pragma once

#include <cstdint>

#include "core/frame.h"

namespace boothscan::core {

inline constexpr std::int32_t kMaxPixelCoordinate = 65535;

// Twice the signed area of triangle abc: > 0, 0 (collinear), < 0. |value| < 2^33.
inline std::int64_t orient2d(PixelPoint a, PixelPoint b, PixelPoint c) {
  return std::int64_t{b.x - a.x} * (c.y - a.y) - std::int64_t{b.y - a.y} * (c.x - a.x);
}

// For a, b, c with orient2d(a, b, c) > 0: +1 when d lies strictly inside their
// circumcircle, 0 on it, -1 outside. (The sign flips when orient2d < 0.)
inline int incircle(PixelPoint a, PixelPoint b, PixelPoint c, PixelPoint d) {
  // |differences| <= 2^16, lifted terms <= 2^33, each product < 2^67.
  const std::int64_t adx = a.x - d.x, ady = a.y - d.y;
  const std::int64_t bdx = b.x - d.x, bdy = b.y - d.y;
  const std::int64_t cdx = c.x - d.x, cdy = c.y - d.y;
  const std::int64_t alift = adx * adx + ady * ady;
  const std::int64_t blift = bdx * bdx + bdy * bdy;
  const std::int64_t clift = cdx * cdx + cdy * cdy;
  const __int128 det = static_cast<__int128>(alift) * (bdx * cdy - cdx * bdy) +
                       static_cast<__int128>(blift) * (cdx * ady - adx * cdy) +
                       static_cast<__int128>(clift) * (adx * bdy - bdx * ady);
  return (det > 0) - (det < 0);
}

}  // namespace boothscan::core
