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

#include <filesystem>
#include <memory>
#include <span>
#include <string>

#include "core/adaptive_sample.h"
#include "core/bridge.h"
#include "core/curtain.h"
#include "core/depth_filter.h"
#include "core/error.h"
#include "core/frame.h"
#include "core/hole_fill.h"
#include "core/limits.h"
#include "core/mesh.h"
#include "core/obj_writer.h"
#include "core/repair.h"
#include "core/segment.h"
#include "core/silhouette.h"
#include "core/smooth.h"
#include "core/stage.h"

namespace boothscan::core {

struct ReconstructParams {
  DepthFilterParams filter;
  SegmentParams segment;
  SampleParams sample;
  SilhouetteParams silhouette;
  SampleFilterParams sample_filter;
  CurtainParams curtain;
  BridgeParams bridge;
  HoleFillParams fill;  // Liepa with refinement and checked fairing (hole_fill.h)
  RepairParams repair;
  SmoothParams smooth;
  bool fill_holes = true;  // false: leave the holes open (for measurement)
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
  int holes_filled = 0;
  int holes_too_long = 0;     // loops over core.limits.max_loop_vertices, left open (reported)
  int occluders = 0;
  int repair_triangles = 0;
  int vertices = 0;           // of the final mesh
  int faces = 0;
};

// The result of a run(); views into the Reconstructor's memory, valid until
// its next run().
struct ScanModel {
  const Mesh* mesh = nullptr;
  MeshTexturing texturing;
  const ReconstructStats* stats = nullptr;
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
  // the core.limits.* key), Solver, Internal.
  Result<ScanModel> run(const CaptureView& capture);

  // Stage 13 for the last successful run(): writes model.obj, model.mtl and
  // the textures into `dir` (which must exist), each file atomically.
  Result<ObjWriteStats> write(const std::filesystem::path& dir);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace boothscan::core
