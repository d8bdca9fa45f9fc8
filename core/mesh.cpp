#include "core/mesh.h"

#include <cstddef>

#include "core/loop_outline.h"

namespace boothscan::core {

MeshCapacity mesh_capacity(const Limits& limits) {
  // Every vertex is a sample, a silhouette point or one added while filling
  // holes; a triangulation has at most ~2 faces and ~3 edges per vertex.
  const auto faces = static_cast<std::size_t>(limits.max_triangles);
  const auto vertices = static_cast<std::size_t>(limits.max_samples + limits.max_contour_points) +
                        static_cast<std::size_t>(limits.max_holes) *
                            (static_cast<std::size_t>(limits.max_loop_vertices) * 2 + kMaxOutlineVerticesPerLoop);
  return {vertices, faces * 3 / 2 + vertices, faces};
}

void reserve_mesh(Mesh& mesh, const Limits& limits) {
  const MeshCapacity c = mesh_capacity(limits);
  mesh.reserve(c.vertices, c.edges, c.faces);
}

}  // namespace boothscan::core
