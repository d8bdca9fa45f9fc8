// core/hole_fill.h — stage 8, fill: Liepa (2003), "Filling holes in meshes".
//
// One call fills one closed boundary loop of the Mesh:
//  1. minimum-weight triangulation by dynamic programming, weight = (largest
//     dihedral angle, total area) compared lexicographically; the angles are
//     those between new triangles and with the faces outside the loop;
//  2. refinement to the surrounding edge density (Liepa's scale attribute
//     sigma: centroid splits, then Delaunay edge swaps inside the patch);
//  3. fairing of the new interior vertices with the loop's vertices fixed:
//     uniform (umbrella) Laplacian, order 1 (membrane) or 2 (thin plate,
//     which also uses the loop's outside neighbours), solved by
//     Jacobi-preconditioned conjugate gradients on fixed arrays.
// New faces get `hole` = hole_id; new vertices kind Filled, occluder 0 and
// `pixel` = their projection through the depth intrinsics.
//
// Loop input: the loop's vertices in boundary-halfedge order, i.e. for every i
// (but bridge edges, see fill()) the mesh has a boundary halfedge (no face)
// from loop[i] to loop[(i+1) % n] —
// the order in which next_halfedge() walks the hole's boundary halfedges. The
// new faces use those halfedges, so they inherit the orientation of the
// surrounding surface (normals toward the camera on a frontal surface).
//
// Fixed memory: all scratch is sized at construction from Limits:
// the DP tables hold n(n-1)/2 entries of 10 bytes (float cosine, float area,
// uint16 split) for n = max_loop_vertices (about 20 MB for 2000). A loop adds
// at most 2 * max_loop_vertices vertices (the share reserve_mesh gives one
// hole, so at most max_holes fills fit one reserved mesh) and never makes the
// mesh exceed max_triangles faces; when refinement reaches either cap it stops
// and says so in HoleFillStats::refinement_capped. (A round hole of n loop
// vertices needs roughly n^2/12 vertices at the surrounding density: the
// vertex cap binds from n ~ sqrt(24 * max_loop_vertices), about 220 for 2000.)
// max_loop_vertices is clamped to 65535 (the DP's split index is 16-bit).
// A warm fill allocates nothing (the fairing system's compressed rows hold
// 96 entries per possible new vertex; a denser system is a Solver error and
// leaves the fill unfaired).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/frame.h"
#include "core/limits.h"
#include "core/mesh.h"

namespace boothscan::core {

struct HoleFillParams {
  bool refine = true;              // split/swap to the surrounding edge density
  double density_alpha = 1.41421356;  // Liepa's alpha: split when alpha*|c-v| exceeds the scales
  int relax_passes = 8;            // maximum sweeps of edge swapping after each split round
  // 0 = no fairing, 1 = membrane (Laplacian), 2 = thin plate (bi-Laplacian).
  // The membrane is the default: behind a forearm the hole is a strip a few
  // centimetres high, and the thin plate carries the curvature of a noisy
  // outer ring into it, bulging the patch 2-3 cm off the body (synth
  // arm-across, seeds 1-20: hidden completeness higher on 9, lower on 3,
  // the same on the rest, where the thin plate already fell back to it).
  int fairing_order = 1;
  // After smoothing, a filled vertex nearer than the depth the camera saw at
  // its pixel plus this is moved back along its ray to there (the
  // Reconstructor does it: it holds the depth). 0 = off.
  double min_behind_seen_mm = 10.0;
};

struct HoleFillStats {
  int faces_added = 0;
  int vertices_added = 0;
  double max_dihedral_deg = 0;     // of the minimum-weight triangulation (before refinement)
  bool refinement_capped = false;  // refinement stopped at the vertex or face budget
  int fairing_order_used = -1;     // order kept (lower than asked when a higher one turned faces away)
  int loops = 1;                   // simple loops the loop was split into (at vertices it passes twice)
  int loops_left_open = 0;         // of those, not filled (the mesh refused them)
};

class HoleFiller {
 public:
  // Throws std::bad_alloc only (construction is start-up). The first
  // construction in the process switches OpenMesh's error stream (omerr) off:
  // OpenMesh writes a line to stderr for every face it refuses, and fill()
  // refuses such patches itself and reports them in HoleFillStats, so in a
  // daemon's journal the line would only alarm.
  explicit HoleFiller(const Limits& limits);

  // Fills the loop `loop` (see the header comment for its orientation) of
  // `mesh`, marking new faces with hole_id (>= 1). Positions in metres.
  // Errors:
  //   InvalidInput   fewer than 3 vertices, consecutive vertices not joined by
  //                  a boundary halfedge, hole_id 0, intrinsics not valid, or
  //                  no triangulation that avoids existing edges, or a
  //                  triangle the mesh refused (the loop is not a simple
  //                  boundary; the faces added so far are taken back)
  //   LimitExceeded  a loop longer than core.limits.max_loop_vertices, or a
  //                  fill that would exceed core.limits.max_triangles
  //   Solver         the fairing system could not be factorised (the fill is
  //                  then left unfaired, its faces in place)
  // On LimitExceeded / InvalidInput the mesh is unchanged.
  // `bridge_after` (optional, one flag per loop position): 1 where
  // loop[i] -> loop[i+1] is a bridge edge (core/hole_loop.h) that the fill
  // creates as a side of one of its faces; the two vertices must then not be
  // joined by an edge already (unless by a boundary halfedge in loop order).
  // A loop vertex with no edges at all (core/loop_outline adds them) must
  // have bridge edges on both sides; its scale is its two loop edges' mean.
  // A loop that passes a vertex more than once is split there into simple
  // loops, each filled on its own with the same hole_id; the result is an
  // error only when none of them could be filled (HoleFillStats::loops and
  // loops_left_open count them).
  Result<HoleFillStats> fill(Mesh& mesh, std::span<const Mesh::VertexHandle> loop, std::uint16_t hole_id,
                             const Intrinsics& intrinsics, const HoleFillParams& params = {},
                             std::span<const std::uint8_t> bridge_after = {});

 private:
  // fill() for a loop that visits each vertex once.
  Result<HoleFillStats> fill_simple(Mesh& mesh, std::span<const Mesh::VertexHandle> loop, std::uint16_t hole_id,
                                    const Intrinsics& intrinsics, const HoleFillParams& params,
                                    std::span<const std::uint8_t> bridge_after);
  struct Weight {
    float min_cos;  // cosine of the largest dihedral angle: larger is better
    float area;
  };
  std::size_t cell(int i, int k) const noexcept;  // upper-triangle index, 0 <= i < k < n
  Result<void> triangulate(Mesh& mesh, std::span<const Mesh::VertexHandle> loop, HoleFillStats& stats);
  void refine(Mesh& mesh, std::uint16_t hole_id, const HoleFillParams& params, HoleFillStats& stats);
  bool relax(Mesh& mesh, std::uint16_t hole_id, Mesh::EdgeHandle eh);
  Result<void> fair(Mesh& mesh, int order);
  bool patch_faces_away(const Mesh& mesh) const;  // a patch face turned away from the camera
  float sigma_of(Mesh::VertexHandle vh) const noexcept;

  int max_loop_ = 0;
  int max_new_vertices_ = 0;
  int max_faces_ = 0;
  int n_ = 0;                       // current loop length
  std::size_t base_vertex_ = 0;     // index of the first vertex this fill adds

  // DP tables (upper triangle, row-major).
  std::vector<float> min_cos_;
  std::vector<float> area_;
  std::vector<std::uint16_t> split_;
  std::vector<std::uint64_t> forbidden_;  // bit per cell: the diagonal is an existing edge
  std::vector<OpenMesh::Vec3d> position_;        // of the loop's vertices
  std::vector<OpenMesh::Vec3d> row_normal_;      // DP: chosen normal of cells (i, m) of the current row
  std::vector<OpenMesh::Vec3d> outside_normal_;  // of the face across loop edge (i, i+1)
  std::vector<std::pair<int, int>> loop_index_;  // (vertex idx, loop position), sorted
  std::vector<std::pair<int, int>> stack_;
  std::vector<std::array<int, 3>> triangles_;
  std::vector<Mesh::VertexHandle> work_;    // fill(): the loop being split, then one sub-loop
  std::vector<std::uint8_t> work_bridge_;

  // Refinement and fairing.
  std::vector<float> sigma_loop_;
  std::vector<float> sigma_new_;
  std::vector<Mesh::FaceHandle> patch_;
  std::vector<OpenMesh::Vec3d> prefair_;  // new vertices' positions before fairing
  // The fairing system in compressed rows, and the solver's vectors
  // (3 coordinates per unknown, interleaved).
  std::vector<int> row_start_;
  std::vector<int> col_;
  std::vector<double> val_;
  std::vector<double> diag_;
  std::vector<double> rhs_, x_, res_, z_, dir_, adir_;
};

}  // namespace boothscan::core
