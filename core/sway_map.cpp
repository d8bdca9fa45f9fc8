#include "core/sway_map.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace boothscan::core {
namespace {

// The means of the kept src and dst points; returns how many were kept.
int centroids(const cv::Point2f* src, const cv::Point2f* dst, const std::uint8_t* keep, int n, double& sx, double& sy,
              double& dx, double& dy) {
  sx = sy = dx = dy = 0;
  int m = 0;
  for (int i = 0; i < n; ++i)
    if (keep[i]) {
      sx += src[i].x, sy += src[i].y, dx += dst[i].x, dy += dst[i].y;
      ++m;
    }
  if (m > 0) sx /= m, sy /= m, dx /= m, dy /= m;
  return m;
}

}  // namespace

// Least-squares similarity dst ~ [a -b; b a] src + t over the pairs with
// keep[i] (closed form: centre both sets, then a and b are two ratios of sums).
bool fit_similarity(const cv::Point2f* src, const cv::Point2f* dst, const std::uint8_t* keep, int n, SwayMap& out) {
  double sx, sy, dx, dy;
  if (centroids(src, dst, keep, n, sx, sy, dx, dy) < 3) return false;
  double num_a = 0, num_b = 0, den = 0;
  for (int i = 0; i < n; ++i)
    if (keep[i]) {
      const double x = src[i].x - sx, y = src[i].y - sy, u = dst[i].x - dx, v = dst[i].y - dy;
      num_a += x * u + y * v;
      num_b += x * v - y * u;
      den += x * x + y * y;
    }
  if (!(den > 1e-6)) return false;
  const double a = num_a / den, b = num_b / den;
  out.m[0] = static_cast<float>(a);
  out.m[1] = static_cast<float>(-b);
  out.m[3] = static_cast<float>(b);
  out.m[4] = static_cast<float>(a);
  out.m[2] = static_cast<float>(dx - (a * sx - b * sy));
  out.m[5] = static_cast<float>(dy - (b * sx + a * sy));
  return true;
}

// Least-squares affine dst ~ M src + t over the pairs with keep[i] (normal
// equations of the centred points, 2x2, solved in closed form).
bool fit_affine(const cv::Point2f* src, const cv::Point2f* dst, const std::uint8_t* keep, int n, SwayMap& out) {
  double sx, sy, dx, dy;
  if (centroids(src, dst, keep, n, sx, sy, dx, dy) < 4) return false;
  double xx = 0, xy = 0, yy = 0, xu = 0, yu = 0, xv = 0, yv = 0;
  for (int i = 0; i < n; ++i)
    if (keep[i]) {
      const double x = src[i].x - sx, y = src[i].y - sy, u = dst[i].x - dx, v = dst[i].y - dy;
      xx += x * x, xy += x * y, yy += y * y, xu += x * u, yu += y * u, xv += x * v, yv += y * v;
    }
  const double det = xx * yy - xy * xy;
  if (!(det > 1e-3 * (xx + yy) * (xx + yy) * 1e-3) || !(det > 1e-9)) return false;
  const double a = (xu * yy - yu * xy) / det, b = (yu * xx - xu * xy) / det;
  const double c = (xv * yy - yv * xy) / det, d = (yv * xx - xv * xy) / det;
  out.m[0] = static_cast<float>(a);
  out.m[1] = static_cast<float>(b);
  out.m[3] = static_cast<float>(c);
  out.m[4] = static_cast<float>(d);
  out.m[2] = static_cast<float>(dx - (a * sx + b * sy));
  out.m[5] = static_cast<float>(dy - (c * sx + d * sy));
  return true;
}

bool fit_parallax(const cv::Point2f* src, const cv::Point2f* dst, const float* z, const std::uint8_t* keep, int n,
                  const ParallaxFitParams& params, std::span<float> scratch, SwayMap& out) {
  if (scratch.size() < static_cast<std::size_t>(std::max(n, 0))) return false;
  auto used = [&](int i) { return keep[i] && z[i] > 0 && std::isfinite(z[i]); };
  std::size_t m = 0;
  for (int i = 0; i < n; ++i)
    if (used(i)) scratch[m++] = z[i];
  if (static_cast<int>(m) < params.min_pairs) return false;
  std::sort(scratch.begin(), scratch.begin() + static_cast<std::ptrdiff_t>(m));
  const float z_lo = scratch[m / 10], z_hi = scratch[m - 1 - m / 10], z0 = scratch[m / 2];
  if (!(z_hi - z_lo >= params.min_depth_span_m)) return false;
  // Centred pixel coordinates keep the normal equations well conditioned.
  double cx = 0, cy = 0;
  for (int i = 0; i < n; ++i)
    if (used(i)) cx += src[i].x, cy += src[i].y;
  cx /= static_cast<double>(m);
  cy /= static_cast<double>(m);
  auto row_of = [&](int i) {
    return Eigen::Vector4d(src[i].x - cx, src[i].y - cy, 1.0, std::clamp(z[i], z_lo, z_hi) - z0);
  };
  Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
  Eigen::Vector4d rhs_u = Eigen::Vector4d::Zero(), rhs_v = Eigen::Vector4d::Zero();
  for (int i = 0; i < n; ++i) {
    if (!used(i)) continue;
    const Eigen::Vector4d row = row_of(i);
    normal.noalias() += row * row.transpose();
    rhs_u += row * dst[i].x;
    rhs_v += row * dst[i].y;
  }
  const Eigen::LDLT<Eigen::Matrix4d> ldlt(normal);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return false;
  const Eigen::Vector4d pu = ldlt.solve(rhs_u), pv = ldlt.solve(rhs_v);
  if (!pu.allFinite() || !pv.allFinite()) return false;
  if (std::hypot(pu[3], pv[3]) * (z_hi - z_lo) > params.max_parallax_px) return false;
  // The depth term must explain part of what the map it would replace
  // leaves: two more parameters always lower the residual a little, and
  // fitting noise would move the texels of a body that did not turn.
  double rss_before = 0, rss_depth = 0;
  for (int i = 0; i < n; ++i) {
    if (!used(i)) continue;
    const Eigen::Vector4d row = row_of(i);
    float bu, bv;
    out.apply(src[i].x, src[i].y, bu, bv);
    const double eu = bu - dst[i].x, ev = bv - dst[i].y;
    const double du = row.dot(pu) - dst[i].x, dv = row.dot(pv) - dst[i].y;
    rss_before += eu * eu + ev * ev;
    rss_depth += du * du + dv * dv;
  }
  if (!(rss_depth <= (1 - params.min_residual_drop) * rss_before)) return false;
  SwayMap fit;
  for (int j = 0; j < 2; ++j) {
    fit.m[j] = static_cast<float>(pu[j]);
    fit.m[3 + j] = static_cast<float>(pv[j]);
  }
  fit.m[2] = static_cast<float>(pu[2] - pu[0] * cx - pu[1] * cy);
  fit.m[5] = static_cast<float>(pv[2] - pv[0] * cx - pv[1] * cy);
  fit.dz[0] = static_cast<float>(pu[3]);
  fit.dz[1] = static_cast<float>(pv[3]);
  fit.z0 = z0;
  fit.z_lo = z_lo - (z_hi - z_lo);
  fit.z_hi = z_hi + (z_hi - z_lo);
  out = fit;
  return true;
}

}  // namespace boothscan::core
