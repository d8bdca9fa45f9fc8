#include "core/texture.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace boothscan::core {
namespace {

constexpr int kPlaceholderSize = 8;
constexpr Bgr8 kNeutral{128, 128, 128};

OpenMesh::Vec2f uv_of(float x, float y, int w, int h) {
  x = std::clamp(x, 0.f, static_cast<float>(w - 1));
  y = std::clamp(y, 0.f, static_cast<float>(h - 1));
  return pixel_to_uv(x, y, w, h);
}

}  // namespace

Texturer::Texturer(const Limits& limits) {
  const MeshCapacity cap = mesh_capacity(limits);
  max_faces_ = cap.faces;
  max_vertices_ = cap.vertices;
  // face_material is 8-bit: 1 capture + source frames + the placeholder.
  max_frames_ = static_cast<std::size_t>(std::clamp(limits.max_frames, 1, 253));
  materials_.resize(max_frames_ + 2);
  for (std::size_t m = 0; m < materials_.size(); ++m) {
    char name[48];
    std::snprintf(name, sizeof name, "texture_%zu.png", m);
    materials_[m].texture_file = name;
  }
  material_frame_.assign(materials_.size(), -1);
  frame_material_.assign(static_cast<std::size_t>(std::max(1, limits.max_frames)), -1);
  face_material_.assign(max_faces_, 0);
  FaceUv zero;
  zero.uv.fill(OpenMesh::Vec2f(0.f, 0.f));
  face_uv_.assign(max_faces_, zero);
  vpx_.assign(max_vertices_, OpenMesh::Vec2f(0, 0));
  placeholder_.allocate(kPlaceholderSize, kPlaceholderSize);
  std::fill_n(placeholder_.data(), placeholder_.capacity(), kNeutral);
}

Result<TextureStats> Texturer::run(const Mesh& mesh, const FrameSequence& frames, const Tracker& track,
                                   const TextureParams& params) {
  TextureStats stats;
  n_faces_ = n_materials_ = 0;
  if (mesh.n_faces() > max_faces_)
    return fail(Errc::LimitExceeded, "texture: mesh of " + std::to_string(mesh.n_faces()) +
                                         " faces exceeds core.limits.max_triangles");
  if (mesh.n_vertices() > max_vertices_)
    return fail(Errc::LimitExceeded, "texture: mesh of " + std::to_string(mesh.n_vertices()) +
                                         " vertices exceeds the mesh capacity (core.limits.max_samples)");
  if (!frames.depth_intrinsics.valid()) return fail(Errc::InvalidInput, "texture: invalid depth intrinsics");
  n_faces_ = mesh.n_faces();
  const CameraModel camera(frames);
  const std::span<const std::int16_t> face_frame = track.face_frame();
  const int c = frames.capture_index;
  const bool have_capture = c >= 0 && static_cast<std::size_t>(c) < frames.colors.size() &&
                            !frames.colors[static_cast<std::size_t>(c)].empty();
  const ColorView placeholder = placeholder_.view();
  std::fill(frame_material_.begin(), frame_material_.end(), -1);
  int placeholder_material = -1;
  auto use_placeholder = [&]() {
    if (placeholder_material < 0) {
      placeholder_material = static_cast<int>(n_materials_);
      materials_[n_materials_].texture = placeholder;
      material_frame_[n_materials_++] = -1;
    }
    return placeholder_material;
  };
  if (!have_capture) {
    stats.capture_color_missing = true;
    const int m = use_placeholder();
    const OpenMesh::Vec2f mid(0.5f, 0.5f);
    for (auto fh : mesh.faces()) {
      const auto fi = static_cast<std::size_t>(fh.idx());
      face_material_[fi] = static_cast<std::uint8_t>(m);
      face_uv_[fi].uv = {mid, mid, mid};
      if (mesh.data(fh).hole > 0) ++stats.unseen_faces;
      else ++stats.visible_faces;
    }
    stats.unseen_unresolved = stats.unseen_faces;
    stats.materials = static_cast<int>(n_materials_);
    return stats;
  }
  const ColorView& capture = frames.colors[static_cast<std::size_t>(c)];
  const int w = capture.width, h = capture.height;
  materials_[0].texture = capture;
  material_frame_[0] = c;
  n_materials_ = 1;
  frame_material_[static_cast<std::size_t>(c)] = 0;
  // Source frames in order of decreasing index (texture_1 = the latest).
  for (std::size_t fi = 0; fi < n_faces_ && fi < face_frame.size(); ++fi) {
    const int k = face_frame[fi];
    if (k >= 0 && static_cast<std::size_t>(k) < frames.colors.size() && k < static_cast<int>(frame_material_.size()))
      frame_material_[static_cast<std::size_t>(k)] = -2;  // used
  }
  for (int k = static_cast<int>(std::min(frame_material_.size(), frames.colors.size())) - 1; k >= 0; --k) {
    if (frame_material_[static_cast<std::size_t>(k)] != -2) continue;
    const ColorView& view = frames.colors[static_cast<std::size_t>(k)];
    if (view.empty() || view.width != w || view.height != h || n_materials_ > max_frames_) {
      frame_material_[static_cast<std::size_t>(k)] = -1;
      continue;
    }
    frame_material_[static_cast<std::size_t>(k)] = static_cast<int>(n_materials_);
    materials_[n_materials_].texture = view;
    material_frame_[n_materials_++] = k;
  }

  for (auto vh : mesh.vertices()) {
    float u = 0, v = 0;
    if (!camera.to_color(mesh.point(vh), u, v)) u = v = 0;
    vpx_[static_cast<std::size_t>(vh.idx())] = OpenMesh::Vec2f(u, v);
  }

  for (auto fh : mesh.faces()) {
    const auto fi = static_cast<std::size_t>(fh.idx());
    const int hole = mesh.data(fh).hole;
    const int k = fi < face_frame.size() ? face_frame[fi] : -1;
    OpenMesh::Vec2f p[3];
    float z_m[3]{};
    int i = 0;
    for (auto vh : mesh.fv_range(fh)) {
      if (i < 3) {
        p[i] = vpx_[static_cast<std::size_t>(vh.idx())];
        z_m[i] = static_cast<float>(mesh.point(vh)[2]);
      }
      ++i;
    }
    FaceUv& uv = face_uv_[fi];
    if (hole == 0 || k == -1) {
      face_material_[fi] = 0;
      for (int j = 0; j < 3; ++j) uv.uv[static_cast<std::size_t>(j)] = uv_of(p[j][0], p[j][1], w, h);
      ++stats.visible_faces;
      continue;
    }
    const int m = k >= 0 && static_cast<std::size_t>(k) < frame_material_.size() ? frame_material_[static_cast<std::size_t>(k)] : -1;
    if (m > 0) {
      const SwayMap& a = track.motion(hole, k);
      const DepthView depth = static_cast<std::size_t>(k) < frames.depths.size() ? frames.depths[static_cast<std::size_t>(k)]
                                                                              : DepthView{};
      face_material_[fi] = static_cast<std::uint8_t>(m);
      for (int j = 0; j < 3; ++j) {
        float x, y;
        // At the depth the source frame measures there, as the tracker's
        // region pixels (Tracker::observed_depth).
        a.apply(p[j][0], p[j][1], track.observed_depth(hole, k, depth, p[j][0], p[j][1], z_m[j]), x, y);
        uv.uv[static_cast<std::size_t>(j)] = uv_of(x, y, w, h);
      }
      ++stats.recovered_faces;
      continue;
    }
    // Unseen: the nearest visible body texel along 8 directions.
    ++stats.unseen_faces;
    const float cx = (p[0][0] + p[1][0] + p[2][0]) / 3.f, cy = (p[0][1] + p[1][1] + p[2][1]) / 3.f;
    const int x0 = static_cast<int>(std::lround(cx)), y0 = static_cast<int>(std::lround(cy));
    int best_x = -1, best_y = -1;
    for (int r = 1; r <= params.unseen_search_px && best_x < 0; ++r)
      for (const auto& d : kEightDirections) {
        const int x = x0 + d[0] * r, y = y0 + d[1] * r;
        if (track.body_texel(hole, x, y)) {
          best_x = x;
          best_y = y;
          break;
        }
      }
    if (best_x >= 0) {
      face_material_[fi] = 0;
      const OpenMesh::Vec2f t = uv_of(static_cast<float>(best_x), static_cast<float>(best_y), w, h);
      uv.uv = {t, t, t};
    } else {
      ++stats.unseen_unresolved;
      face_material_[fi] = static_cast<std::uint8_t>(use_placeholder());
      const OpenMesh::Vec2f mid(0.5f, 0.5f);
      uv.uv = {mid, mid, mid};
    }
  }
  stats.materials = static_cast<int>(n_materials_);
  return stats;
}

}  // namespace boothscan::core
