#include "core/metrics.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

namespace boothscan::core {
namespace {

using Vec3 = OpenMesh::Vec3d;

struct Projector {
  const Intrinsics& k;
  // Pixel (rounded) of a camera-frame point, or false when behind the camera.
  bool pixel(const Vec3& p, int& u, int& v) const noexcept {
    if (!(p[2] > 1e-6)) return false;
    const auto px = k.nearest_pixel(p[0], p[1], p[2]);
    u = px[0];
    v = px[1];
    return u >= 0 && v >= 0 && u < k.width && v < k.height;
  }
  Vec3 lift(int u, int v, std::uint16_t depth_mm) const noexcept {
    const double z = depth_mm * 1e-3;
    return {(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z};
  }
};

bool is_occluder(const GroundTruth& truth, std::uint8_t label) noexcept {
  return label < 64 && label != 0 && ((truth.occluder_labels >> label) & 1u);
}

// True when the face's centroid and its three edge midpoints each project to a
// pixel the visible truth has depth at, within tol_m of their own depth: the
// face lies on a real surface, however steep. Depth along the ray, not 3-D
// distance: on a steep surface it is the larger of the two, so the test errs
// toward calling a face a curtain.
bool on_true_surface(const std::array<Vec3, 3>& p, DepthView visible_mm, const Projector& proj, double tol_m) {
  const Vec3 points[4] = {(p[0] + p[1] + p[2]) / 3.0, (p[0] + p[1]) / 2.0, (p[1] + p[2]) / 2.0, (p[2] + p[0]) / 2.0};
  for (const Vec3& q : points) {
    int u = 0, v = 0;
    if (!proj.pixel(q, u, v)) return false;
    const std::uint16_t z_mm = visible_mm.at(u, v);
    if (z_mm == 0 || std::abs(q[2] - z_mm * 1e-3) > tol_m) return false;
  }
  return true;
}

// No non-empty visible truth within spike_m of p's depth in the 5x5 pixels
// around its projection (a vertex projecting outside the image is not judged).
bool is_spike(const Vec3& p, DepthView visible_mm, const Projector& proj, double spike_m) {
  int u = 0, v = 0;
  if (!proj.pixel(p, u, v)) return false;
  for (int y = std::max(0, v - 2); y <= std::min(visible_mm.height - 1, v + 2); ++y)
    for (int x = std::max(0, u - 2); x <= std::min(visible_mm.width - 1, u + 2); ++x) {
      const std::uint16_t d = visible_mm.at(x, y);
      if (d != 0 && std::abs(d * 1e-3 - p[2]) <= spike_m) return false;
    }
  return true;
}

// Distance from p to the surface that a depth image forms as a grid of
// triangles (two per 2x2 quad of valid, same-layer pixels whose label passes
// `keep`), searched within `cap_m` of p's projection.
template <class Keep>
double distance_to_depth_surface(const Vec3& p, DepthView depth, GreyView labels, const Projector& proj,
                                 double cap_m, Keep keep) {
  int u = 0, v = 0;
  if (!proj.pixel(p, u, v)) return cap_m;
  const int r = static_cast<int>(std::ceil(cap_m * proj.k.fx / p[2])) + 1;
  double best = cap_m;
  const int x0 = std::max(0, u - r), x1 = std::min(depth.width - 2, u + r);
  const int y0 = std::max(0, v - r), y1 = std::min(depth.height - 2, v + r);
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const std::uint16_t d[4] = {depth.at(x, y), depth.at(x + 1, y), depth.at(x, y + 1), depth.at(x + 1, y + 1)};
      bool ok = true;
      int lo = 65535, hi = 0;
      for (int i = 0; i < 4; ++i) {
        const int qx = x + (i & 1), qy = y + (i >> 1);
        if (d[i] == 0 || !keep(labels.at(qx, qy))) ok = false;
        lo = std::min<int>(lo, d[i]);
        hi = std::max<int>(hi, d[i]);
      }
      // A quad straddling a depth step is not surface: it would be a curtain
      // in the truth itself.
      if (!ok || hi - lo > 30) continue;
      const Vec3 a = proj.lift(x, y, d[0]), b = proj.lift(x + 1, y, d[1]);
      const Vec3 c = proj.lift(x, y + 1, d[2]), e = proj.lift(x + 1, y + 1, d[3]);
      best = std::min({best, point_triangle_distance(p, a, b, c), point_triangle_distance(p, b, e, c)});
    }
  return best;
}

void rms_and_median(std::vector<double>& values, double& rms_mm, double& median_mm) {
  if (values.empty()) {
    rms_mm = median_mm = 0;
    return;
  }
  double sum_sq = 0;
  for (double d : values) sum_sq += d * d;
  rms_mm = std::sqrt(sum_sq / static_cast<double>(values.size())) * 1e3;
  auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  median_mm = *mid * 1e3;
}

double face_area(const Vec3& a, const Vec3& b, const Vec3& c) { return 0.5 * ((b - a) % (c - a)).norm(); }

}  // namespace

double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) noexcept {
  // Closest point by Voronoi regions of the triangle (vertices, edges, face).
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab | ap, d2 = ac | ap;
  if (d1 <= 0 && d2 <= 0) return ap.norm();
  const Vec3 bp = p - b;
  const double d3 = ab | bp, d4 = ac | bp;
  if (d3 >= 0 && d4 <= d3) return bp.norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double t = d1 / (d1 - d3);
    return (p - (a + ab * t)).norm();
  }
  const Vec3 cp = p - c;
  const double d5 = ab | cp, d6 = ac | cp;
  if (d6 >= 0 && d5 <= d6) return cp.norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double t = d2 / (d2 - d6);
    return (p - (a + ac * t)).norm();
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return (p - (b + (c - b) * t)).norm();
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) return std::min({ap.norm(), bp.norm(), cp.norm()});  // degenerate
  const double v = vb / denom, w = vc / denom;
  return (p - (a + ab * v + ac * w)).norm();
}

Result<QualityReport> evaluate_mesh(const Mesh& mesh, const GroundTruth& truth, const MetricsParams& params) {
  const Intrinsics& k = truth.intrinsics;
  if (!k.valid()) return fail(Errc::InvalidInput, "evaluate: ground-truth intrinsics are invalid");
  for (auto [name, w, h] : {std::tuple{"visible depth", truth.visible_depth_mm.width, truth.visible_depth_mm.height},
                            {"labels", truth.labels.width, truth.labels.height},
                            {"hidden depth", truth.hidden_depth_mm.width, truth.hidden_depth_mm.height},
                            {"hidden labels", truth.hidden_labels.width, truth.hidden_labels.height}})
    if (w != k.width || h != k.height)
      return fail(Errc::InvalidInput, std::string("evaluate: ground-truth ") + name + " is " + std::to_string(w) +
                                          "x" + std::to_string(h) + ", intrinsics say " + std::to_string(k.width) +
                                          "x" + std::to_string(k.height));
  const Projector proj{k};
  QualityReport report;

  // Hidden pixels: covered by an occluder in the capture, the person's body
  // in the render without occluders.
  const int W = k.width, H = k.height;
  std::vector<std::uint8_t> hidden(static_cast<std::size_t>(W) * H, 0), region(hidden.size(), 0);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      if (is_occluder(truth, truth.labels.at(x, y)) && truth.hidden_labels.at(x, y) != 0 &&
          !is_occluder(truth, truth.hidden_labels.at(x, y)) && truth.hidden_depth_mm.at(x, y) != 0) {
        hidden[static_cast<std::size_t>(y) * W + x] = 1;
        ++report.hidden_pixels;
      }
  const int rd = params.region_dilate_px;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      if (hidden[static_cast<std::size_t>(y) * W + x])
        for (int yy = std::max(0, y - rd); yy <= std::min(H - 1, y + rd); ++yy)
          for (int xx = std::max(0, x - rd); xx <= std::min(W - 1, x + rd); ++xx)
            region[static_cast<std::size_t>(yy) * W + xx] = 1;

  // Layer of each vertex: on the occluder when its pixel shows an occluder
  // and it lies on that surface; else on the body.
  std::vector<std::uint8_t> on_occluder(mesh.n_vertices(), 0);
  for (auto v : mesh.vertices()) {
    if (mesh.status(v).deleted()) continue;
    ++report.vertices;
    int u = 0, w = 0;
    const Vec3& p = mesh.point(v);
    if (!proj.pixel(p, u, w)) continue;
    if (is_occluder(truth, truth.labels.at(u, w)) && truth.visible_depth_mm.at(u, w) != 0 &&
        std::abs(p[2] - truth.visible_depth_mm.at(u, w) * 1e-3) <= params.occluder_layer_tol_m)
      on_occluder[v.idx()] = 1;
  }

  // Faces: area, curtain residue, validity, the paper's metrics in the region.
  double total_area = 0, curtain_area = 0, on_surface_area = 0, slant_sum = 0, irregularity_sum = 0;
  int slant_edges = 0;
  std::vector<std::array<int, 3>> triples;
  triples.reserve(mesh.n_faces());
  for (auto f : mesh.faces()) {
    if (mesh.status(f).deleted()) continue;
    ++report.faces;
    std::array<Vec3, 3> p;
    std::array<int, 3> ids;
    int n = 0, occ = 0;
    double zmin = 1e9, zmax = -1e9;
    for (auto v : mesh.fv_range(f)) {
      p[n] = mesh.point(v);
      ids[n] = v.idx();
      occ += on_occluder[v.idx()];
      zmin = std::min(zmin, p[n][2]);
      zmax = std::max(zmax, p[n][2]);
      ++n;
    }
    const double area = face_area(p[0], p[1], p[2]);
    total_area += area;
    if (occ > 0 && occ < 3 && zmax - zmin > params.layer_gap_m) {
      (on_true_surface(p, truth.visible_depth_mm, proj, params.curtain_surface_tol_m) ? on_surface_area
                                                                                     : curtain_area) += area;
    }
    if (area < 1e-10 || ids[0] == ids[1] || ids[1] == ids[2] || ids[0] == ids[2]) ++report.validity.degenerate_faces;
    const Vec3 normal = (p[1] - p[0]) % (p[2] - p[0]);
    const Vec3 centroid = (p[0] + p[1] + p[2]) / 3.0;
    if ((normal | centroid) > 0) ++report.validity.back_facing_faces;
    std::sort(ids.begin(), ids.end());
    triples.push_back(ids);

    if (mesh.data(f).hole != 0) {
      // A filled face must lie behind the occluder wherever it is seen through it.
      bool crosses = false;
      for (const Vec3& q : {p[0], p[1], p[2], centroid}) {
        int u = 0, w = 0;
        if (!proj.pixel(q, u, w)) continue;
        const std::uint16_t occluder_mm = truth.visible_depth_mm.at(u, w);
        if (is_occluder(truth, truth.labels.at(u, w)) && occluder_mm != 0 && q[2] < occluder_mm * 1e-3 - 0.002)
          crosses = true;
      }
      report.validity.filled_faces_crossing_occluder += crosses;
    }

    int cu = 0, cv = 0;
    if (proj.pixel(centroid, cu, cv) && region[static_cast<std::size_t>(cv) * W + cu]) {
      ++report.region_faces;
      const double perimeter = (p[1] - p[0]).norm() + (p[2] - p[1]).norm() + (p[0] - p[2]).norm();
      if (area > 1e-12) irregularity_sum += perimeter * perimeter / (4 * std::numbers::pi * area);
      for (int i = 0; i < 3; ++i) {
        const Vec3 e = p[(i + 1) % 3] - p[i];
        const double len = e.norm();
        if (len > 0) {
          slant_sum += std::abs(e[2]) / len;
          ++slant_edges;
        }
      }
    }
  }
  report.curtain_residue = total_area > 0 ? curtain_area / total_area : 0;
  report.layer_faces_on_surface = total_area > 0 ? on_surface_area / total_area : 0;
  report.edge_slant_s = slant_edges ? slant_sum / slant_edges : 0;
  report.irregularity_i = report.region_faces ? irregularity_sum / report.region_faces : 0;
  std::sort(triples.begin(), triples.end());
  for (std::size_t i = 1; i < triples.size(); ++i) report.validity.duplicate_faces += triples[i] == triples[i - 1];

  for (auto e : mesh.edges()) {
    if (mesh.status(e).deleted()) continue;
    // A halfedge structure cannot hold a third face on an edge; count a
    // boundary edge on both sides (a dangling edge) as broken instead.
    if (mesh.is_boundary(mesh.halfedge_handle(e, 0)) && mesh.is_boundary(mesh.halfedge_handle(e, 1)))
      ++report.validity.non_manifold_edges;
  }

  // Surface gradient (paper eq. 7) over region vertices and their one-rings,
  // with g = depth; terms along an axis the edge does not move in are skipped.
  double gradient_sum = 0;
  int gradient_vertices = 0;
  for (auto v : mesh.vertices()) {
    if (mesh.status(v).deleted()) continue;
    if (!mesh.is_manifold(v)) ++report.validity.non_manifold_vertices;
    int u = 0, w = 0;
    const Vec3& p = mesh.point(v);
    if (!proj.pixel(p, u, w) || !region[static_cast<std::size_t>(w) * W + u]) continue;
    double ring = 0;
    int ring_n = 0;
    for (auto n : mesh.vv_range(v)) {
      const Vec3& q = mesh.point(n);
      const double dg = std::abs(p[2] - q[2]);
      double term = 0;
      if (std::abs(p[0] - q[0]) > 1e-6) term += dg / std::abs(p[0] - q[0]);
      if (std::abs(p[1] - q[1]) > 1e-6) term += dg / std::abs(p[1] - q[1]);
      ring += term;
      ++ring_n;
    }
    if (ring_n) {
      gradient_sum += ring / ring_n;
      ++gradient_vertices;
    }
  }
  report.surface_gradient_f = gradient_vertices ? gradient_sum / gradient_vertices : 0;

  // Vertex accuracy: filled vertices against the hidden surface, the others
  // (off the occluder) against the visible one.
  auto body = [&](std::uint8_t label) { return label != 0 && !is_occluder(truth, label); };
  auto any_person = [](std::uint8_t label) { return label != 0; };
  std::vector<double> hidden_d, visible_d;
  for (auto v : mesh.vertices()) {
    if (mesh.status(v).deleted()) continue;
    const Vec3& p = mesh.point(v);
    if (mesh.data(v).kind == VertexKind::Filled) {
      const double d = distance_to_depth_surface(p, truth.hidden_depth_mm, truth.hidden_labels, proj,
                                                 params.distance_cap_m, body);
      report.filled_misses += d >= params.distance_cap_m;
      hidden_d.push_back(d);
    } else {
      const double d = distance_to_depth_surface(p, truth.visible_depth_mm, truth.labels, proj,
                                                 params.distance_cap_m, any_person);
      report.visible_misses += d >= params.distance_cap_m;
      report.visible_spikes += is_spike(p, truth.visible_depth_mm, proj, params.spike_depth_m) ? 1 : 0;
      visible_d.push_back(d);
    }
  }
  report.filled_vertices = static_cast<int>(hidden_d.size());
  report.visible_vertices = static_cast<int>(visible_d.size());
  rms_and_median(hidden_d, report.hidden_rms_mm, report.hidden_median_mm);
  rms_and_median(visible_d, report.visible_rms_mm, report.visible_median_mm);

  // Completeness: faces binned by the image rectangle they cover (grown by
  // the search radius), then each hidden pixel's 3D point looks for a face
  // within the radius in its bin.
  if (report.hidden_pixels > 0) {
    constexpr int kBin = 8;
    const int bw = (W + kBin - 1) / kBin, bh = (H + kBin - 1) / kBin;
    std::vector<std::vector<int>> bins(static_cast<std::size_t>(bw) * bh);
    for (auto f : mesh.faces()) {
      if (mesh.status(f).deleted()) continue;
      double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9, zmin = 1e9;
      for (auto v : mesh.fv_range(f)) {
        const Vec3& p = mesh.point(v);
        if (!(p[2] > 1e-6)) continue;
        const double u = p[0] * k.fx / p[2] + k.cx, w = p[1] * k.fy / p[2] + k.cy;
        umin = std::min(umin, u), umax = std::max(umax, u), vmin = std::min(vmin, w), vmax = std::max(vmax, w);
        zmin = std::min(zmin, p[2]);
      }
      if (zmin > 1e8) continue;
      const double grow = params.completeness_radius_m * k.fx / zmin + 1;
      const int bx0 = std::clamp(static_cast<int>((umin - grow) / kBin), 0, bw - 1);
      const int bx1 = std::clamp(static_cast<int>((umax + grow) / kBin), 0, bw - 1);
      const int by0 = std::clamp(static_cast<int>((vmin - grow) / kBin), 0, bh - 1);
      const int by1 = std::clamp(static_cast<int>((vmax + grow) / kBin), 0, bh - 1);
      for (int by = by0; by <= by1; ++by)
        for (int bx = bx0; bx <= bx1; ++bx) bins[static_cast<std::size_t>(by) * bw + bx].push_back(f.idx());
    }
    int covered = 0;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        if (!hidden[static_cast<std::size_t>(y) * W + x]) continue;
        const Vec3 q = proj.lift(x, y, truth.hidden_depth_mm.at(x, y));
        for (int fi : bins[static_cast<std::size_t>(y / kBin) * bw + x / kBin]) {
          const auto f = mesh.face_handle(fi);
          std::array<Vec3, 3> p;
          int n = 0;
          for (auto v : mesh.fv_range(f)) p[n++] = mesh.point(v);
          if (point_triangle_distance(q, p[0], p[1], p[2]) <= params.completeness_radius_m) {
            ++covered;
            break;
          }
        }
      }
    report.hidden_completeness = static_cast<double>(covered) / report.hidden_pixels;
  } else {
    report.hidden_completeness = 1.0;
  }
  return report;
}

void print_quality_table(std::FILE* out, std::span<const QualityColumn> columns) {
  auto row = [&](const char* label, auto value_of, const char* format) {
    std::fprintf(out, "  %-40s", label);
    for (const QualityColumn& c : columns) std::fprintf(out, format, value_of(c.report));
    std::fputc('\n', out);
  };
  std::fprintf(out, "  %-40s", "quality");
  for (const QualityColumn& c : columns) std::fprintf(out, " %14s", c.name.c_str());
  std::fputc('\n', out);
  using R = const QualityReport&;
  row("edge slant S (occlusion region)", [](R r) { return r.edge_slant_s; }, " %14.4f");
  row("irregularity I (occlusion region)", [](R r) { return r.irregularity_i; }, " %14.4f");
  row("surface gradient F (occlusion region)", [](R r) { return r.surface_gradient_f; }, " %14.4f");
  row("curtain residue (% of area)", [](R r) { return r.curtain_residue * 100; }, " %14.4f");
  row("  layer-spanning, on the surface (%)", [](R r) { return r.layer_faces_on_surface * 100; }, " %14.4f");
  row("hidden-surface completeness (%)", [](R r) { return r.hidden_completeness * 100; }, " %14.2f");
  row("hidden-surface RMS (mm)", [](R r) { return r.hidden_rms_mm; }, " %14.2f");
  row("hidden-surface median (mm)", [](R r) { return r.hidden_median_mm; }, " %14.2f");
  row("visible-surface RMS (mm)", [](R r) { return r.visible_rms_mm; }, " %14.2f");
  row("  spikes (visible vertices > 0.2 m off it)", [](R r) { return r.visible_spikes; }, " %14d");
  row("vertices", [](R r) { return r.vertices; }, " %14d");
  row("faces", [](R r) { return r.faces; }, " %14d");
  row("filled vertices", [](R r) { return r.filled_vertices; }, " %14d");
  row("degenerate / duplicate faces", [](R r) { return r.validity.degenerate_faces + r.validity.duplicate_faces; },
      " %14d");
  row("non-manifold edges + vertices",
      [](R r) { return r.validity.non_manifold_edges + r.validity.non_manifold_vertices; }, " %14d");
  row("back-facing faces", [](R r) { return r.validity.back_facing_faces; }, " %14d");
  row("filled faces crossing the occluder", [](R r) { return r.validity.filled_faces_crossing_occluder; }, " %14d");
  row("mesh valid", [](R r) { return r.validity.valid() ? "yes" : "no"; }, " %14s");
  bool any_texture = false;
  for (const QualityColumn& c : columns) any_texture = any_texture || c.texture.measured;
  if (!any_texture) return;
  auto trow = [&](const char* label, auto value_of, const char* format) {
    std::fprintf(out, "  %-40s", label);
    for (const QualityColumn& c : columns) {
      if (c.texture.measured) std::fprintf(out, format, value_of(c.texture));
      else std::fprintf(out, " %14s", "-");
    }
    std::fputc('\n', out);
  };
  using T = const TextureReport&;
  trow("onset found/truth per occluder", [](T t) { return t.onsets.c_str(); }, " %14s");
  trow("onset worst error (frames)", [](T t) { return t.onset_worst_error; }, " %14d");
  trow("recovered colour error (/255)", [](T t) { return t.recovered_mae; }, " %14.2f");
  trow("recovered texels occluder-like (%)", [](T t) { return t.occluder_like_pct; }, " %14.2f");
  trow("hidden pixels given a colour", [](T t) { return t.recovered_px; }, " %14d");
  trow("hidden pixels (truth)", [](T t) { return t.hidden_px; }, " %14d");
  trow("visible colour error (/255)", [](T t) { return t.visible_mae; }, " %14.2f");
}

}  // namespace boothscan::core
