// core/mesh.h — the triangle mesh every geometry stage (lift .. smooth) works on.
//
// Positions are metres in the depth camera's frame (x right, y down, z away
// from the camera: X=(u-cx)z/fx, Y=(v-cy)z/fy, Z=z). Faces are oriented so
// their normals point toward the camera (negative z component) on a frontal
// surface; the OBJ writer converts to OBJ's y-up, z-toward-viewer frame.
//
// Fixed memory: a Mesh is reserve()d once from Limits (reserve_mesh) and
// emptied between captures with clean_keep_reservation(); adding up to the
// reserved counts never reallocates.
#pragma once

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <cstddef>
#include <cstdint>

#include "core/limits.h"

namespace boothscan::core {

enum class VertexKind : std::uint8_t {
  Sample,      // a quadtree sample inside the silhouette
  Silhouette,  // a resampled silhouette (constraint) point
  Filled,      // added by hole filling (refinement)
};

struct MeshTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
  VertexAttributes(OpenMesh::Attributes::Status | OpenMesh::Attributes::Normal);
  FaceAttributes(OpenMesh::Attributes::Status | OpenMesh::Attributes::Normal);
  EdgeAttributes(OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::Status | OpenMesh::Attributes::PrevHalfedge);

  VertexTraits {
   public:
    // Position in the depth image, pixels (sub-pixel for smoothed silhouette
    // and filled vertices: their projection).
    OpenMesh::Vec2f pixel{0.f, 0.f};
    VertexKind kind = VertexKind::Sample;
    // Occluder id (1..) when the vertex lies on an occluding part found by the
    // curtain stage, 0 otherwise.
    std::uint8_t occluder = 0;
  };

  FaceTraits {
   public:
    // 0 = surface seen in the capture frame; k >= 1 = created by filling hole k
    // (surface the capture frame does not see).
    std::uint16_t hole = 0;
  };
};

using Mesh = OpenMesh::TriMesh_ArrayKernelT<MeshTraits>;

// The element counts reserve_mesh() reserves: the largest mesh `limits`
// allow. Stages size per-element scratch (indexed by handle idx()) from it.
struct MeshCapacity {
  std::size_t vertices = 0, edges = 0, faces = 0;
};
MeshCapacity mesh_capacity(const Limits& limits);

// Reserves vertices, edges and faces for the largest mesh `limits` allow.
void reserve_mesh(Mesh& mesh, const Limits& limits);

}  // namespace boothscan::core
