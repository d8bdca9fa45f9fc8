#include "core/segment.h"

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace boothscan::core {
namespace {

constexpr int kMaxFitPoints = 4096;

// xorshift32: deterministic, allocation-free, good enough to draw indices.
struct XorShift32 {
  std::uint32_t s;
  std::uint32_t next() {
    s ^= s << 13;
    s ^= s >> 17;
    s ^= s << 5;
    return s;
  }
  int below(int n) { return static_cast<int>(next() % static_cast<std::uint32_t>(n)); }
};

// Orients n toward the camera (d > 0) and returns false when the plane is
// tilted more than allowed from the camera's up axis (0,-1,0).
bool orient_and_check(Eigen::Vector3d& n, double& d, double min_up_cos) {
  if (d < 0) {
    n = -n;
    d = -d;
  }
  return -n.y() >= min_up_cos;
}

}  // namespace

Segmenter::Segmenter(const Limits& limits) : max_width_(limits.max_width), max_height_(limits.max_height) {
  candidates_.create(max_height_, max_width_, CV_8UC1);
  labels_.create(max_height_, max_width_, CV_32SC1);
  fit_.reserve(kMaxFitPoints);
  inlier_.reserve(kMaxFitPoints);
}

bool Segmenter::fit_floor(DepthView depth, const Intrinsics& k, const SegmentParams& p,
                          SegmentStats& stats) {
  const int w = depth.width, h = depth.height;
  const int y0 = std::clamp(static_cast<int>(std::floor(h * (1.0 - p.floor_search_fraction))), 0, h - 1);
  const long area = static_cast<long>(w) * (h - y0);
  const int max_points = std::min(p.floor_fit_points, kMaxFitPoints);
  int stride = std::max(1, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(area) / max_points))));
  while (static_cast<long>((w + stride - 1) / stride) * ((h - y0 + stride - 1) / stride) > max_points) ++stride;

  fit_.clear();
  for (int y = y0; y < h; y += stride) {
    const std::uint16_t* row = depth.row(y);
    for (int x = 0; x < w; x += stride) {
      const int z = row[x];
      if (z == 0 || z > p.far_mm) continue;
      const auto zf = static_cast<float>(z);
      fit_.push_back({static_cast<float>((x - k.cx) * z / k.fx), static_cast<float>((y - k.cy) * z / k.fy), zf});
    }
  }
  const int n = static_cast<int>(fit_.size());
  stats.floor_fit_points = n;
  if (n < 50) return false;

  const double min_up_cos = std::cos(p.floor_max_tilt_deg * std::numbers::pi / 180.0);
  XorShift32 rng{p.seed ? p.seed : 1u};
  auto vec = [&](int i) { return Eigen::Vector3d(fit_[i].x, fit_[i].y, fit_[i].z); };
  auto count_inliers = [&](const Eigen::Vector3d& nn, double dd) {
    int c = 0;
    for (const auto& q : fit_) c += std::abs(nn.x() * q.x + nn.y() * q.y + nn.z() * q.z + dd) < p.floor_tol_mm;
    return c;
  };

  int best = 0;
  Eigen::Vector3d best_n(0, -1, 0);
  double best_d = 0;
  for (int it = 0; it < p.floor_iterations; ++it) {
    const int a = rng.below(n), b = rng.below(n), c = rng.below(n);
    if (a == b || b == c || a == c) continue;
    const Eigen::Vector3d pa = vec(a);
    Eigen::Vector3d nn = (vec(b) - pa).cross(vec(c) - pa);
    const double len = nn.norm();
    if (!(len > 1e-6)) continue;
    nn /= len;
    double dd = -nn.dot(pa);
    if (!orient_and_check(nn, dd, min_up_cos)) continue;
    const int cnt = count_inliers(nn, dd);
    if (cnt > best) {
      best = cnt;
      best_n = nn;
      best_d = dd;
    }
  }
  if (best < 3) return false;

  // Least-squares refit (smallest-eigenvalue direction of the inliers'
  // scatter), twice: the refit can admit inliers the 3-point plane missed.
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    int cnt = 0;
    for (const auto& q : fit_)
      if (std::abs(best_n.x() * q.x + best_n.y() * q.y + best_n.z() * q.z + best_d) < p.floor_tol_mm) {
        mean += Eigen::Vector3d(q.x, q.y, q.z);
        ++cnt;
      }
    if (cnt < 3) break;
    mean /= cnt;
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (const auto& q : fit_)
      if (std::abs(best_n.x() * q.x + best_n.y() * q.y + best_n.z() * q.z + best_d) < p.floor_tol_mm) {
        const Eigen::Vector3d e = Eigen::Vector3d(q.x, q.y, q.z) - mean;
        scatter += e * e.transpose();
      }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
    Eigen::Vector3d nn = solver.eigenvectors().col(0).normalized();
    double dd = -nn.dot(mean);
    if (!orient_and_check(nn, dd, min_up_cos)) break;
    best_n = nn;
    best_d = dd;
    best = count_inliers(nn, dd);
  }
  stats.floor_inliers = best;
  if (best < p.floor_min_inlier_fraction * n) return false;
  stats.floor = Plane{best_n.x(), best_n.y(), best_n.z(), best_d};
  return true;
}

Result<SegmentStats> Segmenter::run(DepthView depth, DepthView background, const Intrinsics& k,
                                    GreyMutView mask, const SegmentParams& p) {
  if (depth.empty()) return fail(Errc::InvalidInput, "segment: empty depth image");
  if (depth.width > max_width_ || depth.height > max_height_)
    return fail(Errc::LimitExceeded, "segment: depth " + std::to_string(depth.width) + "x" +
                                         std::to_string(depth.height) + " exceeds " +
                                         std::to_string(max_width_) + "x" + std::to_string(max_height_) +
                                         " (core.limits.max_width/max_height)");
  if (mask.width != depth.width || mask.height != depth.height || mask.data == nullptr)
    return fail(Errc::InvalidInput, "segment: mask size differs from depth");
  const bool use_bg = !background.empty();
  if (use_bg && (background.width != depth.width || background.height != depth.height))
    return fail(Errc::InvalidInput, "segment: background size differs from depth");
  if (p.far_mm <= 0 || p.min_component_px < 1 || p.floor_search_fraction <= 0 ||
      p.floor_search_fraction > 1 || p.floor_tol_mm <= 0 || p.floor_fit_points < 3 ||
      p.floor_iterations < 1)
    return fail(Errc::InvalidInput, "segment: parameter out of range (core.segment)");
  const bool use_floor = !use_bg && p.remove_floor;
  if (use_floor && !k.valid())
    return fail(Errc::InvalidInput, "segment: floor removal needs valid depth intrinsics");

  try {
    const int w = depth.width, h = depth.height;
    cv::Mat cand = candidates_(cv::Rect(0, 0, w, h));
    cv::Mat labels = labels_(cv::Rect(0, 0, w, h));
    SegmentStats stats;
    stats.used_background = use_bg;
    if (use_floor) stats.floor_removed = fit_floor(depth, k, p, stats);
    const Plane& f = stats.floor;

    for (int y = 0; y < h; ++y) {
      const std::uint16_t* d = depth.row(y);
      const std::uint16_t* bg = use_bg ? background.row(y) : nullptr;
      auto* c = cand.ptr<std::uint8_t>(y);
      // Height above the floor of pixel (x, y) at depth z: z * (a + b x) + d.
      const double a = f.ny * (y - k.cy) / (use_floor ? k.fy : 1.0) + f.nz -
                       (use_floor ? f.nx * k.cx / k.fx : 0.0);
      const double b = use_floor ? f.nx / k.fx : 0.0;
      for (int x = 0; x < w; ++x) {
        const int z = d[x];
        bool keep = z != 0 && z <= p.far_mm;
        if (keep && use_bg && bg[x] != 0) {
          const double zb_m = bg[x] * 1e-3;
          const double tol = std::max(p.bg_tol_min_mm, p.bg_tol_mm_per_m2 * zb_m * zb_m);
          keep = z < bg[x] - tol;
        }
        if (keep && stats.floor_removed && z * (a + b * x) + f.d_mm < p.floor_tol_mm) {
          keep = false;
          ++stats.floor_removed_px;
        }
        c[x] = keep ? 255 : 0;
      }
    }

    const int n_labels = cv::connectedComponentsWithStats(cand, labels, cc_stats_, centroids_, 8, CV_32S);
    int best_label = 0, best_area = 0;
    for (int l = 1; l < n_labels; ++l) {
      const int area = cc_stats_.at<int>(l, cv::CC_STAT_AREA);
      if (area < p.min_component_px) continue;
      ++stats.components;
      // Keep the kMaxReported largest areas, sorted descending.
      for (int i = 0; i < SegmentStats::kMaxReported; ++i)
        if (area > stats.component_areas_px[i]) {
          std::copy_backward(stats.component_areas_px.begin() + i, stats.component_areas_px.end() - 1,
                             stats.component_areas_px.end());
          stats.component_areas_px[i] = area;
          break;
        }
      if (area > best_area) {
        best_area = area;
        best_label = l;
      }
    }
    stats.kept_area_px = best_area;
    for (int y = 0; y < h; ++y) {
      const auto* lab = labels.ptr<std::int32_t>(y);
      std::uint8_t* m = mask.row(y);
      for (int x = 0; x < w; ++x) m[x] = (best_label != 0 && lab[x] == best_label) ? 255 : 0;
    }
    return stats;
  } catch (const cv::Exception& e) {
    return fail(Errc::Internal, std::string("segment: OpenCV: ") + e.what());
  }
}

}  // namespace boothscan::core
