#include "core/texture_metrics.h"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "core/preview.h"

namespace boothscan::core {
namespace {

struct Sample {
  double c[3];
};

Sample sample_bilinear(const ColorView& img, float u, float v) {
  const float x = u * static_cast<float>(img.width) - 0.5f, y = (1.f - v) * static_cast<float>(img.height) - 0.5f;
  const int x0 = std::clamp(static_cast<int>(std::floor(x)), 0, img.width - 1);
  const int y0 = std::clamp(static_cast<int>(std::floor(y)), 0, img.height - 1);
  const int x1 = std::min(x0 + 1, img.width - 1), y1 = std::min(y0 + 1, img.height - 1);
  const double fx = std::clamp(x - static_cast<float>(x0), 0.f, 1.f), fy = std::clamp(y - static_cast<float>(y0), 0.f, 1.f);
  const Bgr8 a = img.at(x0, y0), b = img.at(x1, y0), c = img.at(x0, y1), d = img.at(x1, y1);
  Sample s;
  const std::uint8_t Bgr8::*ch[3] = {&Bgr8::b, &Bgr8::g, &Bgr8::r};
  for (int i = 0; i < 3; ++i)
    s.c[i] = (1 - fy) * ((1 - fx) * (a.*ch[i]) + fx * (b.*ch[i])) + fy * ((1 - fx) * (c.*ch[i]) + fx * (d.*ch[i]));
  return s;
}

double l1(const Sample& s, const Bgr8& p) {
  return std::fabs(s.c[0] - p.b) + std::fabs(s.c[1] - p.g) + std::fabs(s.c[2] - p.r);
}

bool near_label_edge(const GreyView& labels, int x, int y, int margin) {
  const std::uint8_t l = labels.at(x, y);
  for (int dy = -margin; dy <= margin; ++dy)
    for (int dx = -margin; dx <= margin; ++dx) {
      const int xx = x + dx, yy = y + dy;
      if (xx < 0 || yy < 0 || xx >= labels.width || yy >= labels.height) continue;
      if (labels.at(xx, yy) != l) return true;
    }
  return false;
}

}  // namespace

Result<TextureQuality> evaluate_recovery(const Tracker& track, std::span<const ColorView> colors,
                                         const TextureTruth& truth, const TextureMetricsParams& params,
                                         const RecoveryPoint& where) {
  const Intrinsics& k = truth.intrinsics;
  const int w = k.width, h = k.height;
  auto sized = [&](const auto& v) { return !v.empty() && v.width == w && v.height == h; };
  if (!k.valid() || !sized(truth.visible_color) || !sized(truth.hidden_color) || !sized(truth.labels) ||
      !sized(truth.hidden_labels))
    return fail(Errc::InvalidInput, "texture metrics: truth images missing or not of the intrinsics' size");
  TextureQuality q;
  double rec[3]{};
  int occ_like = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::uint8_t label = truth.labels.at(x, y), behind = truth.hidden_labels.at(x, y);
      const bool occluder = label < 64 && ((truth.occluder_labels >> label) & 1u);
      const bool behind_is_occluder = behind < 64 && ((truth.occluder_labels >> behind) & 1u);
      if (!occluder || behind == 0 || behind_is_occluder) continue;
      if (near_label_edge(truth.labels, x, y, params.edge_margin_px) ||
          near_label_edge(truth.hidden_labels, x, y, params.edge_margin_px))
        continue;
      ++q.hidden_truth_px;
      int frame = -1;
      float fx = 0, fy = 0;
      if (!track.recovered_pixel(x, y, frame, fx, fy) || static_cast<std::size_t>(frame) >= colors.size()) continue;
      const ColorView& img = colors[static_cast<std::size_t>(frame)];
      if (img.empty() || (where && !where(x, y, frame, fx, fy))) continue;
      const OpenMesh::Vec2f uv = pixel_to_uv(fx, fy, img.width, img.height);
      const Sample s = sample_bilinear(img, uv[0], uv[1]);
      const Bgr8 t = truth.hidden_color.at(x, y), o = truth.visible_color.at(x, y);
      rec[0] += std::fabs(s.c[0] - t.b);
      rec[1] += std::fabs(s.c[1] - t.g);
      rec[2] += std::fabs(s.c[2] - t.r);
      ++q.recovered_px;
      const int dist = std::abs(t.b - o.b) + std::abs(t.g - o.g) + std::abs(t.r - o.r);
      if (dist > params.distinct_l1) {
        ++q.distinct_px;
        if (l1(s, o) < l1(s, t)) ++occ_like;
      }
    }
  for (int i = 0; i < 3; ++i) q.recovered_mae[i] = q.recovered_px ? rec[i] / q.recovered_px : 0;
  q.recovered_mae_mean = (q.recovered_mae[0] + q.recovered_mae[1] + q.recovered_mae[2]) / 3;
  q.occluder_like_fraction = q.distinct_px ? static_cast<double>(occ_like) / q.distinct_px : 0;
  return q;
}

Result<TextureReport> evaluate_scan_texture(const Mesh& mesh, const MeshTexturing& texturing, const Tracker& track,
                                            std::span<const ColorView> colors, const TextureTruth& truth) {
  auto visible = evaluate_texture(mesh, texturing, truth);
  if (!visible) return std::unexpected(visible.error());
  auto recovered = evaluate_recovery(track, colors, truth);
  if (!recovered) return std::unexpected(recovered.error());
  TextureReport r;
  r.measured = true;
  r.recovered_mae = recovered->recovered_mae_mean;
  r.occluder_like_pct = 100 * recovered->occluder_like_fraction;
  r.recovered_px = recovered->recovered_px;
  r.hidden_px = recovered->hidden_truth_px;
  r.visible_mae = visible->visible_mae_mean;
  const std::vector<int> found = onsets_per_truth_occluder(mesh, track, truth);
  r.onset_worst_error = 0;
  for (std::size_t o = 0; o < found.size(); ++o) {
    if (!r.onsets.empty()) r.onsets += ' ';
    r.onsets += (found[o] >= 0 ? std::to_string(found[o]) : std::string("-")) + "/" +
                std::to_string(truth.onset_frames[o]);
    if (truth.onset_frames[o] < 0) continue;
    if (found[o] < 0) r.onset_worst_error = -1;
    else if (r.onset_worst_error >= 0) r.onset_worst_error = std::max(r.onset_worst_error, std::abs(found[o] - truth.onset_frames[o]));
  }
  return r;
}

std::vector<int> onsets_per_truth_occluder(const Mesh& mesh, const Tracker& track, const TextureTruth& truth) {
  std::vector<int> found(truth.onset_frames.size(), -2), faces(truth.onset_frames.size(), 0);
  for (const HoleTrack& h : track.holes())
    for (int p = 0; p < h.parts; ++p) {
      const int o = truth_occluder_of_region(mesh, h.hole, truth, track.face_part(), h.parts > 1 ? p : -1);
      if (o < 0 || static_cast<std::size_t>(o) >= found.size()) continue;
      if (h.part_face_count(p) > faces[static_cast<std::size_t>(o)]) {
        faces[static_cast<std::size_t>(o)] = h.part_face_count(p);
        found[static_cast<std::size_t>(o)] = h.part_onset(p);
      }
    }
  return found;
}

int truth_occluder_of_region(const Mesh& mesh, int hole, const TextureTruth& truth,
                             std::span<const std::uint8_t> face_part, int part) {
  const Intrinsics& k = truth.intrinsics;
  std::vector<int> votes(truth.occluder_parts.size(), 0);
  if (votes.empty() || truth.labels.empty()) return -1;
  for (auto fh : mesh.faces()) {
    if (mesh.data(fh).hole != hole) continue;
    if (part >= 0 && (static_cast<std::size_t>(fh.idx()) >= face_part.size() ||
                      face_part[static_cast<std::size_t>(fh.idx())] != part))
      continue;
    OpenMesh::Vec3d c(0, 0, 0);
    for (auto vh : mesh.fv_range(fh)) c += mesh.point(vh);
    c /= 3.0;
    if (!(c[2] > 1e-6)) continue;
    const auto [x, y] = k.nearest_pixel(c[0], c[1], c[2]);
    if (x < 0 || y < 0 || x >= truth.labels.width || y >= truth.labels.height) continue;
    const std::uint8_t label = truth.labels.at(x, y);
    if (label >= 64) continue;
    for (std::size_t o = 0; o < votes.size(); ++o)
      if ((truth.occluder_parts[o] >> label) & 1u) ++votes[o];
  }
  int best = -1;
  for (std::size_t o = 0; o < votes.size(); ++o)
    if (votes[o] > 0 && (best < 0 || votes[o] > votes[static_cast<std::size_t>(best)])) best = static_cast<int>(o);
  return best;
}

Result<TextureQuality> evaluate_texture(const Mesh& mesh, const MeshTexturing& tex, const TextureTruth& truth,
                                        const TextureMetricsParams& params) {
  const Intrinsics& k = truth.intrinsics;
  const int w = k.width, h = k.height;
  auto sized = [&](const auto& v) { return !v.empty() && v.width == w && v.height == h; };
  if (!k.valid() || !sized(truth.visible_color) || !sized(truth.hidden_color) || !sized(truth.labels) ||
      !sized(truth.hidden_labels))
    return fail(Errc::InvalidInput, "texture metrics: truth images missing or not of the intrinsics' size");
  if (tex.face_material.size() < mesh.n_faces() || tex.face_uv.size() < mesh.n_faces())
    return fail(Errc::InvalidInput, "texture metrics: texturing has fewer entries than the mesh has faces");

  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  // Per pixel, per class (0 visible, 1 recovered): nearest face and its sample.
  std::vector<float> zbuf[2] = {std::vector<float>(n, std::numeric_limits<float>::max()),
                                std::vector<float>(n, std::numeric_limits<float>::max())};
  std::vector<Sample> samples[2] = {std::vector<Sample>(n), std::vector<Sample>(n)};
  // Whole-mesh z-buffer: a visible-region pixel counts only where a hole-0 face is frontmost.
  std::vector<std::uint8_t> front_is_visible(n, 0);
  std::vector<float> zall(n, std::numeric_limits<float>::max());
  for (auto fh : mesh.faces()) {
    const auto fi = static_cast<std::size_t>(fh.idx());
    const int cls = mesh.data(fh).hole > 0 ? 1 : 0;
    const std::size_t m = tex.face_material[fi];
    if (m >= tex.materials.size() || tex.materials[m].texture.empty()) continue;
    const ColorView& img = tex.materials[m].texture;
    float xs[3], ys[3], zs[3];
    int i = 0;
    for (auto vh : mesh.fv_range(fh)) {
      if (i >= 3) break;
      const auto p = mesh.point(vh);
      if (!(p[2] > 1e-6)) { i = -1; break; }
      xs[i] = static_cast<float>(k.fx * p[0] / p[2] + k.cx);
      ys[i] = static_cast<float>(k.fy * p[1] / p[2] + k.cy);
      zs[i] = static_cast<float>(p[2]);
      ++i;
    }
    if (i != 3) continue;
    const auto& uv = tex.face_uv[fi].uv;
    raster_triangle(xs[0], ys[0], xs[1], ys[1], xs[2], ys[2], w, h, [&](int x, int y, float b0, float b1, float b2) {
      const std::size_t p = static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x);
      const float z = b0 * zs[0] + b1 * zs[1] + b2 * zs[2];
      if (z < zall[p]) {
        zall[p] = z;
        front_is_visible[p] = cls == 0;
      }
      if (z >= zbuf[cls][p]) return;
      zbuf[cls][p] = z;
      const float u = b0 * uv[0][0] + b1 * uv[1][0] + b2 * uv[2][0];
      const float v = b0 * uv[0][1] + b1 * uv[1][1] + b2 * uv[2][1];
      samples[cls][p] = sample_bilinear(img, u, v);
    });
  }

  TextureQuality q;
  double rec[3]{}, vis[3]{};
  int occ_like = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x);
      const std::uint8_t label = truth.labels.at(x, y);
      const bool occluder = label < 64 && ((truth.occluder_labels >> label) & 1u);
      const std::uint8_t behind = truth.hidden_labels.at(x, y);
      const bool behind_is_occluder = behind < 64 && ((truth.occluder_labels >> behind) & 1u);
      if (near_label_edge(truth.labels, x, y, params.edge_margin_px) ||
          near_label_edge(truth.hidden_labels, x, y, params.edge_margin_px))
        continue;
      const bool hidden_truth = occluder && behind != 0 && !behind_is_occluder;
      q.hidden_truth_px += hidden_truth;
      if (hidden_truth && zbuf[1][p] < std::numeric_limits<float>::max()) {
        const Sample& s = samples[1][p];
        const Bgr8 t = truth.hidden_color.at(x, y), o = truth.visible_color.at(x, y);
        rec[0] += std::fabs(s.c[0] - t.b);
        rec[1] += std::fabs(s.c[1] - t.g);
        rec[2] += std::fabs(s.c[2] - t.r);
        ++q.recovered_px;
        const int dist = std::abs(t.b - o.b) + std::abs(t.g - o.g) + std::abs(t.r - o.r);
        if (dist > params.distinct_l1) {
          ++q.distinct_px;
          if (l1(s, o) < l1(s, t)) ++occ_like;
        }
      }
      if (label != 0 && front_is_visible[p] && zbuf[0][p] < std::numeric_limits<float>::max()) {
        const Sample& s = samples[0][p];
        const Bgr8 t = truth.visible_color.at(x, y);
        vis[0] += std::fabs(s.c[0] - t.b);
        vis[1] += std::fabs(s.c[1] - t.g);
        vis[2] += std::fabs(s.c[2] - t.r);
        ++q.visible_px;
      }
    }
  for (int i = 0; i < 3; ++i) {
    q.recovered_mae[i] = q.recovered_px ? rec[i] / q.recovered_px : 0;
    q.visible_mae[i] = q.visible_px ? vis[i] / q.visible_px : 0;
  }
  q.recovered_mae_mean = (q.recovered_mae[0] + q.recovered_mae[1] + q.recovered_mae[2]) / 3;
  q.visible_mae_mean = (q.visible_mae[0] + q.visible_mae[1] + q.visible_mae[2]) / 3;
  q.occluder_like_fraction = q.distinct_px ? static_cast<double>(occ_like) / q.distinct_px : 0;
  return q;
}

}  // namespace boothscan::core
