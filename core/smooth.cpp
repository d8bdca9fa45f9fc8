#include "core/smooth.h"

#include <cmath>
#include <string>

namespace boothscan::core {

Smoother::Smoother(const Limits& limits)
    // The vertex count reserve_mesh (core/mesh.cpp) reserves for these limits.
    : next_(static_cast<std::size_t>(limits.max_samples + limits.max_contour_points) +
            static_cast<std::size_t>(limits.max_holes) * static_cast<std::size_t>(limits.max_loop_vertices) * 2) {}

Result<void> Smoother::run(Mesh& mesh, const SmoothParams& params) {
  if (!(params.lambda > 0 && params.lambda <= 1) || !(params.mu >= -1 && params.mu <= 0) || params.iterations < 0 ||
      params.iterations > 1000)
    return fail(Errc::InvalidInput, "smooth: parameters out of range (lambda " + std::to_string(params.lambda) +
                                        " in (0,1], mu " + std::to_string(params.mu) + " in [-1,0], iterations " +
                                        std::to_string(params.iterations) + " in 0..1000)");
  if (mesh.n_vertices() > next_.size())
    return fail(Errc::LimitExceeded,
                "smooth: " + std::to_string(mesh.n_vertices()) + " vertices exceed the " +
                    std::to_string(next_.size()) +
                    " that core.limits.max_samples + max_contour_points + 2 * max_holes * max_loop_vertices allow");
  for (int it = 0; it < params.iterations; ++it) {
    step(mesh, params.lambda, params.fix_boundary);
    if (params.mu != 0) step(mesh, params.mu, params.fix_boundary);
  }
  return {};
}

void Smoother::step(Mesh& mesh, double factor, bool fix_boundary) {
  const std::size_t n = mesh.n_vertices();
  for (std::size_t i = 0; i < n; ++i) {
    const Mesh::VertexHandle vh(static_cast<int>(i));
    const auto& p = mesh.point(vh);
    next_[i] = p;
    if (mesh.status(vh).deleted() || (fix_boundary && mesh.is_boundary(vh))) continue;
    OpenMesh::Vec3d sum(0, 0, 0);
    int count = 0;
    for (auto nb : mesh.vv_range(vh)) {
      sum += mesh.point(nb);
      ++count;
    }
    if (count > 0) next_[i] = p + factor * (sum / count - p);
  }
  for (std::size_t i = 0; i < n; ++i) mesh.set_point(Mesh::VertexHandle(static_cast<int>(i)), next_[i]);
}

}  // namespace boothscan::core
