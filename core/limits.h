// core/limits.h — the sizes every fixed-memory structure of core/ is built
// from (DESIGN.md §4). Reconstructor and each stage allocate from these once,
// at construction; an input beyond one is Errc::LimitExceeded naming the
// config key below, never a reallocation.
#pragma once

namespace boothscan::core {

struct Limits {
  int max_width = 1280;            // core.limits.max_width, pixels
  int max_height = 720;            // core.limits.max_height, pixels
  int max_frames = 64;             // core.limits.max_frames, colour frames in one capture
  int max_samples = 60000;         // core.limits.max_samples, sample points (quadtree + silhouette)
  int max_contour_points = 20000;  // core.limits.max_contour_points, resampled silhouette points
  int max_triangles = 120000;      // core.limits.max_triangles, mesh faces (including filled holes)
  int max_loop_vertices = 2000;    // core.limits.max_loop_vertices, vertices of one hole loop
  int max_holes = 16;              // core.limits.max_holes, hole loops filled in one capture
  friend bool operator==(const Limits&, const Limits&) = default;
};

}  // namespace boothscan::core
