#include "core/mesh.h"

#include <cstddef>

namespace boothscan::core {

void reserve_mesh(Mesh& mesh, const Limits& limits) {
  // Every vertex is a sample, a silhouette point or one added while filling
  // holes; a triangulation has at most ~2 faces and ~3 edges per vertex.
  const auto faces = static_cast<std::size_t>(limits.max_triangles);
  const auto vertices = static_cast<std::size_t>(limits.max_samples + limits.max_contour_points) +
                        static_cast<std::size_t>(limits.max_holes) * limits.max_loop_vertices * 2;
  mesh.reserve(vertices, faces * 3 / 2 + vertices, faces);
}

}  // namespace boothscan::core
