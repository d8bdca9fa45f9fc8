// core/lift.h — stage 5's lift: 2D triangulation in depth-image pixels -> the
// 3D Mesh (DESIGN.md §3, stage 5).
//
// Each point with depth becomes a vertex at X=(u-cx)z/fx, Y=(v-cy)z/fy, Z=z,
// z = depth_mm / 1000 (metres, depth camera frame: x right, y down, z away).
// Pinhole only: the distortion coefficients of the Intrinsics are not applied
// (u, v are taken as undistorted pixel positions). Each vertex keeps its pixel
// position and kind; occluder = 0.
//
// Triangles are index triples into `points`, in either orientation. Each face
// is oriented from its signed area in the image (x right, y down) so that its
// normal points toward the camera (negative z on a frontal surface). Skipped,
// and counted in LiftStats, are triangles with a vertex without depth
// (depth_mm <= 0 or not finite), with zero image area, or that OpenMesh refuses
// (they would make an edge non-manifold). A point without depth gets no vertex.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "core/error.h"
#include "core/frame.h"
#include "core/limits.h"
#include "core/mesh.h"

namespace boothscan::core {

struct LiftPoint {
  float u = 0.f, v = 0.f;   // depth-image pixels (integer or sub-pixel)
  float depth_mm = 0.f;     // <= 0 or not finite = no depth
  VertexKind kind = VertexKind::Sample;
};

using LiftTriangle = std::array<std::int32_t, 3>;  // indices into the points

struct LiftStats {
  int vertices = 0;
  int faces = 0;
  int skipped_no_depth = 0;     // triangles with a vertex without depth
  int skipped_degenerate = 0;   // zero image area
  int skipped_nonmanifold = 0;  // refused by the mesh (non-manifold)
};

class Lifter {
 public:
  // Scratch for up to max_samples + max_contour_points points.
  explicit Lifter(const Limits& limits);

  // Empties `mesh` (clean_keep_reservation: reserve it once with reserve_mesh)
  // and fills it. Errors: InvalidInput (intrinsics not valid, an index out of
  // range), LimitExceeded (more points than core.limits.max_samples +
  // core.limits.max_contour_points, more triangles than core.limits.max_triangles).
  // Allocates nothing on a mesh reserved from the same Limits.
  Result<LiftStats> run(std::span<const LiftPoint> points, std::span<const LiftTriangle> triangles,
                        const Intrinsics& intrinsics, Mesh& mesh);

  // After run(): the vertex of each point (invalid handle where it had no depth).
  std::span<const Mesh::VertexHandle> vertex_of_point() const noexcept {
    return {vertex_of_point_.data(), points_};
  }

 private:
  std::vector<Mesh::VertexHandle> vertex_of_point_;
  std::size_t points_ = 0;
  int max_triangles_ = 0;
};

}  // namespace boothscan::core
