#include "core/reconstructor.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <string>
#include <vector>

#include "core/image_io.h"
#include "core/lift.h"
#include "core/triangulate.h"
#include "core/vertex_split.h"

namespace boothscan::core {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

// Depth at a pixel that may sit just off the mask (a silhouette point: the
// smoothed, rounded contour; a filled vertex over a pixel the filter
// emptied): the nearest masked pixel within max_radius_px, ring by ring.
struct BoundaryDepth {
  float depth_mm = 0.f;
  int x = 0, y = 0;  // the pixel it was read at
};

BoundaryDepth boundary_depth_mm(DepthView masked, int x, int y, int max_radius_px = 3) {
  for (int r = 0; r <= max_radius_px; ++r) {
    BoundaryDepth best;
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx) {
        if (std::max(std::abs(dx), std::abs(dy)) != r) continue;
        const int u = x + dx, v = y + dy;
        if (u < 0 || v < 0 || u >= masked.width || v >= masked.height) continue;
        const std::uint16_t d = masked.at(u, v);
        // The nearest valid depth: the silhouette's own surface, not the
        // background or a flying pixel behind it.
        if (d != 0 && (best.depth_mm == 0.f || d < best.depth_mm)) best = {static_cast<float>(d), u, v};
      }
    if (best.depth_mm != 0.f) return best;
  }
  return {};
}

}  // namespace

struct Reconstructor::Impl {
  Limits limits;
  ReconstructParams params;

  DepthFilter filter;
  Segmenter segmenter;
  AdaptiveSampler sampler;
  SilhouetteExtractor silhouette;
  SampleFilter sample_filter;
  ConstrainedDelaunay cdt;
  Lifter lifter;
  CurtainRemover curtain;
  BridgeBuilder bridge;
  LoopTrimmer trimmer;
  LoopOutliner outliner;
  HoleFiller filler;
  CollapsedAreaRepair repair;
  VertexSplitter splitter;
  Smoother smoother;

  DepthImage filtered;  // stage 1 output
  DepthImage masked;    // filtered depth inside the person mask, 0 elsewhere
  GreyImage mask;
  std::vector<PixelPoint> samples;
  std::vector<PixelPoint> points;  // silhouette points, then samples: the CDT input
  std::vector<ConstraintEdge> constraints;
  std::vector<LiftPoint> lift_points;
  std::vector<PixelPoint> boundary_pixel;  // per silhouette point: the pixel its depth was read at
  std::vector<LiftTriangle> triangles;
  Mesh mesh;

  // Stages 11-12 and the preview.
  Tracker tracker;
  Texturer texturer;
  PreviewRenderer previewer;
  std::vector<std::uint8_t> hole_occluder;  // per hole (index hole-1), from the bridge loops
  std::vector<int> frame_faces;             // per colour frame: faces of one region it textures

  ReconstructStats stats;
  bool have_model = false;

  Impl(const Limits& l, const ReconstructParams& p)
      : limits(l),
        params(p),
        filter(l),
        segmenter(l),
        sampler(l),
        silhouette(l),
        sample_filter(l),
        cdt(l),
        lifter(l),
        curtain(l),
        bridge(l),
        trimmer(l),
        outliner(l),
        filler(l),
        repair(l),
        splitter(l),
        smoother(l),
        filtered(l.max_width, l.max_height),
        masked(l.max_width, l.max_height),
        mask(l.max_width, l.max_height),
        samples(static_cast<std::size_t>(l.max_samples)),
        points(static_cast<std::size_t>(l.max_samples + l.max_contour_points)),
        constraints(static_cast<std::size_t>(l.max_contour_points)),
        lift_points(points.size()),
        boundary_pixel(static_cast<std::size_t>(l.max_contour_points)),
        triangles(static_cast<std::size_t>(l.max_triangles)),
        tracker(l),
        texturer(l),
        previewer(p.preview),
        hole_occluder(static_cast<std::size_t>(std::max(1, l.max_holes)), 0),
        frame_faces(static_cast<std::size_t>(std::max(1, l.max_frames)), 0) {
    reserve_mesh(mesh, l);
  }

  Result<void> check_input(const CaptureView& capture) const;
  Result<ScanModel> run(const CaptureView& capture);
  Result<void> mesh_from_depth(const CaptureView& capture);
  void fill_holes(const Intrinsics& k, DepthView raw);
  int keep_filled_behind_seen_surface(const Intrinsics& k);
  Result<void> recover_texture(const CaptureView& capture);
  void report_regions(const TrackStats& track, const TextureStats& texture);
  MeshTexturing texturing() const { return texturer.texturing(); }
};

Result<void> Reconstructor::Impl::check_input(const CaptureView& capture) const {
  const Intrinsics& k = capture.depth_intrinsics;
  const DepthView depth = capture.depth_mm;
  if (depth.empty()) return fail(Errc::InvalidInput, "capture: the depth image is empty");
  if (!k.valid())
    return fail(Errc::InvalidInput, "capture: depth intrinsics are invalid (fx, fy must be positive and finite, "
                                    "the size positive)");
  if (depth.width != k.width || depth.height != k.height)
    return fail(Errc::InvalidInput, "capture: depth image is " + size_text(depth.width, depth.height) +
                                        " but the depth intrinsics say " + size_text(k.width, k.height));
  if (depth.width > limits.max_width)
    return fail(Errc::LimitExceeded, "capture: depth width " + std::to_string(depth.width) +
                                         " exceeds core.limits.max_width = " + std::to_string(limits.max_width));
  if (depth.height > limits.max_height)
    return fail(Errc::LimitExceeded, "capture: depth height " + std::to_string(depth.height) +
                                         " exceeds core.limits.max_height = " + std::to_string(limits.max_height));
  if (depth.width < 8 || depth.height < 8)
    return fail(Errc::InvalidInput, "capture: depth image " + size_text(depth.width, depth.height) +
                                        " is too small to model (at least 8x8)");
  if (!capture.background_mm.empty() &&
      (capture.background_mm.width != depth.width || capture.background_mm.height != depth.height))
    return fail(Errc::InvalidInput, "capture: background depth is " +
                                        size_text(capture.background_mm.width, capture.background_mm.height) +
                                        ", the capture " + size_text(depth.width, depth.height));
  if (!capture.registration.registered && !capture.color_intrinsics.valid())
    return fail(Errc::InvalidInput, "capture: colour is not registered to depth and the colour intrinsics are "
                                    "invalid (fx, fy must be positive and finite, the size positive)");
  if (static_cast<int>(capture.colors.size()) > limits.max_frames)
    return fail(Errc::LimitExceeded, "capture: " + std::to_string(capture.colors.size()) +
                                         " colour frames exceed core.limits.max_frames = " +
                                         std::to_string(limits.max_frames));
  if (!capture.colors.empty() &&
      (capture.capture_index < 0 || capture.capture_index >= static_cast<int>(capture.colors.size())))
    return fail(Errc::InvalidInput, "capture: capture_index " + std::to_string(capture.capture_index) +
                                        " is outside the " + std::to_string(capture.colors.size()) +
                                        " colour frames");
  return {};
}

Result<void> Reconstructor::Impl::mesh_from_depth(const CaptureView& capture) {
  const Intrinsics& k = capture.depth_intrinsics;
  const int W = capture.depth_mm.width, H = capture.depth_mm.height;
  Clock::time_point t = Clock::now();

  // 1. filter
  if (!filtered.reshape(W, H) || !masked.reshape(W, H) || !mask.reshape(W, H))
    return fail(Errc::Internal, "reconstructor: workspace smaller than the checked limits");
  if (auto r = filter.run(capture.depth_mm, filtered.view(), params.filter); !r) return std::unexpected(r.error());
  stats.timings[Stage::Filter] = ms_since(t);

  // 2. segment
  t = Clock::now();
  auto seg = segmenter.run(filtered.view(), capture.background_mm, k, mask.view(), params.segment);
  if (!seg) return std::unexpected(seg.error());
  stats.people_found = seg->components;
  stats.floor_removed = seg->floor_removed;
  if (seg->kept_area_px == 0)
    return fail(Errc::InvalidInput, "capture: no person found in the depth image (nothing nearer than "
                                    "core.segment.far_mm = " + std::to_string(params.segment.far_mm) +
                                    " mm forms a component of at least " +
                                    std::to_string(params.segment.min_component_px) + " pixels)");
  for (int y = 0; y < H; ++y) {
    const std::uint16_t* in = filtered.view().row(y);
    const std::uint8_t* m = mask.view().row(y);
    std::uint16_t* out = masked.view().row(y);
    for (int x = 0; x < W; ++x) out[x] = m[x] ? in[x] : 0;
  }
  stats.timings[Stage::Segment] = ms_since(t);

  // 3. sample
  t = Clock::now();
  auto sampled = sampler.run(masked.view(), mask.view(), params.sample, std::span(samples));
  if (!sampled) return std::unexpected(sampled.error());
  stats.timings[Stage::Sample] = ms_since(t);

  // 4. silhouette, and the samples the constraints leave room for
  t = Clock::now();
  auto sil = silhouette.run(mask.view(), params.silhouette);
  if (!sil) return std::unexpected(sil.error());
  const SilhouettePolygons polygons = silhouette.polygons();
  auto kept = sample_filter.run(polygons, std::span(samples.data(), static_cast<std::size_t>(sampled->samples)),
                                params.sample_filter);
  if (!kept) return std::unexpected(kept.error());
  stats.timings[Stage::Silhouette] = ms_since(t);

  // 5. triangulate: silhouette points first (constraints index them), then samples.
  t = Clock::now();
  const int n_contour = static_cast<int>(polygons.points.size());
  const int n_points = n_contour + *kept;
  if (n_points > static_cast<int>(points.size()))
    return fail(Errc::LimitExceeded, "capture: " + std::to_string(n_points) +
                                         " points exceed core.limits.max_samples + core.limits.max_contour_points");
  std::copy(polygons.points.begin(), polygons.points.end(), points.begin());
  std::copy(samples.begin(), samples.begin() + *kept, points.begin() + n_contour);
  int n_constraints = 0;
  for (const ContourRange& c : polygons.contours)
    for (int i = 0; i < c.count; ++i) {
      if (n_constraints >= static_cast<int>(constraints.size()))
        return fail(Errc::LimitExceeded, "capture: silhouette edges exceed core.limits.max_contour_points");
      constraints[n_constraints++] = {c.begin + i, c.begin + (i + 1) % c.count};
    }
  auto built = cdt.build(std::span(points.data(), static_cast<std::size_t>(n_points)),
                         std::span(constraints.data(), static_cast<std::size_t>(n_constraints)));
  if (!built) return std::unexpected(built.error());
  cdt.keep_interior();
  const auto cdt_triangles = cdt.triangles();
  if (cdt_triangles.size() > triangles.size())
    return fail(Errc::LimitExceeded, "capture: " + std::to_string(cdt_triangles.size()) +
                                         " triangles exceed core.limits.max_triangles = " +
                                         std::to_string(limits.max_triangles));
  for (std::size_t i = 0; i < cdt_triangles.size(); ++i)
    triangles[i] = {cdt_triangles[i].v[0], cdt_triangles[i].v[1], cdt_triangles[i].v[2]};
  for (int i = 0; i < n_points; ++i) {
    const PixelPoint p = points[i];
    LiftPoint& lp = lift_points[i];
    lp.u = static_cast<float>(p.x);
    lp.v = static_cast<float>(p.y);
    if (i < n_contour) {
      lp.kind = VertexKind::Silhouette;
      const BoundaryDepth b = boundary_depth_mm(masked.view(), p.x, p.y);
      lp.depth_mm = b.depth_mm;
      boundary_pixel[static_cast<std::size_t>(i)] = {b.x, b.y};
    } else {
      lp.kind = VertexKind::Sample;
      lp.depth_mm = masked.view().at(p.x, p.y);
    }
  }
  // On the outer outline the 5x5 median counts the empty pixels beyond it as
  // the smallest values, so it reads the surface nearer than it is (measured:
  // 10-30 mm on the flanks, half the visible error of an open booth). The
  // pixel's own unfiltered depth is unbiased; it is taken when it agrees with
  // the filtered one, so a flying or stuck pixel still gets the median's.
  if (params.outline_raw_depth_mm > 0)
    for (const ContourRange& c : polygons.contours) {
      if (!c.outer) continue;
      for (int i = c.begin; i < c.begin + c.count; ++i) {
        LiftPoint& lp = lift_points[static_cast<std::size_t>(i)];
        const PixelPoint q = boundary_pixel[static_cast<std::size_t>(i)];
        if (!(lp.depth_mm > 0)) continue;
        const float raw = capture.depth_mm.at(q.x, q.y);
        if (raw > 0 && std::abs(raw - lp.depth_mm) <= static_cast<float>(params.outline_raw_depth_mm)) lp.depth_mm = raw;
      }
    }
  auto lifted = lifter.run(std::span(lift_points.data(), static_cast<std::size_t>(n_points)),
                           std::span(triangles.data(), cdt_triangles.size()), k, mesh);
  if (!lifted) return std::unexpected(lifted.error());
  // A silhouette vertex sits on the smoothed contour, up to a pixel or two
  // off the surface it bounds; at the body's flanks, where the surface runs
  // almost along the rays, that is several millimetres. Its 3D position is
  // taken from the pixel its depth came from (the vertex keeps its contour
  // pixel for the 2D stages). Neighbouring contour points can read the same
  // pixel, and one point for both would give zero-area faces; so the vertex
  // sits off that pixel's centre toward its contour point by d / (10 (|d|inf + 1))
  // (d = contour point - pixel): under a pixel, and different for different
  // contour points.
  {
    const auto vertex_of = lifter.vertex_of_point();
    for (int i = 0; i < n_contour; ++i) {
      const auto vh = vertex_of[static_cast<std::size_t>(i)];
      if (!vh.is_valid()) continue;
      const PixelPoint q = boundary_pixel[static_cast<std::size_t>(i)];
      const PixelPoint c = points[static_cast<std::size_t>(i)];
      const double dx = c.x - q.x, dy = c.y - q.y;
      const double shrink = 0.1 / (std::max(std::abs(dx), std::abs(dy)) + 1.0);
      const double u = q.x + dx * shrink, v = q.y + dy * shrink;
      const double z = mesh.point(vh)[2];
      mesh.set_point(vh, Mesh::Point((u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z));
    }
  }
  stats.samples = *kept;
  stats.contour_points = n_contour;
  stats.triangles = lifted->faces;
  stats.timings[Stage::Triangulate] = ms_since(t);

  // 6. curtain
  t = Clock::now();
  auto cut = curtain.run(mesh, masked.view(), params.curtain);
  if (!cut) return std::unexpected(cut.error());
  // Two patches touching at a vertex after the removal: one copy per fan, so
  // the bridge walks each boundary gap on its own and the fill can attach to it.
  auto cut_split = splitter.run(mesh);
  if (!cut_split) return std::unexpected(cut_split.error());
  for (const VertexSplitter::Copy& c : splitter.copies()) curtain.copy_vertex_marks(c.original, c.copy);
  stats.vertices_split = cut_split->vertices_split;
  stats.curtain_edges = cut->curtain_edges;
  stats.curtain_faces_removed = cut->faces_deleted;
  stats.occluders = cut->occluders;
  stats.timings[Stage::Curtain] = ms_since(t);

  // 7. bridge
  t = Clock::now();
  auto bridged = bridge.run(mesh, curtain.marks(), params.bridge);
  if (!bridged) return std::unexpected(bridged.error());
  stats.holes = static_cast<int>(bridge.loops().size()) + bridged->loops_too_long + bridged->loops_over_limit;
  stats.holes_too_long = bridged->loops_too_long + bridged->loops_over_limit;
  stats.timings[Stage::Bridge] = ms_since(t);

  // 8. fill
  t = Clock::now();
  if (params.fill_holes) {
    fill_holes(k, capture.depth_mm);
    // Counted after the second pass (stage 10), which moves the same vertices.
    if (auto prior = apply_column_prior(mesh, masked.view(), k, params.column_prior); !prior)
      return std::unexpected(prior.error());
  }
  stats.timings[Stage::Fill] = ms_since(t);

  // 9. repair
  t = Clock::now();
  auto repaired = repair.run(mesh, curtain.marks(), params.repair);
  if (!repaired) return std::unexpected(repaired.error());
  stats.repair_triangles = repaired->notches_closed;
  auto split = splitter.run(mesh);
  if (!split) return std::unexpected(split.error());
  stats.vertices_split += split->vertices_split;
  stats.vertices_left_nonmanifold = split->left;
  stats.timings[Stage::Repair] = ms_since(t);

  // 10. smooth
  t = Clock::now();
  if (params.smooth.iterations > 0)
    if (auto r = smoother.run(mesh, params.smooth); !r) return std::unexpected(r.error());
  if (params.fill_holes) {
    // Smoothing pulls a patch toward its loop, whose vertices next to the
    // occluder read the 5x5 median's nearer depth; the columns' depth is
    // taken again (measured over 46 noise-seed recordings, against the prior
    // before smoothing alone: completeness up on 27, down on none; see the
    // README's geometry notes).
    auto again = apply_column_prior(mesh, masked.view(), k, params.column_prior);
    if (!again) return std::unexpected(again.error());
    stats.filled_vertices_from_columns = again->moved;
    stats.filled_vertices_pushed_back = keep_filled_behind_seen_surface(k);
  }
  mesh.update_normals();
  stats.timings[Stage::Smooth] = ms_since(t);
  return {};
}

// The surface a hole stands for is hidden: it lies behind whatever the
// camera saw along the same rays (the occluder). Fairing over a narrow
// occluder, and smoothing after it, can bulge a patch forward through the
// occluder (measured: 2 of both-arms' 81 filled vertices 2-3 cm in front of
// what the camera saw, at 640x480), so such vertices go back along their ray
// to the seen depth plus a margin that covers the sensor noise. The
// projection, and so the UVs, stay.
int Reconstructor::Impl::keep_filled_behind_seen_surface(const Intrinsics& k) {
  const double margin_m = params.fill.min_behind_seen_mm * 1e-3;
  if (!(margin_m > 0)) return 0;
  const DepthView seen = masked.view();
  int moved = 0;
  for (auto v : mesh.vertices()) {
    if (mesh.status(v).deleted() || mesh.data(v).kind != VertexKind::Filled) continue;
    const Mesh::Point p = mesh.point(v);
    if (!(p[2] > 0)) continue;
    const auto [u, w] = k.nearest_pixel(p[0], p[1], p[2]);
    if (u < 0 || w < 0 || u >= seen.width || w >= seen.height) continue;
    // A pixel the filter emptied (an edge, a flying pixel) still saw
    // something: the nearest of its neighbours stands in for it.
    const float d_mm = boundary_depth_mm(seen, u, w, 1).depth_mm;
    if (d_mm == 0.f) continue;
    const double z_min = d_mm * 1e-3 + margin_m;
    if (p[2] >= z_min) continue;
    mesh.set_point(v, p * (z_min / p[2]));
    ++moved;
  }
  return moved;
}

void Reconstructor::Impl::fill_holes(const Intrinsics& k, DepthView raw) {
  std::uint16_t hole_id = 0;
  for (const BoundaryLoop& loop : bridge.loops()) {
    ++hole_id;
    LoopTrimStats trimmed_stats;
    const BoundaryLoop trimmed = trimmer.trim(mesh, loop, params.loop_trim, trimmed_stats);
    stats.loop_vertices_left_out += trimmed_stats.vertices_left_out;
    const std::size_t before_bend = mesh.n_vertices();
    LoopOutlineStats bent_stats;
    const BoundaryLoop bent = outliner.bend(mesh, trimmed, k, params.loop_outline, bent_stats, raw);
    auto filled = filler.fill(mesh, bent.vertices, hole_id, k, params.fill, bent.bridge_after);
    if (!filled && bent_stats.vertices_added > 0 && filled.error().code != Errc::Solver) {
      // The bent loop could not be filled and the mesh is as it was (a
      // solver failure leaves the faces in place, on the new vertices too):
      // its new vertices go, and the straight loop is tried.
      for (std::size_t i = before_bend; i < before_bend + static_cast<std::size_t>(bent_stats.vertices_added); ++i)
        mesh.delete_vertex(Mesh::VertexHandle(static_cast<int>(i)), false);
      bent_stats = {};
      filled = filler.fill(mesh, trimmed.vertices, hole_id, k, params.fill, trimmed.bridge_after);
    }
    // The rim's depth after the fill, not before (core/rim_depth.h).
    if (filled) stats.rim_vertices_deepened += deepen_rim(mesh, trimmed.vertices, raw, k, params.rim_depth);
    stats.outline_vertices_added += bent_stats.vertices_added;
    // Each outcome is counted (and so reported in scan.json).
    if (filled) {
      ++stats.holes_filled;
      stats.holes_partly_filled += filled->loops_left_open > 0;
    } else if (filled.error().code == Errc::LimitExceeded) {
      ++stats.holes_too_long;
    } else {
      ++stats.holes_left_open;
    }
  }
}

Result<void> Reconstructor::Impl::recover_texture(const CaptureView& capture) {
  FrameSequence frames;
  frames.depth_intrinsics = capture.depth_intrinsics;
  frames.color_intrinsics = capture.color_intrinsics;
  frames.registration = capture.registration;
  frames.colors = capture.colors;
  frames.depths = capture.depths;
  frames.capture_index = capture.capture_index;
  const int c = capture.capture_index;
  if (capture.registration.registered && c >= 0 && static_cast<std::size_t>(c) < capture.colors.size()) {
    // Registered colour at another resolution than depth: the same optical
    // axis, scaled pixels — an identity extrinsic with scaled intrinsics.
    const ColorView& cc = capture.colors[static_cast<std::size_t>(c)];
    const Intrinsics& dk = capture.depth_intrinsics;
    if (!cc.empty() && (cc.width != dk.width || cc.height != dk.height)) {
      const double sx = static_cast<double>(cc.width) / dk.width, sy = static_cast<double>(cc.height) / dk.height;
      frames.color_intrinsics = Intrinsics{dk.fx * sx, dk.fy * sy, (dk.cx + 0.5) * sx - 0.5, (dk.cy + 0.5) * sy - 0.5,
                                           cc.width, cc.height, {}};
      frames.registration = Registration{};
      frames.registration.registered = false;
    }
  }
  // Hole k was filled from bridge loop k-1, which knows its occluder.
  const auto loops = bridge.loops();
  const std::size_t n_loops = std::min(loops.size(), hole_occluder.size());
  for (std::size_t i = 0; i < n_loops; ++i) hole_occluder[i] = loops[i].occluder;
  frames.hole_occluder = std::span<const std::uint8_t>(hole_occluder.data(), n_loops);

  Clock::time_point t = Clock::now();
  auto tracked = tracker.run(mesh, frames, params.track);
  if (!tracked) return std::unexpected(tracked.error());
  stats.timings[Stage::Track] = ms_since(t);
  t = Clock::now();
  auto textured = texturer.run(mesh, frames, tracker, params.texture);
  if (!textured) return std::unexpected(textured.error());
  stats.timings[Stage::Texture] = ms_since(t);
  report_regions(*tracked, *textured);
  return {};
}

void Reconstructor::Impl::report_regions(const TrackStats& track, const TextureStats& texture) {
  TextureRecoveryStats& out = stats.texture;
  out.rule_used = track.rule_used;
  out.warnings = track.warnings;
  out.colour_frames = track.frames;
  out.frames_tracked = track.frames_tracked;
  out.materials = texture.materials;
  out.recovered_faces = texture.recovered_faces;
  out.unseen_faces = texture.unseen_faces;
  const auto holes = tracker.holes();
  const auto face_frame = tracker.face_frame();
  out.regions = 0;
  for (const HoleTrack& h : holes) {
    if (h.faces == 0) continue;
    const int slot = out.regions++;
    if (slot >= kMaxReportedRegions) continue;
    OcclusionRegion& r = out.region[static_cast<std::size_t>(slot)];
    r = OcclusionRegion{};
    r.region = h.hole;
    r.occluder = h.occluder;
    r.faces = h.faces;
    r.faces_unseen = h.faces_unseen;
    r.faces_recovered = h.faces - h.faces_unseen;
    r.onset_frame = h.onset_frame;
    r.parts = h.parts;
    for (int p = 0; p < kMaxHoleParts; ++p) {
      r.part_onset_frame[p] = p < h.parts ? h.part_onset(p) : -1;
      r.part_faces[p] = p < h.parts ? h.part_face_count(p) : 0;
    }
    r.method = track.rule_used;
    r.sway_px = h.sway_px;
    std::fill(frame_faces.begin(), frame_faces.end(), 0);
    for (auto fh : mesh.faces()) {
      const auto fi = static_cast<std::size_t>(fh.idx());
      if (mesh.data(fh).hole != h.hole || fi >= face_frame.size()) continue;
      const int k = face_frame[fi];
      if (k >= 0 && static_cast<std::size_t>(k) < frame_faces.size()) ++frame_faces[static_cast<std::size_t>(k)];
    }
    int best = -1;
    for (std::size_t k = 0; k < frame_faces.size(); ++k) {
      if (frame_faces[k] == 0) continue;
      ++r.frames_used;
      if (best < 0 || frame_faces[k] >= frame_faces[static_cast<std::size_t>(best)]) best = static_cast<int>(k);
    }
    r.source_frame = h.source_frame >= 0 ? h.source_frame : best;
  }
  // Why nothing was recovered, in the order a reader would look for it.
  out.recovered = out.recovered_faces > 0;
  if (out.recovered) out.note = "";
  else if (track.warnings & kTrackNoCaptureColor) out.note = track_warning_text(kTrackNoCaptureColor);
  else if (out.regions == 0) out.note = "no hidden region: nothing to recover";
  else if (track.warnings & kTrackSingleFrame) out.note = track_warning_text(kTrackSingleFrame);
  else if (track.warnings & kTrackFeaturesLost) out.note = track_warning_text(kTrackFeaturesLost);
  else out.note = track_warning_text(kTrackNoSource);
}

Result<ScanModel> Reconstructor::Impl::run(const CaptureView& capture) {
  have_model = false;
  stats = ReconstructStats{};
  if (auto ok = check_input(capture); !ok) return std::unexpected(ok.error());
  try {
    if (auto built = mesh_from_depth(capture); !built) return std::unexpected(built.error());
    if (auto textured = recover_texture(capture); !textured) return std::unexpected(textured.error());
  } catch (const std::exception& e) {
    // OpenCV, Eigen and OpenMesh report some failures by throwing; none may
    // leave core/.
    return fail(Errc::Internal, std::string("reconstruct: ") + e.what());
  }
  for (auto v : mesh.vertices()) stats.vertices += !mesh.status(v).deleted();
  for (auto f : mesh.faces()) stats.faces += !mesh.status(f).deleted();
  if (stats.faces == 0) return fail(Errc::InvalidInput, "capture: the person's depth gave no surface to model");
  have_model = true;
  ScanModel model;
  model.mesh = &mesh;
  model.texturing = texturing();
  model.stats = &stats;
  model.track = &tracker;
  model.occlusion = std::span<const OcclusionRegion>(stats.texture.region.data(),
                                                     static_cast<std::size_t>(stats.texture.reported_regions()));
  return model;
}

Reconstructor::Reconstructor(const Limits& limits, const ReconstructParams& params)
    : impl_(std::make_unique<Impl>(limits, params)) {}
Reconstructor::~Reconstructor() = default;

const Limits& Reconstructor::limits() const noexcept { return impl_->limits; }
const ReconstructParams& Reconstructor::params() const noexcept { return impl_->params; }
void Reconstructor::set_params(const ReconstructParams& params) { impl_->params = params; }

Result<ScanModel> Reconstructor::run(const CaptureView& capture) { return impl_->run(capture); }

Result<ObjWriteStats> Reconstructor::write(const std::filesystem::path& dir) {
  if (!impl_->have_model) return fail(Errc::InvalidInput, "write: no successful run to write");
  const Clock::time_point t = Clock::now();
  auto written = write_obj_model(dir, impl_->mesh, impl_->texturing());
  impl_->stats.timings[Stage::Write] = ms_since(t);
  if (!written || !impl_->params.write_preview) return written;
  const Clock::time_point tp = Clock::now();
  auto rendered = impl_->previewer.render(impl_->mesh, impl_->texturing());
  if (!rendered) return std::unexpected(rendered.error());
  impl_->stats.preview_ms = ms_since(tp);
  if (auto png = write_png_color(dir / "preview.png", impl_->previewer.image()); !png)
    return std::unexpected(png.error());
  impl_->stats.timings[Stage::Write] = ms_since(t);
  return written;
}

}  // namespace boothscan::core
