#include "core/reconstructor.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <string>
#include <vector>

#include "core/lift.h"
#include "core/triangulate.h"

namespace boothscan::core {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

// Depth for a silhouette point: the smoothed, rounded contour may sit a pixel
// off the mask, so take the nearest masked pixel within a few pixels (ring by
// ring) — the point belongs to the surface it outlines.
struct BoundaryDepth {
  float depth_mm = 0.f;
  int x = 0, y = 0;  // the pixel it was read at
};

BoundaryDepth boundary_depth_mm(DepthView masked, int x, int y) {
  constexpr int kMaxRadius = 3;
  for (int r = 0; r <= kMaxRadius; ++r) {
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
  HoleFiller filler;
  CollapsedAreaRepair repair;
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

  // Texturing of the last run (material 0: the capture frame).
  std::vector<ObjMaterial> materials;
  std::vector<std::uint8_t> face_material;
  std::vector<FaceUv> face_uv;
  ColorImage blank;  // texture when a capture has no colour frame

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
        filler(l),
        repair(l),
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
        materials(1),
        blank(1, 1) {
    reserve_mesh(mesh, l);
    const std::size_t faces = mesh_capacity(l).faces;
    face_material.assign(faces, 0);
    face_uv.resize(faces);
    blank.at(0, 0) = Bgr8{128, 128, 128};
    materials[0].texture_file = "texture_0.png";
  }

  Result<void> check_input(const CaptureView& capture) const;
  Result<ScanModel> run(const CaptureView& capture);
  Result<void> mesh_from_depth(const CaptureView& capture);
  void fill_holes(const Intrinsics& k);
  void texture_from_capture(const CaptureView& capture);
  MeshTexturing texturing() const {
    return {std::span<const ObjMaterial>(materials), std::span<const std::uint8_t>(face_material),
            std::span<const FaceUv>(face_uv)};
  }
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
                                    " mm forms a component of core.segment.min_component_px = " +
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
  auto lifted = lifter.run(std::span(lift_points.data(), static_cast<std::size_t>(n_points)),
                           std::span(triangles.data(), cdt_triangles.size()), k, mesh);
  if (!lifted) return std::unexpected(lifted.error());
  // A silhouette vertex sits on the smoothed contour, up to a pixel or two
  // off the surface it bounds; at the body's flanks, where the surface runs
  // almost along the rays, that is several millimetres. Its 3D position is
  // taken from the pixel its depth came from (the vertex keeps its contour
  // pixel for the 2D stages).
  {
    const auto vertex_of = lifter.vertex_of_point();
    for (int i = 0; i < n_contour; ++i) {
      const auto vh = vertex_of[static_cast<std::size_t>(i)];
      if (!vh.is_valid()) continue;
      const PixelPoint q = boundary_pixel[static_cast<std::size_t>(i)];
      const double z = mesh.point(vh)[2];
      mesh.set_point(vh, Mesh::Point((q.x - k.cx) * z / k.fx, (q.y - k.cy) * z / k.fy, z));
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
  if (params.fill_holes) fill_holes(k);
  stats.timings[Stage::Fill] = ms_since(t);

  // 9. repair
  t = Clock::now();
  auto repaired = repair.run(mesh, curtain.marks(), params.repair);
  if (!repaired) return std::unexpected(repaired.error());
  stats.repair_triangles = repaired->notches_closed;
  stats.timings[Stage::Repair] = ms_since(t);

  // 10. smooth
  t = Clock::now();
  if (params.smooth.iterations > 0)
    if (auto r = smoother.run(mesh, params.smooth); !r) return std::unexpected(r.error());
  mesh.update_normals();
  stats.timings[Stage::Smooth] = ms_since(t);
  return {};
}

void Reconstructor::Impl::fill_holes(const Intrinsics& k) {
  std::uint16_t hole_id = 0;
  for (const BoundaryLoop& loop : bridge.loops()) {
    ++hole_id;
    auto filled = filler.fill(mesh, loop.vertices, hole_id, k, params.fill, loop.bridge_after);
    if (filled) {
      ++stats.holes_filled;
    } else if (filled.error().code == Errc::LimitExceeded) {
      // Reported in the stats (and so in scan.json); the hole stays open.
      ++stats.holes_too_long;
    }
  }
}

void Reconstructor::Impl::texture_from_capture(const CaptureView& capture) {
  // Every face takes UVs in the capture frame; texture recovery (stage 11-12)
  // replaces those of faces the capture frame does not see.
  ColorView image = blank.view();
  Intrinsics ck{1, 1, 0, 0, 1, 1};
  bool registered = true;
  if (!capture.colors.empty() && !capture.colors[capture.capture_index].empty()) {
    image = capture.colors[capture.capture_index];
    ck = capture.color_intrinsics.valid() ? capture.color_intrinsics : capture.depth_intrinsics;
    registered = capture.registration.registered;
  }
  materials[0].texture = image;
  const Intrinsics& dk = capture.depth_intrinsics;
  const auto& R = capture.registration.rotation;
  const auto& tr = capture.registration.translation_m;
  for (auto f : mesh.faces()) {
    face_material[f.idx()] = 0;
    int corner = 0;
    for (auto v : mesh.fv_range(f)) {
      const auto& p = mesh.point(v);
      float u = 0, w = 0;
      if (image.width == 1 && image.height == 1) {
        u = w = 0;
      } else if (registered) {
        // Same pixel grid: project with the depth intrinsics, scaled if the
        // colour image has another resolution.
        const double sx = static_cast<double>(image.width) / dk.width, sy = static_cast<double>(image.height) / dk.height;
        u = static_cast<float>((p[0] * dk.fx / p[2] + dk.cx) * sx);
        w = static_cast<float>((p[1] * dk.fy / p[2] + dk.cy) * sy);
      } else {
        const double x = R[0] * p[0] + R[1] * p[1] + R[2] * p[2] + tr[0];
        const double y = R[3] * p[0] + R[4] * p[1] + R[5] * p[2] + tr[1];
        const double z = R[6] * p[0] + R[7] * p[1] + R[8] * p[2] + tr[2];
        u = static_cast<float>(x * ck.fx / z + ck.cx);
        w = static_cast<float>(y * ck.fy / z + ck.cy);
      }
      OpenMesh::Vec2f uv = pixel_to_uv(u, w, image.width, image.height);
      uv[0] = std::clamp(uv[0], 0.f, 1.f);
      uv[1] = std::clamp(uv[1], 0.f, 1.f);
      face_uv[f.idx()].uv[corner++] = uv;
    }
  }
}

Result<ScanModel> Reconstructor::Impl::run(const CaptureView& capture) {
  have_model = false;
  stats = ReconstructStats{};
  if (auto ok = check_input(capture); !ok) return std::unexpected(ok.error());
  try {
    if (auto built = mesh_from_depth(capture); !built) return std::unexpected(built.error());
    const Clock::time_point t = Clock::now();
    texture_from_capture(capture);
    stats.timings[Stage::Texture] = ms_since(t);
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
  return written;
}

}  // namespace boothscan::core
