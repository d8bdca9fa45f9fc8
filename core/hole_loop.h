// core/hole_loop.h — a closed hole loop behind an occluder, handed from the
// bridge stage (7) to hole filling (8).
//
// Orientation: `vertices[i] -> vertices[(i+1) % size]` is a boundary halfedge
// of the mesh (mesh.is_boundary(h): no face on it; its opposite has one) —
// except where `bridge_after[i]` is 1: there the two vertices are not joined
// yet, and the edge between them is a bridge edge the fill creates — so
// the loop runs the way a missing face would: `add_face(vertices[i],
// vertices[i+1], x)` adds a face on the hole side with the mesh's orientation
// (normal toward the camera). `first` is the boundary halfedge from
// vertices[0] to vertices[1]; walking next_halfedge() from it visits the loop.
// Seen in the image (pixels, u right, v down) a hole loop has negative signed
// area (sum of u_i v_{i+1} - u_{i+1} v_i), as every front-facing face does.
//
// Ownership: `vertices` views storage owned by the producing stage (a
// HoleLoopSet); it stays valid until that stage runs again.
#pragma once

#include <cstdint>
#include <span>

#include "core/mesh.h"

namespace boothscan::core {

struct BoundaryLoop {
  std::span<const Mesh::VertexHandle> vertices;
  Mesh::HalfedgeHandle first;  // boundary halfedge vertices[0] -> vertices[1]
  // Occluder id (1..255, Mesh vertex trait `occluder`) of the part this hole
  // lies behind; 0 when no curtain edge touched the loop.
  std::uint8_t occluder = 0;
  // Per loop position i: 1 when vertices[i] -> vertices[i+1] is a bridge edge
  // (no edge in the mesh yet), 0 for a boundary halfedge. Empty = all 0.
  std::span<const std::uint8_t> bridge_after;
  // True when the loop was open (ran into the silhouette or the occluder's
  // rim) and the bridge stage closed it with at least one bridge edge.
  bool bridged = false;
};

}  // namespace boothscan::core
