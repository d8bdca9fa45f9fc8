// core/curtain.h — stage 6 "curtain": removal of the unwanted triangles that
// join an occluding part (an arm) to the surface behind it (paper eq. 1).
//
// For each edge v0-v1 (metres, camera frame): e = (v1-v0)/|v1-v0|, W = |e.Z|,
// F = W (|dz| - |dx| - |dy|). F < 0 is regular surface. Otsu's threshold over
// the positive F values gives the candidates (F > threshold); with
// CurtainTest::OtsuAndStep a candidate is a curtain edge only when the depth
// image along it in the image is a step, not a ramp (a steep real surface such
// as a body flank also has positive F). CurtainTest::Step skips Otsu: every
// positive-F edge is a candidate for the step test (Otsu splits a population
// of curtain edges alone in two, see curtain.cpp). Curtain edges are then removed, by
// deleting their farther vertex (the paper) or only the faces holding them.
//
// Near-side vertices of curtain edges (also those that are the far end of
// another: a hand in front of its forearm in front of the body) get Mesh
// trait `occluder` = the id (1..255) of their occluding part: connected
// groups of near-side vertices, numbered by decreasing size (parts past 255
// share 255; stats say so). Groups of fewer than min_part_vertices are not
// parts: their edges are not removed, unless the group lies within
// join_part_mm of a part or of a group joined to one (fragments of its rim).
// Every other vertex gets occluder 0.
//
// Deletion: elements are deleted with OpenMesh status flags and NOT garbage
// collected (garbage_collection() reallocates and renumbers handles). Later
// stages must skip deleted elements: mesh.vertices()/edges()/faces() and the
// circulators already do; handle indices stay valid across stages 6-13.
//
// Fixed memory: the constructor sizes every scratch array from Limits (the
// counts reserve_mesh() reserves). run() allocates nothing in this code; the
// OpenMesh calls that delete faces allocate small temporaries of their own.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/error.h"
#include "core/frame.h"
#include "core/limits.h"
#include "core/mesh.h"
#include "core/otsu.h"

namespace boothscan::core {

enum class CurtainRemoval : std::uint8_t {
  FarVertex,  // the paper: delete the endpoint farther from the camera
  Faces,      // delete only the (up to two) faces holding the curtain edge
};

enum class CurtainTest : std::uint8_t {
  Otsu,         // the paper: every edge with F above Otsu's threshold
  OtsuAndStep,  // ... whose depth profile along the edge is a step
  Step,         // every edge with F > 0 whose depth profile is a step
};

struct CurtainParams {
  // Defaults measured on the test scenes (tests/unit/curtain_test.cpp,
  // Curtain.ComparesVariantsOnTheTestScenes): Step leaves no curtain face and
  // keeps every ramp edge; Faces then removes only the curtain faces, where
  // FarVertex also takes a ring of the occluded surface.
  CurtainRemoval removal = CurtainRemoval::Faces;
  CurtainTest test = CurtainTest::Step;
  // (Otsu's histogram has 256 bins over [0, max F], fixed at construction.)
  // Step test: the depth image is sampled along the edge and up to margin_px
  // valid pixels beyond each end (pixels without depth are skipped). A step
  // changes by at least min_step_mm between the endpoints, and by at least
  // step_ratio times what the steeper side's median slope per pixel would
  // give over the edge's length in pixels.
  int margin_px = 5;  // 0..16
  double min_step_mm = 30.0;
  double step_ratio = 2.0;
  double noise_mm = 4.0;  // floor for the median change per pixel (sensor noise, quantisation)
  // An edge that fails that whole-edge test is still a step when the jump
  // sits between two neighbouring pixels along it: that change at least
  // min_step_mm and step_ratio times the steeper side's slope, with the
  // nearer side the flatter one (an arm beside its rim is seen face-on; the
  // surface it hides slopes up to it). false = the whole-edge test alone.
  bool pixel_jump = true;
  // An occluding part has at least this many near-side vertices; smaller
  // groups are steps on the body's own flanks (measured on the synth
  // scenes: one or two vertices each along the outline and the feet) and
  // their edges stay surface. 1 = every group is a part.
  int min_part_vertices = 3;
  // ... unless the group lies within join_part_mm (3D, between near-side
  // vertices) of a part, or of a group already joined to one: then it is a
  // fragment of that part's rim, which a sparse sampling breaks up (measured:
  // the arm's rim at 720x486 falls into groups of one or two vertices 42-66
  // mm from the arm's main group; the flank steps lie farther from any
  // part). 0 = never join.
  double join_part_mm = 50.0;
};

struct CurtainStats {
  int positive_edges = 0;   // edges with F > 0
  double threshold_f = 0;   // Otsu's threshold, metres
  int candidate_edges = 0;  // F above the threshold
  int ramp_edges = 0;       // candidates rejected by the step test
  int curtain_edges = 0;    // edges removed
  int vertices_deleted = 0;
  int faces_deleted = 0;
  int occluders = 0;        // occluding parts found (ids 1..min(occluders, 255))
  bool occluders_truncated = false;  // more than 255 parts: the rest share id 255
  int parts_joined = 0;                    // groups under min_part_vertices joined to a part near them
  int parts_dropped = 0;                   // the other small groups: not occluders
  int curtain_edges_kept_as_surface = 0;   // their edges (not in curtain_edges)
};

// Per-element marks the bridge stage reads, indexed by handle idx(); valid
// until the next run().
struct CurtainMarks {
  // Per vertex: id of the occluder a far-side vertex lies behind (the far end
  // of a curtain edge and its one-ring), 0 elsewhere.
  std::span<const std::uint8_t> behind;
  // Per edge: 1 when the edge was on the mesh boundary before removal (the
  // original silhouette), 0 otherwise.
  std::span<const std::uint8_t> was_boundary;
};

class CurtainRemover {
 public:
  explicit CurtainRemover(const Limits& limits);

  // Finds and removes curtain edges of `mesh`; `depth` is the depth image the
  // mesh was built from (uint16 mm; vertex trait `pixel` indexes it).
  // Errors: LimitExceeded when the mesh has more elements than Limits allow
  // (core.limits.max_triangles / max_samples); InvalidInput when depth is
  // empty or larger than core.limits.max_width x max_height.
  Result<CurtainStats> run(Mesh& mesh, DepthView depth, const CurtainParams& params);

  CurtainMarks marks() const noexcept { return {behind_, was_boundary_}; }
  // A vertex added after run() as a copy of `from` (core/vertex_split) takes
  // its per-vertex marks. Handles beyond the Limits are ignored.
  void copy_vertex_marks(Mesh::VertexHandle from, Mesh::VertexHandle to) noexcept;
  // The edges removed by the last run (deleted in the mesh; handles stay).
  std::span<const Mesh::EdgeHandle> curtain_edges() const noexcept { return curtain_; }

  // F of eq. 1 for one edge (metres). Public for tests.
  static double edge_weight(const Mesh& mesh, Mesh::EdgeHandle eh);
  // The step test on the depth profile between two pixel positions; z0_mm and
  // z1_mm are the endpoints' depths when known (both > 0), else the image's.
  // True when the profile is a step (CurtainParams above), false for a ramp,
  // a jump under min_step_mm, or a profile with no context on a side.
  bool is_step(DepthView depth, OpenMesh::Vec2f p0, OpenMesh::Vec2f p1, const CurtainParams& params,
               float z0_mm = 0.f, float z1_mm = 0.f);

 private:
  int find_root(int v);
  // After label_occluders numbers the parts: the negative slot at the top of
  // v's tree (-(part index + 1) while joining, then -id or kDroppedPart).
  int root_slot(int v) const noexcept;
  void label_occluders(Mesh& mesh, const CurtainParams& params, CurtainStats& stats);
  void join_fragments(const Mesh& mesh, std::size_t keep, double join_m, CurtainStats& stats);

  std::size_t max_vertices_, max_edges_;
  OtsuThreshold otsu_;
  std::vector<float> weight_;       // per edge F, or -1 for deleted edges
  std::vector<float> positive_;     // positive F values, compacted for Otsu
  std::vector<Mesh::EdgeHandle> curtain_;
  std::vector<std::uint8_t> behind_, was_boundary_;
  std::vector<std::uint8_t> side_;  // per vertex: 1 near, 2 far endpoint of a curtain edge
  std::vector<int> parent_;         // union-find over near-side vertices
  std::vector<std::pair<int, int>> parts_;  // (size, root) per occluding part
  std::vector<int> anchors_;                // near-side vertices of the parts kept
  std::vector<int> join_;                   // per small group: the root of the part it joined, or -1
  std::vector<std::pair<int, int>> members_;  // (group, vertex) of the small groups' near-side vertices
  std::vector<float> profile_, diffs_;      // step test scratch
};

}  // namespace boothscan::core
