// core/smooth.h — stage 10, smooth: Taubin (1995) lambda|mu smoothing with the
// uniform Laplacian of the paper's eq. 3, L(p_i) = (1/n_i) sum_j (p_j - p_i)
// over the n_i neighbours of p_i.
//
// One iteration is a shrinking step p += lambda L(p) followed by an inflating
// step p += mu L(p) (mu < -lambda < 0), which damps high frequencies (noise)
// and leaves low ones (the body's shape) without the shrinkage of plain
// Laplacian smoothing (mu = 0). Each step reads the previous positions only
// (Jacobi), so the result does not depend on vertex order.
#pragma once

#include <vector>

#include "core/error.h"
#include "core/limits.h"
#include "core/mesh.h"

namespace boothscan::core {

struct SmoothParams {
  double lambda = 0.5;       // (0, 1]
  double mu = -0.53;         // [-1, 0]; 0 = plain Laplacian smoothing
  int iterations = 4;        // lambda|mu pairs, 0..1000
  bool fix_boundary = true;  // boundary vertices keep their positions
};

class Smoother {
 public:
  // Position scratch for the largest mesh `limits` allow (as reserve_mesh).
  explicit Smoother(const Limits& limits);

  // Smooths every vertex of `mesh` in place (isolated vertices stay).
  // Errors: InvalidInput (parameters out of range), LimitExceeded (more
  // vertices than reserve_mesh gives for these limits: core.limits.max_samples
  // + core.limits.max_contour_points + 2 * core.limits.max_holes *
  // core.limits.max_loop_vertices). Allocates nothing.
  Result<void> run(Mesh& mesh, const SmoothParams& params);

 private:
  void step(Mesh& mesh, double factor, bool fix_boundary);
  std::vector<OpenMesh::Vec3d> next_;
};

}  // namespace boothscan::core
