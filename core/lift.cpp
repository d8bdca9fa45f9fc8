#include "core/lift.h"

#include <cmath>
#include <string>

namespace boothscan::core {

Lifter::Lifter(const Limits& limits)
    : vertex_of_point_(static_cast<std::size_t>(limits.max_samples + limits.max_contour_points)),
      max_triangles_(limits.max_triangles) {}

Result<LiftStats> Lifter::run(std::span<const LiftPoint> points, std::span<const LiftTriangle> triangles,
                              const Intrinsics& intrinsics, Mesh& mesh) {
  points_ = 0;
  if (!intrinsics.valid()) return fail(Errc::InvalidInput, "lift: depth intrinsics are not valid");
  if (points.size() > vertex_of_point_.size())
    return fail(Errc::LimitExceeded, "lift: " + std::to_string(points.size()) +
                                         " points exceed core.limits.max_samples + core.limits.max_contour_points (" +
                                         std::to_string(vertex_of_point_.size()) + ")");
  if (triangles.size() > static_cast<std::size_t>(max_triangles_))
    return fail(Errc::LimitExceeded, "lift: " + std::to_string(triangles.size()) +
                                         " triangles exceed core.limits.max_triangles (" +
                                         std::to_string(max_triangles_) + ")");
  const auto n = static_cast<std::int64_t>(points.size());
  for (std::size_t t = 0; t < triangles.size(); ++t)
    for (auto i : triangles[t])
      if (i < 0 || i >= n)
        return fail(Errc::InvalidInput, "lift: triangle " + std::to_string(t) + " has index " +
                                            std::to_string(i) + " outside the " + std::to_string(n) + " points");

  mesh.clean_keep_reservation();
  LiftStats stats;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const LiftPoint& p = points[i];
    if (!(p.depth_mm > 0.f) || !std::isfinite(p.depth_mm)) {
      vertex_of_point_[i] = Mesh::VertexHandle();
      continue;
    }
    const double z = static_cast<double>(p.depth_mm) * 1e-3;
    const Mesh::Point x((p.u - intrinsics.cx) * z / intrinsics.fx, (p.v - intrinsics.cy) * z / intrinsics.fy, z);
    const auto vh = mesh.add_vertex(x);
    auto& data = mesh.data(vh);
    data.pixel = OpenMesh::Vec2f(p.u, p.v);
    data.kind = p.kind;
    data.occluder = 0;
    vertex_of_point_[i] = vh;
    ++stats.vertices;
  }
  points_ = points.size();

  for (const auto& t : triangles) {
    Mesh::VertexHandle v[3];
    bool depth = true;
    for (int k = 0; k < 3; ++k) {
      v[k] = vertex_of_point_[static_cast<std::size_t>(t[k])];
      depth = depth && v[k].is_valid();
    }
    if (!depth) {
      ++stats.skipped_no_depth;
      continue;
    }
    // With y down, a negative image cross product maps (X ~ u, Y ~ v at z > 0)
    // to a 3D normal with negative z, i.e. toward the camera.
    const LiftPoint &a = points[static_cast<std::size_t>(t[0])], &b = points[static_cast<std::size_t>(t[1])],
                    &c = points[static_cast<std::size_t>(t[2])];
    const double cross = (static_cast<double>(b.u) - a.u) * (static_cast<double>(c.v) - a.v) -
                         (static_cast<double>(b.v) - a.v) * (static_cast<double>(c.u) - a.u);
    if (cross == 0.0 || v[0] == v[1] || v[1] == v[2] || v[0] == v[2]) {
      ++stats.skipped_degenerate;
      continue;
    }
    if (cross > 0.0) std::swap(v[1], v[2]);
    const auto fh = mesh.add_face(v[0], v[1], v[2]);
    if (!fh.is_valid()) {
      ++stats.skipped_nonmanifold;
      continue;
    }
    mesh.data(fh).hole = 0;
    ++stats.faces;
  }
  return stats;
}

}  // namespace boothscan::core
