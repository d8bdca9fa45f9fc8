// core/metrics.h — reconstruction quality, measured against ground truth.
//
// The paper's metrics (§7: edge slant S, triangle irregularity I, surface
// gradient F) over the occlusion region, and measures against the truth that
// `boothscan synth` writes: curtain residue, hidden-surface completeness and
// accuracy, visible-surface accuracy, mesh validity. Evaluation is a tool, not
// part of a capture: it allocates freely and is not fixed-memory.
#pragma once

#include <cstdint>
#include <cstdio>
#include <span>
#include <string>

#include "core/error.h"
#include "core/frame.h"
#include "core/mesh.h"

namespace boothscan::core {

// Ground truth of one capture frame, all on the depth camera's pixel grid.
struct GroundTruth {
  Intrinsics intrinsics;
  DepthView visible_depth_mm;     // noise-free depth of the scene as captured (0 = nothing)
  GreyView labels;                // part label per pixel of that render; 0 = not the person
  DepthView hidden_depth_mm;      // the scene rendered without the occluding parts
  GreyView hidden_labels;         // labels of that render; 0 = not the person
  std::uint64_t occluder_labels = 0;  // bit i set: label i is an occluding part
};

struct MetricsParams {
  double layer_gap_m = 0.05;          // curtain residue: a face spanning two layers by more than this
  // ... that leaves the true surface: a layer-spanning face whose centroid and
  // edge midpoints all lie within this depth of the visible truth at their
  // pixels is on a real surface (an elbow, where a forearm joins its own upper
  // arm), not a curtain. A curtain's midpoint on its occluder-to-body edge lies
  // half the layer gap (>= 25 mm) from either layer.
  double curtain_surface_tol_m = 0.015;
  double occluder_layer_tol_m = 0.03; // a vertex is on the occluder when this close to its surface
  double completeness_radius_m = 0.015;
  double distance_cap_m = 0.05;       // distances beyond are counted as this (and as misses)
  // A seen-surface vertex with no visible truth within this depth of it in
  // the 5x5 pixels around its projection is a spike (a stuck or flying pixel
  // that became a vertex), far off any surface the camera saw.
  double spike_depth_m = 0.2;
  int region_dilate_px = 4;           // occlusion region = hidden pixels dilated by this
};

struct MeshValidity {
  int non_manifold_edges = 0;      // edges with more than two faces (should be impossible)
  int non_manifold_vertices = 0;   // vertices whose faces do not form one fan
  int degenerate_faces = 0;        // area below 1e-10 m^2 or a repeated vertex
  int duplicate_faces = 0;         // same three vertices as another face
  int back_facing_faces = 0;       // normal pointing away from the camera
  int filled_faces_crossing_occluder = 0;  // a filled-hole face in front of the occluder's surface
  bool valid() const noexcept {
    return non_manifold_edges == 0 && non_manifold_vertices == 0 && degenerate_faces == 0 &&
           duplicate_faces == 0 && filled_faces_crossing_occluder == 0;
  }
};

struct QualityReport {
  // Paper §7, over faces in the occlusion region.
  double edge_slant_s = 0;
  double irregularity_i = 0;
  double surface_gradient_f = 0;
  int region_faces = 0;
  // Share of the mesh's area in faces joining the occluder and the body behind
  // it: a vertex on the occluder, one off it, their depths more than
  // layer_gap_m apart, and the face off the true surface (curtain_surface_tol_m).
  double curtain_residue = 0;
  // Share of the area in faces that span the layers so but lie on the true
  // surface (not counted in curtain_residue).
  double layer_faces_on_surface = 0;
  // Share of hidden ground-truth pixels whose 3D point has the mesh within
  // completeness_radius_m.
  double hidden_completeness = 0;
  int hidden_pixels = 0;
  // Distances of filled-hole vertices to the hidden ground-truth surface.
  double hidden_rms_mm = 0, hidden_median_mm = 0;
  int filled_vertices = 0, filled_misses = 0;
  // Distances of the other vertices to the visible ground-truth surface.
  double visible_rms_mm = 0, visible_median_mm = 0;
  int visible_vertices = 0, visible_misses = 0;
  int visible_spikes = 0;  // of the visible vertices, spikes (MetricsParams::spike_depth_m)
  int faces = 0, vertices = 0;
  MeshValidity validity;
};

// Evaluates `mesh` (camera frame, metres, as the pipeline leaves it before
// writing) against `truth`. Errors: InvalidInput when the truth images are
// missing or disagree with the intrinsics in size.
Result<QualityReport> evaluate_mesh(const Mesh& mesh, const GroundTruth& truth, const MetricsParams& params = {});

// Texture figures of a textured model (core/texture_metrics.h
// evaluate_scan_texture); printed when `measured`.
struct TextureReport {
  bool measured = false;
  std::string onsets;             // per truth occluder "found/truth", "-" = no region or not found
  int onset_worst_error = -1;     // largest |found - truth| in frames; -1 when an onset was not found
  double recovered_mae = 0;       // 8-bit levels, mean over B, G, R
  double occluder_like_pct = 0;
  double visible_mae = 0;
  int recovered_px = 0, hidden_px = 0;  // ground-truth hidden pixels given a colour / all
};

// One column of the quality table: a method and its report.
struct QualityColumn {
  std::string name;
  QualityReport report;
  TextureReport texture;
};

// Prints the quality table (a row per measure, a column per method) as
// `boothscan reconstruct --evaluate` and the benchmarks show it.
void print_quality_table(std::FILE* out, std::span<const QualityColumn> columns);

// Distance from point p to triangle (a, b, c), metres.
double point_triangle_distance(const OpenMesh::Vec3d& p, const OpenMesh::Vec3d& a, const OpenMesh::Vec3d& b,
                               const OpenMesh::Vec3d& c) noexcept;

}  // namespace boothscan::core
