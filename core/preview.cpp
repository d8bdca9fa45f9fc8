#include "core/preview.h"

#include <limits>

namespace boothscan::core {

PreviewRenderer::PreviewRenderer(const PreviewParams& params) : params_(params) {
  params_.width = std::max(1, params_.width);
  params_.height = std::max(1, params_.height);
  image_.allocate(params_.width, params_.height);
  zbuf_.assign(static_cast<std::size_t>(params_.width) * static_cast<std::size_t>(params_.height), 0.f);
}

Result<PreviewStats> PreviewRenderer::render(const Mesh& mesh, const MeshTexturing& tex) {
  if (tex.face_material.size() < mesh.n_faces() || tex.face_uv.size() < mesh.n_faces())
    return fail(Errc::InvalidInput, "preview: texturing has fewer entries than the mesh has faces");
  PreviewStats stats;
  const int w = params_.width, h = params_.height;
  std::fill_n(image_.data(), image_.capacity(), params_.background);
  std::fill(zbuf_.begin(), zbuf_.end(), std::numeric_limits<float>::max());

  // Pivot and extent of the live vertices.
  OpenMesh::Vec3d lo(1e30, 1e30, 1e30), hi(-1e30, -1e30, -1e30);
  int live = 0;
  for (auto vh : mesh.vertices()) {
    const auto& p = mesh.point(vh);
    lo.minimize(p);
    hi.maximize(p);
    ++live;
  }
  if (live == 0) return stats;
  const OpenMesh::Vec3d centre = (lo + hi) * 0.5;
  const double yaw = params_.yaw_deg * 3.14159265358979 / 180, pitch = params_.pitch_deg * 3.14159265358979 / 180;
  const double cy = std::cos(yaw), sy = std::sin(yaw), cp = std::cos(pitch), sp = std::sin(pitch);
  // Camera frame (x right, y down, z away). Turn about the vertical (y) axis,
  // then tilt about x so the camera looks slightly down on the model.
  auto view = [&](const OpenMesh::Vec3d& p) {
    const OpenMesh::Vec3d q = p - centre;
    const double x1 = cy * q[0] + sy * q[2], z1 = -sy * q[0] + cy * q[2];
    const double y2 = cp * q[1] - sp * z1, z2 = sp * q[1] + cp * z1;
    return OpenMesh::Vec3d(x1, y2, z2);
  };
  const double radius = std::max(1e-3, (hi - lo).norm() * 0.5);
  const double dist = radius * 3.0;  // a moderate perspective
  // Focal length so the bounding sphere fits inside the margins.
  const double half = 0.5 * (1.0 - 2 * params_.margin_fraction) * std::min(w, h);
  const double f = half * std::sqrt(dist * dist - radius * radius) / radius;
  const double light[3] = {-0.3, -0.4, -0.866};  // toward the upper left, from the viewer

  for (auto fh : mesh.faces()) {
    const auto fi = static_cast<std::size_t>(fh.idx());
    OpenMesh::Vec3d v[3];
    int i = 0;
    for (auto vh : mesh.fv_range(fh)) {
      if (i < 3) v[i] = view(mesh.point(vh));
      ++i;
    }
    if (i != 3) continue;
    float sx[3], syy[3], iw[3];
    bool ok = true;
    for (int j = 0; j < 3; ++j) {
      const double z = v[j][2] + dist;
      if (!(z > 1e-3)) ok = false;
      iw[j] = static_cast<float>(1.0 / z);
      sx[j] = static_cast<float>(f * v[j][0] / z + 0.5 * w);
      syy[j] = static_cast<float>(f * v[j][1] / z + 0.5 * h);
    }
    if (!ok) continue;
    // Two-sided: the model is an open front shell, its back may show at 35 deg.
    OpenMesh::Vec3d n = (v[1] - v[0]) % (v[2] - v[0]);
    const double nl = n.norm();
    if (nl <= 0) continue;
    n /= nl;
    if (n[2] > 0) n = -n;
    const double lambert = std::max(0.0, n[0] * light[0] + n[1] * light[1] + n[2] * light[2]);
    const float shade = static_cast<float>(params_.ambient + (1 - params_.ambient) * lambert);
    const std::size_t m = tex.face_material[fi];
    const ColorView img = m < tex.materials.size() ? tex.materials[m].texture : ColorView{};
    const auto& uv = tex.face_uv[fi].uv;
    float uw[3], vw[3];
    for (int j = 0; j < 3; ++j) {
      uw[j] = uv[static_cast<std::size_t>(j)][0] * iw[j];
      vw[j] = uv[static_cast<std::size_t>(j)][1] * iw[j];
    }
    ++stats.faces_drawn;
    raster_triangle(sx[0], syy[0], sx[1], syy[1], sx[2], syy[2], w, h, [&](int x, int y, float b0, float b1, float b2) {
      const float inv_z = b0 * iw[0] + b1 * iw[1] + b2 * iw[2];
      float& zb = zbuf_[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)];
      const float depth = 1.f / inv_z;
      if (depth >= zb) return;
      zb = depth;
      Bgr8 c{150, 150, 150};
      if (!img.empty()) {
        // Perspective-correct: interpolate uv/z and 1/z, then divide.
        const float u = (b0 * uw[0] + b1 * uw[1] + b2 * uw[2]) / inv_z;
        const float vv = (b0 * vw[0] + b1 * vw[1] + b2 * vw[2]) / inv_z;
        const int tx = std::clamp(static_cast<int>(u * static_cast<float>(img.width)), 0, img.width - 1);
        const int ty = std::clamp(static_cast<int>((1.f - vv) * static_cast<float>(img.height)), 0, img.height - 1);
        c = img.at(tx, ty);
      }
      auto sh = [&](std::uint8_t ch) {
        return static_cast<std::uint8_t>(std::min(255.f, static_cast<float>(ch) * shade + 0.5f));
      };
      image_.at(x, y) = Bgr8{sh(c.b), sh(c.g), sh(c.r)};
      ++stats.pixels_drawn;
    });
  }
  return stats;
}

}  // namespace boothscan::core
