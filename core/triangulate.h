// core/triangulate.h — stage 5 (DESIGN.md §3): constrained Delaunay
// triangulation (CDT) of the sample and silhouette points with the silhouette
// edges as constraints, then removal of the triangles outside the silhouette
// and inside its inner holes (e.g. the gap between an arm on the hip and the
// waist).
//
// Input: points in integer pixels (x right, y down, 0..kMaxPixelCoordinate)
// and constraint edges as index pairs into the points. Preconditions, each
// checked and reported as Errc::InvalidInput (never a crash or a hang):
//   - every index is in range, every coordinate within 0..kMaxPixelCoordinate;
//   - constraint edges meet only at shared endpoints: two constraints that
//     cross, or a point lying inside a constraint edge (including a collinear
//     overlap of two constraints), is an error naming the constraint and the
//     point or edge in the way.
// Duplicate points (equal coordinates) are merged into the one with the lowest
// index; representative() gives the index map. A constraint whose two ends
// merge into one point is skipped; a constraint given twice is one constraint.
//
// Output (triangles()): index triples into the input points (representatives
// only), counter-clockwise as seen in the image (x right, y down), i.e.
// orient2d(v0, v1, v2) < 0, so the lifted face normal (v1-v0) x (v2-v0) in
// the camera frame points toward the camera (core/mesh.h). After build() they
// cover the convex hull: 2n - h - 2 triangles for n distinct points, h of them
// on the hull boundary (none when all points are collinear). Every constraint
// edge is a triangle edge; every other interior edge is locally Delaunay
// (exact in-circle test, ties allowed). keep_interior() then keeps the
// triangles at odd nesting depth: the fewest constraint edges crossed on a path
// from outside the hull to the triangle is odd. For closed outer contours with
// closed hole contours this is the region inside an outer contour and outside
// its holes; open constraint chains do not bound anything.
//
// Fixed memory: every array is allocated at construction from the capacity;
// build() and keep_interior() allocate nothing (except the message of an
// Error). More points or constraints than the capacity -> Errc::LimitExceeded
// naming the config key. Not thread-safe; one instance per worker.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/cdt_predicates.h"
#include "core/error.h"
#include "core/limits.h"

namespace boothscan::core {

struct ConstraintEdge {
  std::int32_t a = 0;  // index into the points
  std::int32_t b = 0;
};

struct CdtTriangle {
  std::int32_t v[3] = {0, 0, 0};  // input point indices, counter-clockwise on screen
  // Bit i set when edge (v[i], v[(i+1)%3]) is a constraint edge.
  std::uint8_t constrained = 0;
};

struct CdtCapacity {
  int max_points = 0;       // core.limits.max_samples + core.limits.max_contour_points
  int max_constraints = 0;  // core.limits.max_contour_points (one edge per contour point)
};

CdtCapacity cdt_capacity(const Limits& limits);

struct CdtStats {
  int unique_points = 0;
  int duplicate_points = 0;        // merged into an earlier point with equal coordinates
  int constraints_inserted = 0;    // distinct, non-degenerate constraint edges
  int constraints_already_present = 0;  // were Delaunay edges already
  int flips = 0;                   // edge flips, Delaunay and constraint insertion together
};

class ConstrainedDelaunay {
 public:
  explicit ConstrainedDelaunay(const CdtCapacity& capacity);
  explicit ConstrainedDelaunay(const Limits& limits);

  // Triangulates the convex hull of `points` with `constraints` as edges.
  // Replaces any earlier result. On error triangles() is empty.
  Result<CdtStats> build(std::span<const PixelPoint> points,
                         std::span<const ConstraintEdge> constraints);

  // Keeps only the triangles inside the constraint polygons (odd nesting
  // depth, see above) and returns how many remain. Call once after build().
  int keep_interior();

  std::span<const CdtTriangle> triangles() const { return {out_.data(), static_cast<std::size_t>(n_out_)}; }

  // The index `input_index` was merged into (itself unless it duplicates an
  // earlier point). Valid after a successful build(); an index out of range
  // is returned unchanged.
  std::int32_t representative(std::int32_t input_index) const;

  const CdtCapacity& capacity() const { return capacity_; }

 private:
  struct Tri {
    std::int32_t v[3];  // unique vertex ids, orient2d > 0 internally
    std::int32_t n[3];  // neighbour across the edge opposite v[i], or -1 (hull)
    std::uint8_t c;     // bit i: edge opposite v[i] is a constraint
  };
  struct VertexPair {
    std::int32_t a, b;
  };
  struct RadialKey {
    std::int64_t dist2;  // squared distance from the sweep centre, doubled coordinates
    std::int32_t v;
  };

  Result<void> triangulate_points();
  Result<void> insert_constraint(std::int32_t a, std::int32_t b, int constraint_index, CdtStats& stats);
  Result<void> check_collinear_constraint(std::int32_t a, std::int32_t b, int constraint_index) const;
  std::int32_t add_tri(std::int32_t a, std::int32_t b, std::int32_t c);
  void flip(std::int32_t t, int i);
  void legalize_around(std::int32_t p, int stack_size);
  int hull_bucket(std::int32_t v) const;
  bool find_edge(std::int32_t a, std::int32_t b, std::int32_t& tri, int& index) const;
  void mark_constraint(std::int32_t tri, int index);
  int index_of(std::int32_t tri, std::int32_t vertex) const;
  void write_output();
  Error point_on_constraint(std::int32_t vertex, std::int32_t a, std::int32_t b, int constraint_index) const;

  CdtCapacity capacity_;
  int max_tris_ = 0;
  int max_edges_ = 0;

  std::vector<std::uint64_t> keys_;        // sort keys (x, y, input index)
  std::vector<std::int32_t> rep_;          // input index -> unique vertex
  std::vector<std::int32_t> first_input_;  // unique vertex -> input index
  std::vector<PixelPoint> pts_;            // unique vertices, sorted by (x, y)
  std::vector<std::int32_t> vtri_;         // a triangle incident to each vertex
  std::vector<RadialKey> radial_;          // insertion order of the sweep
  std::vector<std::int32_t> hull_next_, hull_prev_, hull_tri_;
  std::vector<std::int32_t> hull_hash_;    // pseudo-angle bucket -> a (possibly former) hull vertex
  std::vector<Tri> tris_;
  std::vector<std::int32_t> stack_;
  std::vector<VertexPair> crossing_;
  std::vector<VertexPair> fresh_;
  std::vector<std::int32_t> depth_;
  std::vector<std::int32_t> deque_;
  std::vector<CdtTriangle> out_;

  int hash_size_ = 0;
  std::int64_t centre2_x_ = 0, centre2_y_ = 0;  // sweep centre, doubled coordinates
  int n_input_ = 0;
  int n_unique_ = 0;
  int n_tris_ = 0;
  int n_out_ = 0;
  int flips_ = 0;
  bool interior_kept_ = false;
};

}  // namespace boothscan::core
