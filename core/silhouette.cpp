#include "core/silhouette.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>

namespace boothscan::core {
namespace {

constexpr double kMaxSigma = 4.0;
constexpr double kMaxStep = 16.0;
constexpr int kMaxRadius = 12;  // ceil(3 * kMaxSigma)

std::int64_t orient(PixelPoint a, PixelPoint b, PixelPoint c) {
  return static_cast<std::int64_t>(b.x - a.x) * (c.y - a.y) - static_cast<std::int64_t>(b.y - a.y) * (c.x - a.x);
}
int sign(std::int64_t v) { return (v > 0) - (v < 0); }

// p collinear with a-b: does it lie within the segment's bounding box?
bool within(PixelPoint a, PixelPoint b, PixelPoint p) {
  return std::min(a.x, b.x) <= p.x && p.x <= std::max(a.x, b.x) && std::min(a.y, b.y) <= p.y &&
         p.y <= std::max(a.y, b.y);
}

// Closed segments a-b and c-d share at least one point (exact).
bool segments_meet(PixelPoint a, PixelPoint b, PixelPoint c, PixelPoint d) {
  const int o1 = sign(orient(a, b, c)), o2 = sign(orient(a, b, d));
  const int o3 = sign(orient(c, d, a)), o4 = sign(orient(c, d, b));
  if (o1 * o2 < 0 && o3 * o4 < 0) return true;  // proper crossing
  if (o1 == 0 && within(a, b, c)) return true;
  if (o2 == 0 && within(a, b, d)) return true;
  if (o3 == 0 && within(c, d, a)) return true;
  if (o4 == 0 && within(c, d, b)) return true;
  return false;
}

std::int64_t area2(std::span<const PixelPoint> p) {
  std::int64_t s = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const PixelPoint a = p[i], b = p[(i + 1) % p.size()];
    s += static_cast<std::int64_t>(a.x) * b.y - static_cast<std::int64_t>(b.x) * a.y;
  }
  return s;
}

}  // namespace

SilhouetteExtractor::SilhouetteExtractor(const Limits& limits)
    : max_width_(limits.max_width), max_height_(limits.max_height), max_points_(limits.max_contour_points) {
  const auto raw = static_cast<std::size_t>(kMaxStep * max_points_);
  sx_.reserve(raw);
  sy_.reserve(raw);
  points_.reserve(static_cast<std::size_t>(max_points_));
  ranges_.reserve(static_cast<std::size_t>(max_points_ / 3 + 1));
  segs_.reserve(static_cast<std::size_t>(max_points_));
}

bool SilhouetteExtractor::append_contour(const std::vector<cv::Point>& chain, bool outer,
                                         const SilhouetteParams& p) {
  const int n = static_cast<int>(chain.size());
  if (n < 2) {
    ++dropped_;
    return true;
  }
  if (static_cast<std::size_t>(n) > sx_.capacity()) {
    overflow_ = true;
    return false;
  }
  // Gaussian smoothing along the closed chain (indices wrap).
  sx_.resize(static_cast<std::size_t>(n));
  sy_.resize(static_cast<std::size_t>(n));
  std::array<double, 2 * kMaxRadius + 1> weight{};
  const int r = p.smooth_sigma_px > 0 ? std::min(kMaxRadius, static_cast<int>(std::ceil(3 * p.smooth_sigma_px))) : 0;
  double wsum = 0;
  for (int j = -r; j <= r; ++j) {
    weight[static_cast<std::size_t>(j + r)] =
        r ? std::exp(-0.5 * j * j / (p.smooth_sigma_px * p.smooth_sigma_px)) : 1.0;
    wsum += weight[static_cast<std::size_t>(j + r)];
  }
  for (int k = 0; k < n; ++k) {
    double ax = 0, ay = 0;
    for (int j = -r; j <= r; ++j) {
      const cv::Point& q = chain[static_cast<std::size_t>(((k + j) % n + n) % n)];
      ax += weight[static_cast<std::size_t>(j + r)] * q.x;
      ay += weight[static_cast<std::size_t>(j + r)] * q.y;
    }
    sx_[static_cast<std::size_t>(k)] = static_cast<float>(ax / wsum);
    sy_[static_cast<std::size_t>(k)] = static_cast<float>(ay / wsum);
  }
  // Uniform arc-length resampling of the closed smoothed polyline.
  double length = 0;
  for (int k = 0; k < n; ++k) {
    const int k1 = (k + 1) % n;
    length += std::hypot(sx_[k1] - sx_[k], sy_[k1] - sy_[k]);
  }
  const int begin = static_cast<int>(points_.size());
  if (length > 1e-9) {
    const int m = std::max(3, static_cast<int>(std::lround(length / p.step_px)));
    const double spacing = length / m;
    double acc = 0;  // arc length at the start of segment k
    int k = 0;
    for (int i = 0; i < m; ++i) {
      const double target = i * spacing;
      double seg = 0;
      for (;;) {
        const int k1 = (k + 1) % n;
        seg = std::hypot(sx_[k1] - sx_[k], sy_[k1] - sy_[k]);
        if (target <= acc + seg || k == n - 1) break;
        acc += seg;
        ++k;
      }
      const int k1 = (k + 1) % n;
      const double t = seg > 0 ? std::clamp((target - acc) / seg, 0.0, 1.0) : 0.0;
      const PixelPoint q{static_cast<std::int32_t>(std::lround(sx_[k] + t * (sx_[k1] - sx_[k]))),
                         static_cast<std::int32_t>(std::lround(sy_[k] + t * (sy_[k1] - sy_[k])))};
      if (static_cast<int>(points_.size()) > begin && points_.back() == q) continue;
      if (static_cast<int>(points_.size()) >= max_points_) {
        overflow_ = true;
        return false;
      }
      points_.push_back(q);
    }
    while (static_cast<int>(points_.size()) - begin > 1 && points_.back() == points_[static_cast<std::size_t>(begin)])
      points_.pop_back();
  }
  const int count = static_cast<int>(points_.size()) - begin;
  const std::span<const PixelPoint> poly(points_.data() + begin, static_cast<std::size_t>(count));
  if (count < 3 || area2(poly) == 0) {
    points_.resize(static_cast<std::size_t>(begin));
    ++dropped_;
    return true;
  }
  ranges_.push_back({begin, count, outer});
  return true;
}

int SilhouetteExtractor::repair() {
  int removed = 0;
  auto pt = [&](const ContourRange& c, int i) { return points_[static_cast<std::size_t>(c.begin + (i % c.count))]; };
  auto drop_contour = [&](int ci) {
    const ContourRange c = ranges_[static_cast<std::size_t>(ci)];
    points_.erase(points_.begin() + c.begin, points_.begin() + c.begin + c.count);
    ranges_.erase(ranges_.begin() + ci);
    for (std::size_t k = static_cast<std::size_t>(ci); k < ranges_.size(); ++k) ranges_[k].begin -= c.count;
    ++dropped_;
  };
  auto remove_vertex = [&](int ci, int i) {
    ContourRange& c = ranges_[static_cast<std::size_t>(ci)];
    points_.erase(points_.begin() + c.begin + (i % c.count));
    --c.count;
    for (std::size_t k = static_cast<std::size_t>(ci) + 1; k < ranges_.size(); ++k) --ranges_[k].begin;
    ++removed;
    const ContourRange now = c;
    if (now.count < 3 ||
        area2(std::span<const PixelPoint>(points_.data() + now.begin, static_cast<std::size_t>(now.count))) == 0)
      drop_contour(ci);
  };

  for (;;) {
    segs_.clear();
    for (int ci = 0; ci < static_cast<int>(ranges_.size()); ++ci) {
      const ContourRange& c = ranges_[static_cast<std::size_t>(ci)];
      for (int i = 0; i < c.count; ++i) {
        const PixelPoint a = pt(c, i), b = pt(c, i + 1);
        segs_.push_back({std::min(a.x, b.x), std::max(a.x, b.x), ci, i});
      }
    }
    std::sort(segs_.begin(), segs_.end(), [](const Seg& l, const Seg& r) { return l.xmin < r.xmin; });

    // First conflict of the sweep: (contour, vertex to remove) or two contours.
    int fix_contour = -1, fix_vertex = -1, other_contour = -1;
    for (std::size_t s = 0; s < segs_.size() && fix_contour < 0; ++s) {
      const Seg& u = segs_[s];
      const ContourRange& cu = ranges_[static_cast<std::size_t>(u.contour)];
      const PixelPoint a = pt(cu, u.index), b = pt(cu, u.index + 1);
      for (std::size_t t = s + 1; t < segs_.size() && segs_[t].xmin <= u.xmax; ++t) {
        const Seg& v = segs_[t];
        const ContourRange& cv_ = ranges_[static_cast<std::size_t>(v.contour)];
        const PixelPoint c = pt(cv_, v.index), d = pt(cv_, v.index + 1);
        if (std::max(a.y, b.y) < std::min(c.y, d.y) || std::max(c.y, d.y) < std::min(a.y, b.y)) continue;
        if (u.contour == v.contour) {
          const int n = cu.count;
          const bool v_after = (u.index + 1) % n == v.index, u_after = (v.index + 1) % n == u.index;
          if (v_after || u_after) {
            // Consecutive: they may share only the common vertex; a fold
            // back (the next segment runs back along this one) is a conflict.
            const PixelPoint p0 = v_after ? a : c, shared = v_after ? b : d, p2 = v_after ? d : b;
            const bool fold = orient(p0, shared, p2) == 0 &&
                              static_cast<std::int64_t>(p0.x - shared.x) * (p2.x - shared.x) +
                                      static_cast<std::int64_t>(p0.y - shared.y) * (p2.y - shared.y) > 0;
            if (fold) {
              fix_contour = u.contour;
              fix_vertex = v_after ? u.index + 1 : v.index + 1;
              break;
            }
            continue;
          }
          if (segments_meet(a, b, c, d)) {
            fix_contour = u.contour;
            fix_vertex = u.index + 1;
            break;
          }
        } else if (segments_meet(a, b, c, d)) {
          fix_contour = u.contour;
          other_contour = v.contour;
          break;
        }
      }
    }
    if (fix_contour < 0) break;
    if (other_contour >= 0) {
      // Two contours touch: keep the outer one, else the longer one.
      const ContourRange& x = ranges_[static_cast<std::size_t>(fix_contour)];
      const ContourRange& y = ranges_[static_cast<std::size_t>(other_contour)];
      const bool drop_x = (x.outer != y.outer) ? !x.outer : x.count < y.count;
      drop_contour(drop_x ? fix_contour : other_contour);
    } else {
      remove_vertex(fix_contour, fix_vertex);
    }
  }
  return removed;
}

Result<SilhouetteStats> SilhouetteExtractor::run(GreyView mask, const SilhouetteParams& p) {
  if (mask.empty()) return fail(Errc::InvalidInput, "silhouette: empty mask");
  if (mask.width > max_width_ || mask.height > max_height_)
    return fail(Errc::LimitExceeded, "silhouette: mask " + std::to_string(mask.width) + "x" +
                                         std::to_string(mask.height) + " exceeds " +
                                         std::to_string(max_width_) + "x" + std::to_string(max_height_) +
                                         " (core.limits.max_width/max_height)");
  if (!(p.smooth_sigma_px >= 0 && p.smooth_sigma_px <= kMaxSigma) || !(p.step_px >= 1 && p.step_px <= kMaxStep))
    return fail(Errc::InvalidInput, "silhouette: need 0 <= smooth_sigma_px <= 4 and 1 <= step_px <= 16");
  points_.clear();
  ranges_.clear();
  dropped_ = 0;
  overflow_ = false;
  try {
    const cv::Mat m(mask.height, mask.width, CV_8UC1, const_cast<std::uint8_t*>(mask.data),
                    static_cast<std::size_t>(mask.stride_bytes));
    cv::findContours(m, chains_, hierarchy_, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE);
  } catch (const cv::Exception& e) {
    return fail(Errc::Internal, std::string("silhouette: OpenCV: ") + e.what());
  }
  for (std::size_t i = 0; i < chains_.size() && !overflow_; ++i) {
    const bool outer = hierarchy_[i][3] < 0;
    if (ranges_.size() == ranges_.capacity()) overflow_ = true;
    else append_contour(chains_[i], outer, p);
  }
  if (overflow_)
    return fail(Errc::LimitExceeded, "silhouette: more than " + std::to_string(max_points_) +
                                         " contour points (core.limits.max_contour_points)");
  SilhouetteStats stats;
  stats.removed_vertices = repair();
  for (const ContourRange& c : ranges_) {
    std::span<PixelPoint> poly(points_.data() + c.begin, static_cast<std::size_t>(c.count));
    const std::int64_t a = area2(poly);
    if ((a > 0) != c.outer) std::reverse(poly.begin(), poly.end());
    (c.outer ? stats.outer : stats.inner)++;
    stats.points += c.count;
  }
  stats.dropped_contours = dropped_;
  return stats;
}

SampleFilter::SampleFilter(const Limits& limits) : max_height_(limits.max_height) {
  band_start_.reserve(static_cast<std::size_t>(max_height_ / kBand + 3));
  band_items_.reserve(static_cast<std::size_t>(limits.max_contour_points) * 8);
}

Result<int> SampleFilter::run(const SilhouettePolygons& poly, std::span<PixelPoint> samples,
                              const SampleFilterParams& params) {
  if (!(params.min_distance_px > 0 && params.min_distance_px <= kBand))
    return fail(Errc::InvalidInput, "sample filter: need 0 < min_distance_px <= 8");
  const int margin = static_cast<int>(std::ceil(params.min_distance_px));
  const int bands = max_height_ / kBand + 2;
  auto band_of = [&](int y) { return std::clamp(y / kBand, 0, bands - 1); };
  auto for_each_segment = [&](auto&& fn) {
    for (const ContourRange& c : poly.contours)
      for (int i = 0; i < c.count; ++i) fn(c.begin + i, c.begin + (i + 1) % c.count);
  };
  // Counting sort of segments into row bands (CSR); a segment is listed in
  // every band its y-range, widened by the distance margin, reaches.
  band_start_.assign(static_cast<std::size_t>(bands + 1), 0);
  std::size_t total = 0;
  for_each_segment([&](int ia, int ib) {
    const PixelPoint a = poly.points[static_cast<std::size_t>(ia)], b = poly.points[static_cast<std::size_t>(ib)];
    const int b0 = band_of(std::min(a.y, b.y) - margin), b1 = band_of(std::max(a.y, b.y) + margin);
    for (int k = b0; k <= b1; ++k) ++band_start_[static_cast<std::size_t>(k) + 1];
    total += static_cast<std::size_t>(b1 - b0 + 1);
  });
  if (2 * total > band_items_.capacity())
    return fail(Errc::LimitExceeded, "sample filter: polygon segments span too many rows for the index "
                                     "sized from core.limits.max_contour_points");
  for (int k = 0; k < bands; ++k) band_start_[static_cast<std::size_t>(k) + 1] += band_start_[static_cast<std::size_t>(k)];
  band_items_.resize(2 * total);
  // band_start_[k] doubles as the fill cursor, then is shifted back.
  for_each_segment([&](int ia, int ib) {
    const PixelPoint a = poly.points[static_cast<std::size_t>(ia)], b = poly.points[static_cast<std::size_t>(ib)];
    const int b0 = band_of(std::min(a.y, b.y) - margin), b1 = band_of(std::max(a.y, b.y) + margin);
    for (int k = b0; k <= b1; ++k) {
      const auto at = static_cast<std::size_t>(band_start_[static_cast<std::size_t>(k)]++);
      band_items_[2 * at] = ia;
      band_items_[2 * at + 1] = ib;
    }
  });
  for (int k = bands; k > 0; --k) band_start_[static_cast<std::size_t>(k)] = band_start_[static_cast<std::size_t>(k) - 1];
  band_start_[0] = 0;

  const double min_d2 = params.min_distance_px * params.min_distance_px;
  std::size_t kept = 0;
  for (const PixelPoint s : samples) {
    const int k = band_of(s.y);
    bool inside = false, close = false;
    for (int it = band_start_[static_cast<std::size_t>(k)]; it < band_start_[static_cast<std::size_t>(k) + 1] && !close; ++it) {
      PixelPoint a = poly.points[static_cast<std::size_t>(band_items_[2 * static_cast<std::size_t>(it)])];
      PixelPoint b = poly.points[static_cast<std::size_t>(band_items_[2 * static_cast<std::size_t>(it) + 1])];
      // Distance to the segment.
      const double ux = b.x - a.x, uy = b.y - a.y, wx = s.x - a.x, wy = s.y - a.y;
      const double len2 = ux * ux + uy * uy;
      const double t = len2 > 0 ? std::clamp((ux * wx + uy * wy) / len2, 0.0, 1.0) : 0.0;
      const double dx = wx - t * ux, dy = wy - t * uy;
      if (dx * dx + dy * dy < min_d2) close = true;
      // Even-odd crossing of the ray from s toward +x (half-open in y).
      if ((a.y > s.y) != (b.y > s.y)) {
        if (a.y > b.y) std::swap(a, b);
        if (static_cast<std::int64_t>(b.x - a.x) * (s.y - a.y) - static_cast<std::int64_t>(s.x - a.x) * (b.y - a.y) > 0)
          inside = !inside;
      }
    }
    if (inside && !close) samples[kept++] = s;
  }
  return static_cast<int>(kept);
}

}  // namespace boothscan::core
