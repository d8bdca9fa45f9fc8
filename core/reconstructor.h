// core/reconstructor.h — the whole pipeline (DESIGN.md §3) behind one object
// built once from Limits (DESIGN.md §4).
//
//   Reconstructor r(limits, params);          // allocates everything, once
//   auto model = r.run(capture);              // stages 1-12, no allocation in core/ when warm
//   r.write(dir);                             // stage 13: model.obj, model.mtl, texture_*.png
//
// Thread-safety: one Reconstructor per worker thread; run() and write() must
// not overlap. Exceptions from OpenCV/Eigen/OpenMesh are caught inside and
// returned as Errors; nothing throws.
#pragma once

#include <algorithm>
#include <array>
#include <filesystem>
#include <memory>
#include <span>
#include <string>

#include "core/adaptive_sample.h"
#include "core/bridge.h"
#include "core/column_prior.h"
#include "core/curtain.h"
#include "core/depth_filter.h"
#include "core/error.h"
#include "core/frame.h"
#include "core/hole_fill.h"
#include "core/loop_outline.h"
#include "core/loop_trim.h"
#include "core/limits.h"
#include "core/mesh.h"
#include "core/obj_writer.h"
#include "core/preview.h"
#include "core/repair.h"
#include "core/rim_depth.h"
#include "core/segment.h"
#include "core/silhouette.h"
#include "core/smooth.h"
#include "core/stage.h"
#include "core/texture.h"
#include "core/track.h"

namespace boothscan::core {

struct ReconstructParams {
  DepthFilterParams filter;
  SegmentParams segment;
  SampleParams sample;
  SilhouetteParams silhouette;
  SampleFilterParams sample_filter;
  CurtainParams curtain;
  BridgeParams bridge;
  LoopTrimParams loop_trim;  // loop vertices on the occluder left out of the fill (loop_trim.h)
  LoopOutlineParams loop_outline;  // bridges across the outline bent to follow it (loop_outline.h)
  HoleFillParams fill;  // Liepa with refinement and checked fairing (hole_fill.h)
  RimDepthParams rim_depth;  // a filled hole's silhouette rim given its unfiltered depth (rim_depth.h)
  ColumnPriorParams column_prior;  // filled depth from the seen surface above and below (column_prior.h)
  RepairParams repair;
  SmoothParams smooth;
  bool fill_holes = true;  // false: leave the holes open (for measurement)
  // Outer silhouette vertices take their pixel's unfiltered depth when it is
  // within this of the filtered depth (the median is biased near at the
  // outline, see reconstructor.cpp); 0 = the filtered depth throughout.
  int outline_raw_depth_mm = 40;
  // Stages 11-12 (texture recovery) and the kiosk preview. The preview
  // parameters are those given at construction (its image is allocated
  // then); set_params() does not change them.
  TrackParams track;
  TextureParams texture;
  PreviewParams preview;
  bool write_preview = true;  // write() also writes preview.png
};

// Texture recovery of one hidden region (a filled hole: faces with
// `hole` == region), as scan.json reports it.
struct OcclusionRegion {
  int region = 0;           // hole id, 1..
  int occluder = 0;         // occluder id in front of it (0 = unknown)
  int faces = 0;
  int faces_recovered = 0;  // textured from an earlier colour frame
  int faces_unseen = 0;     // seen by no frame: coloured from the visible body around
  int source_frame = -1;    // colour frame giving most of its recovered faces (-1 = none)
  int frames_used = 0;      // distinct source frames of its faces (Visibility may use several)
  int onset_frame = -1;     // first frame whose scouting point is on the body (-1 = not found)
  SourceRule method = SourceRule::Scout;  // the rule that chose the source frames
  float sway_px = 0;        // body motion compensated at the region's centre, source -> capture
  // Occluding parts told apart in front of it by their motion (two crossed
  // forearms: 2), each with its own onset and faces (HoleTrack::parts; one
  // part: the region's own onset_frame and faces).
  int parts = 1;
  int part_onset_frame[kMaxHoleParts]{-1, -1};
  int part_faces[kMaxHoleParts]{0, 0};
};

inline constexpr int kMaxReportedRegions = 16;

struct TextureRecoveryStats {
  // False when nothing could be recovered (one colour frame only, no colour
  // for the capture frame, no hidden region): `note` says why.
  bool recovered = false;
  const char* note = "";           // static text; "" when recovered
  SourceRule rule_used = SourceRule::Scout;
  std::uint32_t warnings = 0;      // TrackWarning bits
  int colour_frames = 0;           // usable colour frames
  int frames_tracked = 0;
  int materials = 0;               // written textures (texture_0 .. texture_{materials-1})
  int recovered_faces = 0;
  int unseen_faces = 0;
  int regions = 0;                 // hidden regions (all, even beyond kMaxReportedRegions)
  std::array<OcclusionRegion, kMaxReportedRegions> region{};  // the first min(regions, kMax)
  int reported_regions() const noexcept { return std::min(regions, kMaxReportedRegions); }
};

// One capture, as views onto caller-owned memory that must stay valid during
// run(). Colour frames are oldest first; `capture_index` is the colour frame
// taken with `depth_mm` (the one modelled).
struct CaptureView {
  Intrinsics depth_intrinsics;
  Intrinsics color_intrinsics;
  Registration registration;
  DepthView depth_mm;                    // the capture frame's depth (required)
  DepthView background_mm;               // empty booth (optional: empty view)
  std::span<const ColorView> colors;     // colour frames (at least the capture frame's)
  std::span<const DepthView> depths;     // depth per colour frame where known (empty views allowed; may be empty)
  std::span<const std::int64_t> t_us;    // timestamps per colour frame (may be empty)
  int capture_index = 0;                 // index into colors
};

struct ReconstructStats {
  StageTimings timings;
  int people_found = 0;       // components above the minimum area; the largest is modelled
  bool floor_removed = false;
  int samples = 0;
  int contour_points = 0;
  int triangles = 0;          // after triangulation (inside the silhouette)
  int curtain_edges = 0;
  int curtain_faces_removed = 0;
  int holes = 0;              // closed loops behind occluders
  int holes_filled = 0;       // of `holes`, the partly filled included
  int holes_partly_filled = 0;  // filled, but some of the simple loops it split into stayed open
  int holes_left_open = 0;    // fill refused and taken back whole (the mesh is as before there)
  int holes_too_long = 0;     // loops over core.limits.max_loop_vertices, left open (reported)
  int loop_vertices_left_out = 0;  // hole-loop vertices on the occluder the fill went past (LoopTrimParams)
  int outline_vertices_added = 0;  // loop vertices added where a bridge crosses the outline (LoopOutlineParams)
  int rim_vertices_deepened = 0;  // filled holes' silhouette vertices moved to their unfiltered depth (RimDepthParams)
  int filled_vertices_from_columns = 0;  // filled vertices given the depth above and below them (ColumnPriorParams)
  int occluders = 0;
  int repair_triangles = 0;
  int filled_vertices_pushed_back = 0;  // filled vertices moved behind the seen surface (HoleFillParams)
  int vertices_split = 0;        // non-manifold vertices given one copy per extra fan (core/vertex_split.h)
  int vertices_left_nonmanifold = 0;  // ... that could not be split (no reserved room)
  int vertices = 0;           // of the final mesh
  int faces = 0;
  TextureRecoveryStats texture;  // stages 11-12
  double preview_ms = 0;         // rendering preview.png in write()
};

// The result of a run(); views into the Reconstructor's memory, valid until
// its next run().
struct ScanModel {
  const Mesh* mesh = nullptr;
  MeshTexturing texturing;
  const ReconstructStats* stats = nullptr;
  // Per hidden region: its source frame, onset and method (stats->texture).
  std::span<const OcclusionRegion> occlusion;
  // Stage 11's result (per-face and per-pixel source frames, sway maps), for
  // evaluation (core/texture_metrics evaluate_recovery).
  const Tracker* track = nullptr;
};

class Reconstructor {
 public:
  // Allocates every workspace from `limits`. Never fails: memory exhaustion
  // ends the process at start-up, not in a capture.
  Reconstructor(const Limits& limits, const ReconstructParams& params = {});
  ~Reconstructor();
  Reconstructor(const Reconstructor&) = delete;
  Reconstructor& operator=(const Reconstructor&) = delete;

  const Limits& limits() const noexcept;
  const ReconstructParams& params() const noexcept;
  void set_params(const ReconstructParams& params);

  // Stages 1-12. Errors: InvalidInput (empty depth, invalid intrinsics, sizes
  // disagreeing with the intrinsics, no person found), LimitExceeded (naming
  // the core.limits.* key), Solver, Internal. Poor colour input (one frame,
  // missing or odd-sized frames, lost tracking) is no error: the model is
  // still textured and stats->texture says what was not recovered.
  Result<ScanModel> run(const CaptureView& capture);

  // Stage 13 for the last successful run(): writes model.obj, model.mtl, the
  // textures actually used (texture_0.png = capture frame, texture_1.png ...
  // = source frames) and, unless params.write_preview is false, preview.png
  // into `dir` (which must exist), each file atomically.
  Result<ObjWriteStats> write(const std::filesystem::path& dir);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace boothscan::core
