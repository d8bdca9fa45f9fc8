// tests/support/baselines.h — the two meshers the pipeline is measured against.
//
// Both take a depth image already filtered and masked to the person (0 = not
// the person, millimetres) and build a Mesh in the camera frame, faces
// oriented toward the camera.
#pragma once

#include "core/frame.h"
#include "core/mesh.h"

namespace boothscan::test {

// Kim et al. style: two triangles per 2x2 pixel quad at full resolution, no
// occlusion handling (a quad with one missing corner gives one triangle).
void mesh_full_grid(core::DepthView depth_mm, const core::Intrinsics& k, core::Mesh& out);

// PCL OrganizedFastMesh's rule: the same grid, minus every triangle with an
// edge whose angle to the viewing ray is below `shadow_angle_deg` (12.5 in PCL).
void mesh_shadow_angle(core::DepthView depth_mm, const core::Intrinsics& k, core::Mesh& out,
                       double shadow_angle_deg = 12.5);

}  // namespace boothscan::test
