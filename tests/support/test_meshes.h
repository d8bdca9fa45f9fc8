// tests/support/test_meshes.h — small depth scenes and the height-field mesh
// of a depth image, for the geometry stages' unit tests.
//
// A scene is a depth image (uint16 mm, 0 = nothing) with intrinsics; its mesh
// is the pixel grid (every `step_px`-th pixel a vertex, each grid cell split
// into two triangles where all three corners have depth), lifted with
// X=(u-cx)z/fx, Y=(v-cy)z/fy, Z=z in metres, faces oriented with normals toward
// the camera (negative z on a frontal surface). Vertices on the mesh boundary
// get VertexKind::Silhouette, the rest Sample; `pixel` holds (u, v).
#pragma once

#include <functional>

#include "core/frame.h"
#include "core/mesh.h"

namespace boothscan::test_support {

struct Scene {
  core::DepthImage depth;
  core::Intrinsics intrinsics;
};

// A w x h scene whose depth at (u, v) is depth_mm(u, v); fx = fy = focal_px,
// principal point at the image centre.
Scene make_scene(int w, int h, double focal_px, const std::function<std::uint16_t(int u, int v)>& depth_mm);

// Replaces `mesh` by the height-field mesh of `scene` (see above).
void build_grid_mesh(const Scene& scene, int step_px, core::Mesh& mesh);

// Scenes, 64 x 48 pixels, focal 60 px (about 33 mm per pixel at 2 m). The
// body is a rounded slab (columns body_u0..body_u1, rows 4..43) at 2.0 m on
// its rim bulging 150 mm toward the camera in the middle, so its flanks are
// steep (positive F of eq. 1 on a ramp). A bar is an arm: flat, 1.6 m.
inline constexpr int kSceneWidth = 64, kSceneHeight = 48;
inline constexpr int kBodyV0 = 4, kBodyV1 = 43;
inline constexpr std::uint16_t kBarDepthMm = 1600;

struct Bar {
  int u0, u1, v0, v1;  // inclusive pixel rectangle
};

// Body over columns [body_u0, body_u1] with `bars` in front of it.
Scene body_with_bars(std::initializer_list<Bar> bars, int body_u0 = 8, int body_u1 = 55);
// The bar across the body (one arm in front of the chest).
Scene plane_with_bar();
// Two bars (both arms).
Scene two_bars();
// A bar entering from the image border over a body that fills the image
// width: the removal leaves an open new boundary.
Scene bar_to_border();
// A surface with no occlusion whose depth rises steeply and smoothly (40 to
// 120 mm per pixel, i.e. 50-75 degrees): a body flank, not a curtain.
Scene steep_ramp();

// Faces joining two layers: their vertices' depths differ by more than gap_m.
int faces_joining_layers(const core::Mesh& mesh, double gap_m);
// Manifoldness and orientation. OpenMesh's halfedge structure cannot hold an
// edge with more than two faces, so edge-manifoldness reduces to no live edge
// without a face.
struct ManifoldReport {
  int bad_edges = 0;         // a live edge with no face
  int complex_vertices = 0;  // a vertex whose faces form more than one fan
  int flipped_faces = 0;     // a face whose image winding is not the mesh's (front-facing) one
};
ManifoldReport check_manifold(const core::Mesh& mesh);

}  // namespace boothscan::test_support
