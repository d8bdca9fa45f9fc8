#include "core/track.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <string>

#include "core/preview.h"

namespace boothscan::core {

const char* track_warning_text(TrackWarning bit) noexcept {
  switch (bit) {
    case kTrackSingleFrame: return "only the capture frame: hidden surface not recovered";
    case kTrackMissingFrames: return "missing colour frames were skipped";
    case kTrackFrameSize: return "colour frames of another size than the capture frame were skipped";
    case kTrackNoFrameDepth: return "no depth for earlier frames: source frames chosen by displacement";
    case kTrackFeaturesLost: return "tracking lost every feature of an occluding part";
    case kTrackNoFeatures: return "no trackable feature on an occluding part";
    case kTrackNoSource: return "no frame found that shows a hidden region";
    case kTrackUnseenFaces: return "hidden faces seen by no frame: coloured from their surroundings";
    case kTrackNoCaptureColor: return "the capture frame's colour is missing";
    case kTrackFewerFrames: return "fewer colour frames than depth frames";
  }
  return "unknown warning";
}

CameraModel::CameraModel(const FrameSequence& frames)
    : depth_(frames.depth_intrinsics),
      color_(frames.registration.registered ? frames.depth_intrinsics : frames.color_intrinsics),
      registered_(frames.registration.registered) {
  std::copy(frames.registration.rotation.begin(), frames.registration.rotation.end(), r_);
  std::copy(frames.registration.translation_m.begin(), frames.registration.translation_m.end(), t_);
}

bool CameraModel::to_depth(const OpenMesh::Vec3d& x, float& u, float& v) const noexcept {
  if (!(x[2] > 1e-6)) return false;
  u = static_cast<float>(depth_.fx * x[0] / x[2] + depth_.cx);
  v = static_cast<float>(depth_.fy * x[1] / x[2] + depth_.cy);
  return true;
}

bool CameraModel::to_color(const OpenMesh::Vec3d& x, float& u, float& v) const noexcept {
  if (registered_) return to_depth(x, u, v);
  const double xc = r_[0] * x[0] + r_[1] * x[1] + r_[2] * x[2] + t_[0];
  const double yc = r_[3] * x[0] + r_[4] * x[1] + r_[5] * x[2] + t_[1];
  const double zc = r_[6] * x[0] + r_[7] * x[1] + r_[8] * x[2] + t_[2];
  if (!(zc > 1e-6)) return false;
  u = static_cast<float>(color_.fx * xc / zc + color_.cx);
  v = static_cast<float>(color_.fy * yc / zc + color_.cy);
  return true;
}

void CameraModel::color_to_depth(float u, float v, double z_m, float& du, float& dv) const noexcept {
  if (registered_) {
    du = u;
    dv = v;
    return;
  }
  // Back-project at z_m in the colour camera, then X_depth = R^T (X_color - t).
  const double xc = (u - color_.cx) * z_m / color_.fx - t_[0];
  const double yc = (v - color_.cy) * z_m / color_.fy - t_[1];
  const double zc = z_m - t_[2];
  const OpenMesh::Vec3d x(r_[0] * xc + r_[3] * yc + r_[6] * zc, r_[1] * xc + r_[4] * yc + r_[7] * zc,
                          r_[2] * xc + r_[5] * yc + r_[8] * zc);
  if (!to_depth(x, du, dv)) du = dv = -1;
}

namespace {

constexpr std::int16_t kVisible = -1, kUnseen = -2;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();  // feat_track_: not tracked there
static_assert(kMaxHoleFeatures <= kMaxSplitFeatures, "split_parts takes every feature of a hole");

cv::Mat header(const cv::Mat& buf, int w, int h) { return buf(cv::Rect(0, 0, w, h)); }

bool usable(const ColorView& c, int w, int h) { return !c.empty() && c.width == w && c.height == h; }

GreyMutView grey_view(const cv::Mat& m) {
  return {const_cast<std::uint8_t*>(m.ptr<std::uint8_t>(0)), m.cols, m.rows, static_cast<std::ptrdiff_t>(m.step)};
}

// The pyramids hold up to 6 levels; LK windows are odd (lk_flow's windows are centred on a pixel).
constexpr int kLkMaxLevels = 6;
// A tracked point's pyramid area: the bounding box of where the points were
// last seen, grown by this; the pyramid also covers the LK window around
// every point of it, so a point may move this plus half a window (26 px at
// the default 21) from one frame to the next, 780 px/s at 30 fps, before it
// is lost (lost, not misread). Measured: the texture figures of the 36
// recordings of tools/texture_seeds.sh are the same as with 32, and the
// tracker takes 5-8 % less time (a smaller area to convert to grey levels
// and downsample in every frame).
constexpr int kLkSearchMarginPx = 16;
// The capture frame's LK windows of the border features, kept for tracking
// them into every earlier frame: 2 MiB, the default 80 features of three
// holes at the default window and levels; features beyond are prepared
// again per frame (same results, more time).
constexpr std::size_t kBorderTemplateValues = std::size_t{1} << 20;

constexpr float kNoGuess = std::numeric_limits<float>::quiet_NaN();  // LkGuess: search from the point

LkLimits lk_limits(const Limits& l) {
  // Up to three pyramid areas per hole (build_pyramid()).
  return LkLimits{std::max(1, l.max_width), std::max(1, l.max_height), kLkMaxLevels, 3 * std::max(1, l.max_holes)};
}
int lk_window(int window_px) { return std::clamp(window_px | 1, 3, kLkMaxWindowPx); }
int lk_levels(const TrackParams& p) { return std::clamp(p.pyramid_levels, 0, kLkMaxLevels); }
LkParams lk_params(const TrackParams& p) {
  LkParams lp;
  lp.window_px = lk_window(p.window_px);
  lp.max_level = lk_levels(p);
  lp.max_iterations = 20;
  lp.epsilon_px = 0.03;
  return lp;
}

// The border features' LK: the sway window.
LkParams sway_lk_params(const TrackParams& p) {
  LkParams lp = lk_params(p);
  lp.window_px = lk_window(p.sway_window_px);
  return lp;
}

void grow_box(cv::Rect& box, const cv::Rect& q) {
  if (q.area() > 0) box = box.area() == 0 ? q : (box | q);
}
void grow_box(cv::Rect& box, const cv::Point2f& p) {
  grow_box(box, cv::Rect(static_cast<int>(std::floor(p.x)), static_cast<int>(std::floor(p.y)), 2, 2));
}

float median_of(std::vector<float>& v, std::size_t n) {
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(n / 2);
  std::nth_element(v.begin(), mid, v.begin() + static_cast<std::ptrdiff_t>(n));
  return *mid;
}

// The median (metres) of n > 0 measured depths in millimetres (reordered).
float median_depth_m(std::uint16_t* d_mm, int n) {
  std::nth_element(d_mm, d_mm + n / 2, d_mm + n);
  return static_cast<float>(d_mm[n / 2]) / 1000.f;
}

// The median (mm) of the measured depths in the 3x3 around pixel p; NaN
// where none is measured.
float median_depth_around_mm(DepthView depth, cv::Point2f p) {
  const int px = static_cast<int>(std::lround(p.x)), py = static_cast<int>(std::lround(p.y));
  std::uint16_t around[9];
  int m = 0;
  for (int y = std::max(0, py - 1); y <= std::min(depth.height - 1, py + 1); ++y)
    for (int x = std::max(0, px - 1); x <= std::min(depth.width - 1, px + 1); ++x)
      if (const std::uint16_t d = depth.at(x, y); d != 0) around[m++] = d;
  return m > 0 ? 1000.f * median_depth_m(around, m) : kNoGuess;
}

void ensure_kernel(cv::Mat& kernel, int& size_now, int radius) {
  if (size_now == radius) return;
  kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
  size_now = radius;
}

}  // namespace

Tracker::Tracker(const Limits& limits)
    : limits_(limits),
      corner_selector_(lk_limits(limits)),
      dilation_(std::max(1, limits.max_width), std::max(1, limits.max_height)),
      border_templates_(static_cast<std::size_t>(std::max(1, limits.max_holes)) * kMaxBorderFeatures, kBorderTemplateValues) {
  const MeshCapacity cap = mesh_capacity(limits);
  max_faces_ = cap.faces;
  max_vertices_ = cap.vertices;
  max_holes_ = static_cast<std::size_t>(std::max(1, limits.max_holes));
  max_frames_ = static_cast<std::size_t>(std::max(1, limits.max_frames));
  const int w = std::max(1, limits.max_width), h = std::max(1, limits.max_height);
  for (cv::Mat& g : grey_buf_) g.create(h, w, CV_8U);
  hole_map_buf_.create(h, w, CV_8U);
  mask_buf_.create(h, w, CV_8U);
  ring_buf_.create(h, w, CV_8U);
  tmp_buf_.create(h, w, CV_8U);
  inner_buf_.create(h, w, CV_8U);
  zvis_buf_.create(h, w, CV_32F);
  part_buf_.create(h, w, CV_8U);
  region_buf_.create(h, w, CV_8U);
  src_map_buf_.create(h, w, CV_16S);
  seen_first_buf_.create(h, w, CV_16S);
  zhid_buf_.create(h, w, CV_32F);
  stamp_buf_.create(h, w, CV_32S);
  region_roi_.assign(max_holes_, cv::Rect());
  queue_.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0);
  pyramid_.reserve(3);
  for (int i = 0; i < 3; ++i) pyramid_.emplace_back(lk_limits(limits));
  lk_rois_.assign(3 * max_holes_, cv::Rect());
  lk_tops_.assign(3 * max_holes_, 0);
  grey_rois_.assign(3 * max_holes_, cv::Rect());
  border_box_.assign(max_holes_, cv::Rect());
  face_frame_.assign(max_faces_, kVisible);
  face_first_.assign(max_faces_, kVisible);
  vpx_.assign(max_vertices_, OpenMesh::Vec2f(0, 0));
  vok_.assign(max_vertices_, 0);
  vhole_.assign(max_vertices_, 0);
  hole_vertex_start_.assign(max_holes_ + 2, 0);
  hole_vertices_.assign(max_vertices_, 0);
  hole_face_start_.assign(max_holes_ + 1, 0);
  hole_face_cursor_.assign(max_holes_, 0);
  hole_faces_.assign(max_faces_, 0);
  holes_.assign(max_holes_, HoleTrack{});
  hole_roi_.assign(max_holes_, cv::Rect());
  hole_zmin_.assign(max_holes_, 0);
  hole_zmax_.assign(max_holes_, 0);
  hole_zmed_.assign(max_holes_, 0);
  feat_start_.assign(max_holes_ + 1, 0);
  border_start_.assign(max_holes_ + 1, 0);
  hole_done_.assign(max_holes_, 0);
  guess_frame_.assign(max_holes_, -1);
  hole_f_.assign(max_holes_ * max_frames_, cv::Point2f());
  votes_.assign(max_holes_ * 256, 0);
  processed_.assign(max_frames_, 0);
  motion_.assign(max_holes_ * max_frames_, SwayMap{});
  motion_valid_.assign(max_holes_ * max_frames_, 0);
  const std::size_t nf = max_holes_ * kMaxHoleFeatures, nb = max_holes_ * kMaxBorderFeatures;
  feat_capture_.assign(nf, {});
  feat_prev_.assign(nf, {});
  feat_next_.assign(nf, {});
  feat_in_.assign(nf, {});
  feat_guess_.assign(nf, {});
  feat_ref_mm_.assign(nf, 0);
  feat_alive_.assign(nf, 0);
  lk_status_.assign(std::max(nf, nb), 0);
  lk_err_.assign(std::max(nf, nb), 0);
  feat_before_.assign(nf, {});
  feat_track_.assign(nf * max_frames_, {});
  feat_part_.assign(nf, 0);
  part_overlap_at_.assign(max_holes_ * kMaxHoleParts * max_frames_, -1);
  face_part_.assign(max_faces_, 0);
  border_capture_.assign(nb, {});
  border_frame_.assign(nb, {});
  border_guess_.assign(nb, {});
  fit_src_.assign(nb, {});
  fit_dst_.assign(nb, {});
  border_z_.assign(nb, 0);
  fit_z_.assign(nb, 0);
  corners_.assign(static_cast<std::size_t>(std::max(kMaxHoleFeatures, kMaxBorderFeatures)), {});
  part_pts_.assign(max_holes_ * kPartSamples, {});
  part_n_.assign(max_holes_, 0);
  left_at_.assign(max_holes_ * max_frames_, -1);
  overlap_at_.assign(max_holes_ * max_frames_, -1);
  stable_.assign(max_holes_, 0);
  first_left_.assign(max_holes_, -1);
  prev_left_.assign(max_holes_, 0);
  oldest_.assign(max_holes_, -1);
  scratch_x_.assign(std::max({max_vertices_, nf, nb}), 0);
  scratch_y_.assign(std::max({max_vertices_, nf, nb}), 0);
}

const SwayMap& Tracker::motion(int hole, int frame) const noexcept {
  static const SwayMap identity{};
  if (hole < 1 || static_cast<std::size_t>(hole) > n_holes_ || frame < 0 ||
      static_cast<std::size_t>(frame) >= max_frames_)
    return identity;
  const std::size_t i = static_cast<std::size_t>(hole - 1) * max_frames_ + static_cast<std::size_t>(frame);
  return motion_valid_[i] ? motion_[i] : identity;
}

Result<TrackStats> Tracker::run(const Mesh& mesh, const FrameSequence& frames, const TrackParams& params) {
  try {
    return run_impl(mesh, frames, params);
  } catch (const cv::Exception& e) {
    return fail(Errc::Internal, std::string("track: OpenCV: ") + e.what());
  } catch (const std::exception& e) {
    return fail(Errc::Internal, std::string("track: ") + e.what());
  }
}

Result<void> Tracker::build_footprints(const Mesh& mesh, const FrameSequence& frames, const TrackParams& params,
                                       TrackStats& stats) {
  cv::Mat hole_map = header(hole_map_buf_, width_, height_);
  cv::Mat zvis = header(zvis_buf_, width_, height_);
  hole_map.setTo(0);
  zvis.setTo(std::numeric_limits<float>::max());
  cv::Mat zhid = header(zhid_buf_, width_, height_);
  zhid.setTo(0);
  for (std::size_t k = 0; k < n_holes_; ++k) {
    holes_[k] = HoleTrack{};
    holes_[k].hole = static_cast<int>(k + 1);
    hole_roi_[k] = cv::Rect();
  }
  std::fill_n(vhole_.begin(), n_vertices_, 0);
  for (auto fh : mesh.faces()) {
    const int hole = mesh.data(fh).hole;
    float xs[3], ys[3], zs[3];
    int i = 0;
    bool ok = true;
    for (auto vh : mesh.fv_range(fh)) {
      const auto vi = static_cast<std::size_t>(vh.idx());
      ok = ok && vok_[vi];
      xs[i] = vpx_[vi][0];
      ys[i] = vpx_[vi][1];
      zs[i] = static_cast<float>(mesh.point(vh)[2]);
      if (hole > 0 && vhole_[vi] == 0) vhole_[vi] = static_cast<std::uint16_t>(hole);
      ++i;
    }
    if (!ok || i != 3) continue;
    if (hole > 0) {
      HoleTrack& h = holes_[static_cast<std::size_t>(hole - 1)];
      ++h.faces;
      const auto value = static_cast<std::uint8_t>(std::min(hole, 255));
      raster_triangle(xs[0], ys[0], xs[1], ys[1], xs[2], ys[2], width_, height_,
                      [&](int x, int y, float b0, float b1, float b2) {
                        std::uint8_t& m = hole_map.at<std::uint8_t>(y, x);
                        float& zh = zhid.at<float>(y, x);
                        const float z = b0 * zs[0] + b1 * zs[1] + b2 * zs[2];
                        if (zh == 0 || z < zh) zh = z;
                        if (m == 0) {
                          m = value;
                          ++h.footprint_px;
                        }
                      });
      const int x0 = std::max(0, static_cast<int>(std::floor(std::min({xs[0], xs[1], xs[2]}))));
      const int y0 = std::max(0, static_cast<int>(std::floor(std::min({ys[0], ys[1], ys[2]}))));
      const int x1 = std::min(width_, static_cast<int>(std::ceil(std::max({xs[0], xs[1], xs[2]}))) + 1);
      const int y1 = std::min(height_, static_cast<int>(std::ceil(std::max({ys[0], ys[1], ys[2]}))) + 1);
      if (x1 > x0 && y1 > y0) hole_roi_[static_cast<std::size_t>(hole - 1)] |= cv::Rect(x0, y0, x1 - x0, y1 - y0);
    } else {
      raster_triangle(xs[0], ys[0], xs[1], ys[1], xs[2], ys[2], width_, height_,
                      [&](int x, int y, float b0, float b1, float b2) {
                        const float z = b0 * zs[0] + b1 * zs[1] + b2 * zs[2];
                        float& d = zvis.at<float>(y, x);
                        if (z < d) d = z;
                      });
    }
  }

  // Vertices grouped by hole (counting sort), then depth statistics per hole.
  std::fill(hole_vertex_start_.begin(), hole_vertex_start_.end(), 0);
  for (std::size_t v = 0; v < n_vertices_; ++v)
    if (vhole_[v] > 0 && vok_[v]) ++hole_vertex_start_[vhole_[v] + 1];
  for (std::size_t k = 1; k < hole_vertex_start_.size(); ++k) hole_vertex_start_[k] += hole_vertex_start_[k - 1];
  // Cursors (border_start_ is free until pick_features()).
  for (std::size_t k = 0; k < n_holes_; ++k) border_start_[k] = hole_vertex_start_[k + 1];
  for (std::size_t v = 0; v < n_vertices_; ++v)
    if (vhole_[v] > 0 && vok_[v])
      hole_vertices_[static_cast<std::size_t>(border_start_[vhole_[v] - 1]++)] = static_cast<int>(v);
  for (std::size_t k = 0; k < n_holes_; ++k) {
    const int b = hole_vertex_start_[k + 1], e = hole_vertex_start_[k + 2];
    std::size_t n = 0;
    float zmin = std::numeric_limits<float>::max(), zmax = 0;
    for (int i = b; i < e; ++i) {
      const auto vh = Mesh::VertexHandle(hole_vertices_[static_cast<std::size_t>(i)]);
      const float z = static_cast<float>(mesh.point(vh)[2]);
      scratch_x_[n++] = z;
      zmin = std::min(zmin, z);
      zmax = std::max(zmax, z);
    }
    hole_zmin_[k] = n ? zmin : 0;
    hole_zmax_[k] = n ? zmax : 0;
    hole_zmed_[k] = n ? median_of(scratch_x_, n) : 0;
  }

  // Occluder in front of each hole: given, or the occluder id most common
  // among occluder vertices on (or next to) the hole's footprint.
  std::fill_n(votes_.begin(), n_holes_ * 256, 0);
  for (auto vh : mesh.vertices()) {
    const int occ = mesh.data(vh).occluder;
    const auto vi = static_cast<std::size_t>(vh.idx());
    if (occ == 0 || !vok_[vi]) continue;
    const int x = static_cast<int>(std::lround(vpx_[vi][0])), y = static_cast<int>(std::lround(vpx_[vi][1]));
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -2; dx <= 2; ++dx) {
        const int xx = x + dx, yy = y + dy;
        if (xx < 0 || yy < 0 || xx >= width_ || yy >= height_) continue;
        const int h = hole_map.at<std::uint8_t>(yy, xx);
        if (h > 0 && static_cast<std::size_t>(h) <= n_holes_) ++votes_[static_cast<std::size_t>(h - 1) * 256 + occ];
      }
  }
  for (std::size_t k = 0; k < n_holes_; ++k) {
    if (k < frames.hole_occluder.size() && frames.hole_occluder[k] != 0) {
      holes_[k].occluder = frames.hole_occluder[k];
      continue;
    }
    int best = 0;
    for (int o = 1; o < 256; ++o)
      if (votes_[k * 256 + static_cast<std::size_t>(o)] > votes_[k * 256 + static_cast<std::size_t>(best)]) best = o;
    holes_[k].occluder = best;
  }
  // Every footprint, grown by the inner ring radius: no border feature (and
  // no texel for an unseen face) on or next to any occluding part.
  ensure_kernel(ring_inner_kernel_, kernel_sizes_[1], std::max(0, params.ring_inner_px));
  cv::threshold(hole_map, header(tmp_buf_, width_, height_), 0, 255, cv::THRESH_BINARY);
  // Only around the footprints: beyond the ring's reach of them, both the
  // thresholded map and its dilation are 0.
  cv::Mat inner = header(inner_buf_, width_, height_);
  inner.setTo(0);
  cv::Rect reach;
  for (std::size_t k = 0; k < n_holes_; ++k) reach |= hole_roi_[k];
  const int rr = ring_inner_kernel_.rows / 2;
  reach = cv::Rect(reach.x - rr, reach.y - rr, reach.width + 2 * rr, reach.height + 2 * rr) & cv::Rect(0, 0, width_, height_);
  cv::Mat inner_reach = inner(reach);
  if (auto r = dilation_.run(header(tmp_buf_, width_, height_)(reach), inner_reach, ring_inner_kernel_); !r)
    return fail(r.error().code, "track: inner ring (ring_inner_px " + std::to_string(params.ring_inner_px) +
                                    "): " + r.error().message);
  stats.holes = static_cast<int>(n_holes_);
  return {};
}

// The hidden surface's depth at capture pixel (x, y) where no filled face
// lies behind the occluding part: the visible body's depth (zvis, at the
// depths the body ring accepts) at the nearest pixel off the part (mask,
// roi-relative) and off every region along each of 8 directions, weighted by
// the inverse distance; the hole's median depth when none is found. The
// median alone is not enough: a fill that bulges back (a turned body's flank
// in its loop) puts it several centimetres behind the body, and the depth test
// then sees that surface in no earlier frame.
float Tracker::surrounding_depth(const cv::Mat& part_mask, const cv::Rect& roi, int x, int y,
                                 std::size_t k) const noexcept {
  double sum = 0, weights = 0;
  for (const auto& d : kEightDirections)
    for (int r = 1; r <= kSurroundSearchPx; ++r) {
      const int xx = x + d[0] * r, yy = y + d[1] * r;
      if (xx < roi.x || yy < roi.y || xx >= roi.x + roi.width || yy >= roi.y + roi.height) break;
      if (part_mask.at<std::uint8_t>(yy - roi.y, xx - roi.x) || region_buf_.at<std::uint8_t>(yy, xx)) continue;
      const float z = zvis_buf_.at<float>(yy, xx);
      if (!at_body_depth(k, z)) continue;
      const double w = 1.0 / (r * (d[0] != 0 && d[1] != 0 ? std::numbers::sqrt2 : 1.0));
      sum += w * z;
      weights += w;
      break;
    }
  return weights > 0 ? static_cast<float>(sum / weights) : hole_zmed_[k];
}

bool Tracker::body_texel(int hole, int x, int y) const noexcept {
  if (hole < 1 || static_cast<std::size_t>(hole) > n_holes_ || x < 0 || y < 0 || x >= width_ || y >= height_)
    return false;
  if (inner_buf_.at<std::uint8_t>(y, x)) return false;
  if (regions_ready_ && region_buf_.at<std::uint8_t>(y, x)) return false;  // hidden, or an occluding part
  return at_body_depth(static_cast<std::size_t>(hole - 1), zvis_buf_.at<float>(y, x));
}

bool Tracker::at_body_depth(std::size_t k, float z_m) const noexcept {
  return z_m >= hole_zmin_[k] - 0.05f && z_m <= hole_zmax_[k] + 0.10f;
}

// The grey levels and pyramid of `color` around each hole's points: its
// features (the capture frame's, or the alive ones where the last frame put
// them) and its border features (capture positions and where they were last
// tracked), only there: the cost follows the holes, not the frame. Each area
// is built on the levels its points are searched on: the coarse levels need
// a grey area 2^levels x (window / 2 + 2) px wider on every side, and the
// border features, found in the frame before, are searched on level 0 only.
// Measured: 6-8 % off the texture stage, every output byte the same.
bool Tracker::build_pyramid(const ColorView& color, int slot, int frame, int n_processed, const TrackParams& params) {
  const int win = std::max(lk_window(params.window_px), lk_window(params.sway_window_px)), levels = lk_levels(params);
  const bool capture_points = frame == capture_index_;
  // The part's features are searched for from part_search_level once two
  // frames are tracked (prepare_part_search()); here they are also the
  // previous frame's windows, for the same levels.
  const int part_top =
      n_processed >= 2 && params.part_search_level >= 0 ? std::min(levels, params.part_search_level) : levels;
  const cv::Rect image(0, 0, width_, height_);
  int n = 0;
  auto add = [&](const cv::Rect& box, int top) {
    if (box.area() == 0) return;
    const cv::Rect roi = cv::Rect(box.x - kLkSearchMarginPx, box.y - kLkSearchMarginPx, box.width + 2 * kLkSearchMarginPx,
                                  box.height + 2 * kLkSearchMarginPx) & image;
    if (roi.area() == 0) return;
    lk_rois_[static_cast<std::size_t>(n)] = roi;
    lk_tops_[static_cast<std::size_t>(n++)] = top;
  };
  for (std::size_t h = 0; h < n_holes_; ++h) {
    if (!capture_points && hole_done_[h]) continue;  // nothing of it is tracked any more
    // The border features found in the frame after this one are searched
    // for from there on sway_search_level only (fit_motion()): their area
    // needs no coarser level. The part's features, and border features
    // searched from their capture position, take every level.
    // (guess_frame_ still holds the last capture's frames while the capture
    // frame's pyramid is built.)
    const bool guessed = !capture_points && border_guessed(h, frame, params);
    cv::Rect box = border_box_[h], part, lost;
    for (int i = feat_start_[h]; i < feat_start_[h + 1]; ++i) {
      const auto ui = static_cast<std::size_t>(i);
      if (capture_points) grow_box(box, feat_capture_[ui]);
      else if (feat_alive_[ui]) grow_box(part, feat_prev_[ui]);
    }
    for (int i = border_start_[h]; i < border_start_[h + 1]; ++i) {
      const auto ui = static_cast<std::size_t>(i);
      grow_box(box, border_capture_[ui]);
      if (guessed && !std::isfinite(border_guess_[ui].x)) grow_box(lost, border_capture_[ui]);
    }
    if (!guessed) {
      grow_box(box, part);
      part = cv::Rect();
    }
    add(box, guessed ? std::min(levels, params.sway_search_level) : levels);
    add(part, part_top);
    add(lost, levels);
  }
  const std::span<const cv::Rect> rois(lk_rois_.data(), static_cast<std::size_t>(n));
  const std::span<const int> tops(lk_tops_.data(), static_cast<std::size_t>(n));
  const int ng = LkPyramid::grey_area(width_, height_, rois, levels, win, grey_rois_, tops);
  // Overlapping grey areas (two holes side by side) are converted once, as
  // their union where that is no larger than the two.
  int nm = ng;
  for (bool merged = true; merged;) {
    merged = false;
    for (int i = 0; i < nm && !merged; ++i)
      for (int j = i + 1; j < nm && !merged; ++j) {
        cv::Rect& a = grey_rois_[static_cast<std::size_t>(i)];
        const cv::Rect& b = grey_rois_[static_cast<std::size_t>(j)];
        const cv::Rect u = a | b;
        if ((a & b).area() == 0 || u.area() > a.area() + b.area()) continue;
        a = u;
        grey_rois_[static_cast<std::size_t>(j)] = grey_rois_[static_cast<std::size_t>(--nm)];
        merged = true;
      }
  }
  const GreyMutView grey = grey_view(header(grey_buf_[slot], width_, height_));
  for (int i = 0; i < nm; ++i) bgr_to_grey(color, grey_rois_[static_cast<std::size_t>(i)], grey);
  return pyramid_[static_cast<std::size_t>(slot)].build(grey, rois, levels, win, tops).has_value();
}

// The occluding part in front of hole k, as a mask in part_buf_(roi): the
// capture depth nearer than the hidden surface by part_margin_m, flooded from
// the part's curtain vertices (occluder id) and from the hole's own footprint
// where something is in front of it. Returns its pixel count (0 without
// capture depth). Why not the hole's footprint alone: the filled patch may be
// a sliver along the part's edge, too thin for a feature, while the part
// itself (a forearm) is wide.
int Tracker::build_part(const Mesh& mesh, std::size_t k, const cv::Rect& roi, const TrackParams& params) {
  cv::Mat part = part_buf_(roi);
  part.setTo(0);
  if (capture_depth_.empty()) return 0;
  const cv::Mat hole_map = header(hole_map_buf_, width_, height_);
  const double near_mm = std::max(1.0, (hole_zmin_[k] - 0.8) * 1000.0);
  const double far_mm = (hole_zmin_[k] - params.part_margin_m) * 1000.0;
  auto in_front = [&](int x, int y) {
    float du, dv;
    camera_.color_to_depth(static_cast<float>(x), static_cast<float>(y), hole_zmed_[k], du, dv);
    const int ix = static_cast<int>(std::lround(du)), iy = static_cast<int>(std::lround(dv));
    if (ix < 0 || iy < 0 || ix >= capture_depth_.width || iy >= capture_depth_.height) return false;
    const double d = capture_depth_.at(ix, iy);
    return d > near_mm && d < far_mm;
  };
  std::size_t head = 0, tail = 0;
  auto push = [&](int x, int y) {
    if (!roi.contains(cv::Point(x, y))) return;
    std::uint8_t& m = part.at<std::uint8_t>(y - roi.y, x - roi.x);
    if (m || !in_front(x, y)) return;
    if (const int other = hole_map.at<std::uint8_t>(y, x); other != 0 && static_cast<std::size_t>(other) != k + 1) return;
    m = 255;
    queue_[tail++] = y * width_ + x;
  };
  const int occ = holes_[k].occluder;
  if (occ > 0)
    for (auto vh : mesh.vertices()) {
      const auto vi = static_cast<std::size_t>(vh.idx());
      if (mesh.data(vh).occluder != occ || !vok_[vi]) continue;
      push(static_cast<int>(std::lround(vpx_[vi][0])), static_cast<int>(std::lround(vpx_[vi][1])));
    }
  const cv::Rect fp = hole_roi_[k];
  for (int y = fp.y; y < fp.y + fp.height; ++y)
    for (int x = fp.x; x < fp.x + fp.width; ++x)
      if (hole_map.at<std::uint8_t>(y, x) == k + 1) push(x, y);
  while (head < tail) {
    const int p = queue_[head++];
    const int x = p % width_, y = p / width_;
    push(x + 1, y);
    push(x - 1, y);
    push(x, y + 1);
    push(x, y - 1);
  }
  const int n = static_cast<int>(tail);
  const int stride = std::max(1, (n + kPartSamples - 1) / kPartSamples);
  int m = 0;
  for (int i = 0; i < n && m < kPartSamples; i += stride)
    part_pts_[k * kPartSamples + static_cast<std::size_t>(m++)] =
        cv::Point2f(static_cast<float>(queue_[static_cast<std::size_t>(i)] % width_),
                    static_cast<float>(queue_[static_cast<std::size_t>(i)] / width_));
  part_n_[k] = m;
  return n;
}

Result<void> Tracker::pick_features(const Mesh& mesh, const TrackParams& params) {
  cv::Mat hole_map = header(hole_map_buf_, width_, height_);
  const GreyMutView grey = grey_view(header(grey_buf_[0], width_, height_));
  cv::Mat zvis = header(zvis_buf_, width_, height_);
  cv::Mat inner = header(inner_buf_, width_, height_);
  ensure_kernel(erode_kernel_, kernel_sizes_[0], std::max(0, params.footprint_erode_px));
  ensure_kernel(ring_outer_kernel_, kernel_sizes_[2], std::max(1, params.ring_outer_px));
  const int max_feat = std::clamp(params.max_features, 1, kMaxHoleFeatures);
  const int max_border = std::clamp(params.max_border_features, 0, kMaxBorderFeatures);
  const cv::Rect image(0, 0, width_, height_);
  int nf = 0, nb = 0;
  // Every hole's own footprint first: the part in front of one hole (a
  // forearm) may be flooded across another's (the other forearm touching
  // it), and the first hole must not take the second's hidden surface.
  for (std::size_t k = 0; k < n_holes_; ++k) {
    const cv::Rect fp = hole_roi_[k];
    region_roi_[k] = fp;
    for (int y = fp.y; y < fp.y + fp.height; ++y) {
      const std::uint8_t* hm = hole_map.ptr<std::uint8_t>(y);
      std::uint8_t* reg = region_buf_.ptr<std::uint8_t>(y);
      std::int16_t* src = src_map_buf_.ptr<std::int16_t>(y);
      for (int x = fp.x; x < fp.x + fp.width; ++x)
        if (static_cast<std::size_t>(hm[x]) == k + 1) {
          reg[x] = static_cast<std::uint8_t>(k + 1);
          src[x] = kUnseen;
        }
    }
  }
  for (std::size_t k = 0; k < n_holes_; ++k) {
    feat_start_[k] = nf;
    border_start_[k] = nb;
    part_n_[k] = 0;
    const cv::Rect fp = hole_roi_[k];
    if (fp.area() == 0) continue;
    const int pad = std::max(params.ring_outer_px + 2, params.part_search_px);
    const cv::Rect roi = cv::Rect(fp.x - pad, fp.y - pad, fp.width + 2 * pad, fp.height + 2 * pad) & image;
    cv::Mat mask = mask_buf_(roi), eroded = tmp_buf_(roi), ring = ring_buf_(roi), part = part_buf_(roi);
    cv::compare(hole_map(roi), cv::Scalar(static_cast<double>(k + 1)), mask, cv::CMP_EQ);
    // Features on the occluding part; on the hole's footprint when the part
    // cannot be found (no capture depth) or is tiny.
    const int part_px = build_part(mesh, k, roi, params);
    if (part_px >= 50) cv::bitwise_or(mask, part, mask);
    else part_n_[k] = 0;
    // The hidden region: the hole's footprint and the surface behind its
    // part, at the filled patch's depth where it has one, else the depth of
    // the visible body around it (surrounding_depth()). The mask's own
    // bounding box (roi-relative, every mask pixel) bounds the work below.
    int mx0 = roi.width, my0 = roi.height, mx1 = -1, my1 = -1;
    {
      int x0 = fp.x, y0 = fp.y, x1 = fp.x + fp.width - 1, y1 = fp.y + fp.height - 1;
      for (int y = 0; y < roi.height; ++y) {
        const std::uint8_t* mk = mask.ptr<std::uint8_t>(y);
        std::uint8_t* reg = region_buf_.ptr<std::uint8_t>(y + roi.y) + roi.x;
        std::int16_t* src = src_map_buf_.ptr<std::int16_t>(y + roi.y) + roi.x;
        float* zh = zhid_buf_.ptr<float>(y + roi.y) + roi.x;
        for (int x = 0; x < roi.width; ++x) {
          if (!mk[x]) continue;
          mx0 = std::min(mx0, x), mx1 = std::max(mx1, x), my0 = std::min(my0, y), my1 = std::max(my1, y);
          if (static_cast<std::size_t>(reg[x]) != k + 1 ||
              static_cast<std::size_t>(hole_map.ptr<std::uint8_t>(y + roi.y)[x + roi.x]) != k + 1) {
            if (reg[x]) continue;  // another hole's footprint or part
            reg[x] = static_cast<std::uint8_t>(k + 1);
            src[x] = kUnseen;
          }
          if (zh[x] == 0) zh[x] = surrounding_depth(mask, roi, x + roi.x, y + roi.y, k);
          // Behind an occluding pixel the surface is at least part_margin_m
          // farther than the occluder: a spurious or nearer patch must not
          // make the occluder itself pass as the hidden surface.
          if (part.ptr<std::uint8_t>(y)[x] && !capture_depth_.empty()) {
            float du, dv;
            camera_.color_to_depth(static_cast<float>(x + roi.x), static_cast<float>(y + roi.y), zh[x], du, dv);
            const int ix = static_cast<int>(std::lround(du)), iy = static_cast<int>(std::lround(dv));
            if (ix >= 0 && iy >= 0 && ix < capture_depth_.width && iy < capture_depth_.height &&
                capture_depth_.at(ix, iy) != 0)
              zh[x] = std::max(zh[x], static_cast<float>(capture_depth_.at(ix, iy) / 1000.0 + params.part_margin_m + 0.02));
          }
          x0 = std::min(x0, x + roi.x), x1 = std::max(x1, x + roi.x);
          y0 = std::min(y0, y + roi.y), y1 = std::max(y1, y + roi.y);
        }
      }
      region_roi_[k] = x1 >= x0 ? cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1) : cv::Rect();
    }
    // What follows (erosion, grey levels, corners, the body ring) works only
    // around the mask: its bounding box grown by the ring's reach and the
    // corner search's 3-pixel read. Nothing there depends on the part
    // search's wider pad, which only the flood above needs: the mask is 0
    // beyond, so are its erosion and (past the ring's reach) its dilation.
    if (mx1 < 0) {
      holes_[k].features = 0;
      holes_[k].border_features = 0;
      continue;
    }
    const int reach = std::max({params.ring_outer_px, params.ring_inner_px, params.footprint_erode_px, 0}) + 4;
    const cv::Rect work = cv::Rect(roi.x + mx0 - reach, roi.y + my0 - reach, mx1 - mx0 + 1 + 2 * reach,
                                   my1 - my0 + 1 + 2 * reach) & roi;
    const cv::Rect in_roi(work.x - roi.x, work.y - roi.y, work.width, work.height);
    cv::Mat wmask = mask(in_roi), weroded = eroded(in_roi), wring = ring(in_roi);
    // Isolated: pixels beyond the work area count as outside the mask, whatever an
    // earlier hole or capture left in the buffer there.
    cv::erode(wmask, weroded, erode_kernel_, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT | cv::BORDER_ISOLATED, cv::Scalar(0));
    bgr_to_grey(capture_color_, work, grey);
    const int nc = corner_selector_.select(grey, work, grey_view(weroded), max_feat, params.feature_quality,
                                           params.feature_min_distance_px, corners_);
    for (int j = 0; j < nc; ++j) {
      const std::size_t i = static_cast<std::size_t>(nf++);
      feat_capture_[i] = corners_[static_cast<std::size_t>(j)];
      feat_alive_[i] = 1;
    }
    holes_[k].features = nf - feat_start_[k];

    // The body ring: near the part and the hole, off every occluding part, at
    // the hidden surface's depth (not the arm in front, not the wall behind).
    if (auto r = dilation_.run(wmask, wring, ring_outer_kernel_); !r)
      return fail(r.error().code, "track: body ring (ring_outer_px " + std::to_string(params.ring_outer_px) +
                                      "): " + r.error().message);
    if (auto r = dilation_.run(wmask, weroded, ring_inner_kernel_); !r)
      return fail(r.error().code, "track: inner ring (ring_inner_px " + std::to_string(params.ring_inner_px) +
                                      "): " + r.error().message);
    for (int y = 0; y < work.height; ++y) {
      std::uint8_t* r = wring.ptr<std::uint8_t>(y);
      const std::uint8_t* near_part = weroded.ptr<std::uint8_t>(y);
      const std::uint8_t* in = inner.ptr<std::uint8_t>(y + work.y) + work.x;
      const float* z = zvis.ptr<float>(y + work.y) + work.x;
      for (int x = 0; x < work.width; ++x)
        if (r[x] && (near_part[x] || in[x] || !at_body_depth(k, z[x]))) r[x] = 0;
    }
    if (max_border > 0) {
      const int found = corner_selector_.select(grey, work, grey_view(wring), max_border, params.feature_quality,
                                                params.feature_min_distance_px, corners_);
      for (int j = 0; j < found; ++j) {
        const cv::Point2f q = corners_[static_cast<std::size_t>(j)];
        const int qx = std::clamp(static_cast<int>(std::lround(q.x)), 0, width_ - 1);
        const int qy = std::clamp(static_cast<int>(std::lround(q.y)), 0, height_ - 1);
        border_z_[static_cast<std::size_t>(nb)] = zvis.at<float>(qy, qx);
        border_capture_[static_cast<std::size_t>(nb++)] = q;
      }
    }
    holes_[k].border_features = nb - border_start_[k];
  }
  feat_start_[n_holes_] = nf;
  border_start_[n_holes_] = nb;
  return {};
}

LkSupport Tracker::prepare_part_search(const FrameSequence& frames, int n_processed, const TrackParams& params) {
  const std::size_t un = static_cast<std::size_t>(feat_start_[n_holes_]);
  // The frame tracked last (the one tracked from); feat_before_ holds the
  // one before it once two are tracked.
  const int p1 = processed_[static_cast<std::size_t>(n_processed - 1)];
  const bool two_tracked = n_processed >= 2;
  // The windows count only the pixels at the feature's own depth in the
  // frame tracked from (registered colour only): a forearm is narrower than
  // the window, and the striped shirt behind it, of more contrast, held the
  // features in place while the arm moved away.
  const DepthView depth =
      static_cast<std::size_t>(p1) < frames.depths.size() ? frames.depths[static_cast<std::size_t>(p1)] : DepthView{};
  const bool supported = params.part_support_band_m > 0 && frames.registration.registered && !depth.empty() &&
                         depth.width == width_ && depth.height == height_;
  for (std::size_t h = 0; h < n_holes_; ++h)
    for (int i = feat_start_[h]; i < feat_start_[h + 1]; ++i) {
      const auto ui = static_cast<std::size_t>(i);
      const bool tracked = feat_alive_[ui] && !hole_done_[h];
      feat_in_[ui] = tracked ? feat_prev_[ui] : cv::Point2f(kNoGuess, kNoGuess);
      feat_ref_mm_[ui] = tracked && supported ? median_depth_around_mm(depth, feat_prev_[ui]) : kNoGuess;
      feat_guess_[ui] = cv::Point2f(kNoGuess, kNoGuess);
      if (tracked && two_tracked && params.part_search_level >= 0)
        feat_guess_[ui] = feat_prev_[ui] + (feat_prev_[ui] - feat_before_[ui]);
    }
  if (!supported) return {};
  return LkSupport{depth, {feat_ref_mm_.data(), un}, static_cast<float>(1000 * params.part_support_band_m)};
}

bool Tracker::fit_motion(int hole, int frame, int slot, const TrackParams& params) {
  const std::size_t k = static_cast<std::size_t>(hole - 1);
  const std::size_t mi = k * max_frames_ + static_cast<std::size_t>(frame);
  SwayMap& a = motion_[mi];
  a = SwayMap{};
  motion_valid_[mi] = 1;
  if (!params.compensate_sway) return true;
  const int b = border_start_[k], n = border_start_[k + 1] - b;
  if (n <= 0) return false;
  const std::size_t un = static_cast<std::size_t>(n);
  // Each feature is searched for where the next later frame showed it: the
  // body moves a pixel or so from frame to frame, but up to tens of pixels
  // from the capture frame to the oldest, which took every pyramid level
  // from the capture position. A feature lost there, or a hole not fitted
  // there (Scout fits only its source frame; unusable frames are skipped),
  // is searched from the capture position over every level.
  LkGuess guess;
  if (border_guessed(k, frame, params))
    guess = LkGuess{{&border_guess_[static_cast<std::size_t>(b)], un}, params.sway_search_level};
  lk_track(border_templates_, static_cast<std::size_t>(b), pyramid_[static_cast<std::size_t>(slot)],
           {&border_frame_[static_cast<std::size_t>(b)], un}, {lk_status_.data(), un}, {lk_err_.data(), un}, guess);
  guess_frame_[k] = frame;
  int m = 0;
  cv::Rect tracked;
  for (int i = 0; i < n; ++i) {
    const cv::Point2f q = border_frame_[static_cast<std::size_t>(b + i)];
    const bool found = lk_status_[static_cast<std::size_t>(i)] && lk_err_[static_cast<std::size_t>(i)] <= params.max_track_error &&
                       q.x >= 0 && q.y >= 0 && q.x < static_cast<float>(width_) && q.y < static_cast<float>(height_);
    border_guess_[static_cast<std::size_t>(b + i)] = found ? q : cv::Point2f(kNoGuess, kNoGuess);
    if (!found) continue;
    fit_src_[static_cast<std::size_t>(m)] = border_capture_[static_cast<std::size_t>(b + i)];
    fit_dst_[static_cast<std::size_t>(m)] = q;
    fit_z_[static_cast<std::size_t>(m)] = border_z_[static_cast<std::size_t>(b + i)];
    grow_box(tracked, q);
    ++m;
  }
  if (m > 0) border_box_[k] = tracked;
  if (m < 3) return false;
  // Few features: the median displacement.
  for (int i = 0; i < m; ++i) {
    scratch_x_[static_cast<std::size_t>(i)] = fit_dst_[static_cast<std::size_t>(i)].x - fit_src_[static_cast<std::size_t>(i)].x;
    scratch_y_[static_cast<std::size_t>(i)] = fit_dst_[static_cast<std::size_t>(i)].y - fit_src_[static_cast<std::size_t>(i)].y;
  }
  a.m[2] = median_of(scratch_x_, static_cast<std::size_t>(m));
  a.m[5] = median_of(scratch_y_, static_cast<std::size_t>(m));
  if (m < params.min_sway_features) return true;
  // A robust similarity (calib3d's RANSAC fit is not among our OpenCV
  // modules): pairs far from the median translation are dropped, the fit is
  // made, pairs far from the fit are dropped, the fit is made again. Features
  // dragged by the arm or on a fold of cloth are the outliers here.
  std::uint8_t* keep = lk_status_.data();
  SwayMap fit = a;
  for (int pass = 0; pass < 2; ++pass) {
    for (int i = 0; i < m; ++i) {
      float px, py;
      fit.apply(fit_src_[static_cast<std::size_t>(i)].x, fit_src_[static_cast<std::size_t>(i)].y, px, py);
      scratch_x_[static_cast<std::size_t>(i)] = std::hypot(px - fit_dst_[static_cast<std::size_t>(i)].x,
                                                           py - fit_dst_[static_cast<std::size_t>(i)].y);
      scratch_y_[static_cast<std::size_t>(i)] = scratch_x_[static_cast<std::size_t>(i)];
    }
    const float cut = std::max(1.0f, 2.5f * median_of(scratch_y_, static_cast<std::size_t>(m)));
    for (int i = 0; i < m; ++i) keep[i] = scratch_x_[static_cast<std::size_t>(i)] <= cut ? 1 : 0;
    SwayMap next;
    const bool ok = params.sway_model != SwayModel::Similarity ? fit_affine(fit_src_.data(), fit_dst_.data(), keep, m, next)
                                                           : fit_similarity(fit_src_.data(), fit_dst_.data(), keep, m, next);
    if (!ok) return true;
    fit = next;
  }
  // A body sways and turns a little; a fit that scales or rotates a lot is a
  // bad fit on a thin ring: keep the translation then.
  const float sx = std::hypot(fit.m[0], fit.m[3]), sy = std::hypot(fit.m[1], fit.m[4]);
  if (!(std::fabs(sx - 1.f) < 0.1f && std::fabs(sy - 1.f) < 0.1f && std::fabs(std::atan2(fit.m[3], fit.m[0])) < 0.15f))
    return true;
  a = fit;
  if (params.sway_model == SwayModel::AffineDepth)
    fit_parallax(fit_src_.data(), fit_dst_.data(), fit_z_.data(), keep, m,
                 ParallaxFitParams{.min_depth_span_m = params.sway_min_depth_span_m},
                 {scratch_x_.data(), scratch_x_.size()}, a);
  return true;
}

bool Tracker::on_body(DepthView depth, float u, float v, int hole) const noexcept {
  const std::size_t k = static_cast<std::size_t>(hole - 1);
  float du = 0, dv = 0;
  camera_.color_to_depth(u, v, hole_zmed_[k], du, dv);
  const int x = static_cast<int>(std::lround(du)), y = static_cast<int>(std::lround(dv));
  const double lo = (hole_zmin_[k] - band_near_) * 1000.0, hi = (hole_zmax_[k] + band_far_) * 1000.0;
  int n = 0;
  for (int yy = y - 1; yy <= y + 1; ++yy)
    for (int xx = x - 1; xx <= x + 1; ++xx) {
      if (xx < 0 || yy < 0 || xx >= depth.width || yy >= depth.height) continue;
      const double d = depth.at(xx, yy);
      if (d > 0 && d >= lo && d <= hi) ++n;
    }
  return n >= 5;
}

void Tracker::frame_pixel(float cu, float cv_, double z_m, const SwayMap& a, float& mu, float& mv, int& px,
                          int& py) const noexcept {
  float du, dv;
  a.apply(cu, cv_, static_cast<float>(z_m), mu, mv);
  camera_.color_to_depth(mu, mv, z_m, du, dv);
  px = static_cast<int>(std::lround(du));
  py = static_cast<int>(std::lround(dv));
}

int Tracker::depth_window(float cu, float cv_, double z_m, const SwayMap& a, DepthView depth, double near_m,
                          double far_m, std::uint16_t (&out_mm)[9], float& mu, float& mv) const noexcept {
  int px, py;
  frame_pixel(cu, cv_, z_m, a, mu, mv, px, py);
  const double z_mm = z_m * 1000.0, near_mm = near_m * 1000.0, far_mm = far_m * 1000.0;
  int n = 0;
  for (int yy = py - 1; yy <= py + 1; ++yy)
    for (int xx = px - 1; xx <= px + 1; ++xx) {
      if (xx < 0 || yy < 0 || xx >= depth.width || yy >= depth.height) continue;
      const std::uint16_t d = depth.at(xx, yy);
      if (d == 0) continue;
      if (d < z_mm - near_mm || d > z_mm + far_mm) return -1;
      out_mm[n++] = d;
    }
  return n;
}

bool Tracker::point_seen(float cu, float cv_, double z_m, const SwayMap& a, DepthView depth, ColorView color,
                         const TrackParams& params, float* seen_z_m) const noexcept {
  // Every measured pixel around it must agree: an occluder's edge next to
  // the projection would put its colour into the texels.
  std::uint16_t d_mm[9];
  float mu, mv;
  const int agree = depth_window(cu, cv_, z_m, a, depth, params.visible_near_m, params.visible_far_m, d_mm, mu, mv);
  if (agree <= 0) return false;
  const double z_mm = z_m * 1000.0;
  const std::uint16_t nearest_mm = *std::min_element(d_mm, d_mm + agree);
  // Depth cannot tell a part lying just in front of the body (a forearm
  // 2 cm off the belly at the elbow) from a body that bulges in front of
  // the smoother filled patch. Where something is that much nearer, a frame
  // still showing the capture frame's colour there (the occluder's) still
  // shows the occluder. Where the body really has the occluder's colour,
  // the colour taken instead is that same colour.
  if (static_cast<double>(nearest_mm) < z_mm - params.same_colour_near_m * 1000.0 && !color.empty() &&
      !capture_color_.empty()) {
    const int sx = static_cast<int>(std::lround(cu)), sy = static_cast<int>(std::lround(cv_));
    const int fx = static_cast<int>(std::lround(mu)), fy = static_cast<int>(std::lround(mv));
    if (sx >= 0 && sy >= 0 && sx < capture_color_.width && sy < capture_color_.height && fx >= 0 && fy >= 0 &&
        fx < color.width && fy < color.height) {
      const Bgr8 o = capture_color_.at(sx, sy), f = color.at(fx, fy);
      const int l1 = std::abs(o.b - f.b) + std::abs(o.g - f.g) + std::abs(o.r - f.r);
      if (l1 <= params.same_colour_l1) return false;
    }
  }
  if (seen_z_m) *seen_z_m = median_depth_m(d_mm, agree);
  return true;
}

float Tracker::observed_depth(int hole, int frame, DepthView depth, float cu, float cv_, float z_m) const noexcept {
  if (depth.empty() || hole < 1 || static_cast<std::size_t>(hole) > n_holes_) return z_m;
  std::uint16_t d_mm[9];
  float mu, mv;
  const int n = depth_window(cu, cv_, z_m, motion(hole, frame), depth, visible_near_m_, visible_far_m_, d_mm, mu, mv);
  return n > 0 ? median_depth_m(d_mm, n) : z_m;
}

bool Tracker::face_seen(const Mesh& mesh, Mesh::FaceHandle fh, int hole, int frame, DepthView depth,
                        ColorView color, const TrackParams& params) const noexcept {
  const SwayMap& a = motion(hole, frame);
  OpenMesh::Vec3d pts[4];
  int n = 0;
  OpenMesh::Vec3d c(0, 0, 0);
  for (auto vh : mesh.fv_range(fh)) {
    if (n >= 3) break;
    pts[n++] = mesh.point(vh);
    c += mesh.point(vh);
  }
  if (n != 3) return false;
  pts[3] = c / 3.0;
  for (const auto& x : pts) {
    float cu, cv_;
    if (!camera_.to_color(x, cu, cv_)) return false;
    if (point_seen(cu, cv_, x[2], a, depth, color, params)) continue;
    // As update_region() does for a pixel under a filled face.
    const float z_front = depth_in_front(cu, cv_, static_cast<float>(x[2]), a, depth, params);
    if (!(z_front > 0 && point_seen(cu, cv_, z_front, a, depth, color, params))) return false;
  }
  return true;
}

namespace {

// How far (px, |dx| + |dy|) from the nearest pixel centre of a frame `a`
// maps capture-frame colour pixel (cu, cv_) at z_m (metres).
float grid_offset(const SwayMap& a, float cu, float cv_, float z_m) noexcept {
  float u, v;
  a.apply(cu, cv_, z_m, u, v);
  return std::fabs(u - std::round(u)) + std::fabs(v - std::round(v));
}

}  // namespace

bool Tracker::nearer_grid(const Mesh& mesh, Mesh::FaceHandle fh, int hole, int frame, int taken,
                          const TrackParams& params) const noexcept {
  OpenMesh::Vec3d c(0, 0, 0);
  for (auto vh : mesh.fv_range(fh)) c += mesh.point(vh);
  c /= 3.0;
  float cu, cv_;
  if (!camera_.to_color(c, cu, cv_)) return false;
  // Of the capture pixel there: the texels a view samples lie on its grid.
  cu = std::round(cu), cv_ = std::round(cv_);
  const float z = static_cast<float>(c[2]);
  return grid_offset(motion(hole, frame), cu, cv_, z) <
         grid_offset(motion(hole, taken), cu, cv_, z) - static_cast<float>(params.phase_min_gain_px);
}

float Tracker::depth_behind(float cu, float cv_, float z_m, const SwayMap& a, DepthView depth,
                            const TrackParams& params) const noexcept {
  float mu, mv;
  int px, py;
  frame_pixel(cu, cv_, z_m, a, mu, mv, px, py);
  if (px < 0 || py < 0 || px >= depth.width || py >= depth.height) return 0;
  const float d_m = static_cast<float>(depth.at(px, py)) / 1000.f;
  if (!(d_m > z_m + static_cast<float>(params.visible_far_m)) || d_m > z_m + static_cast<float>(params.body_band_far_m))
    return 0;
  return d_m;
}

float Tracker::depth_in_front(float cu, float cv_, float z_m, const SwayMap& a, DepthView depth,
                              const TrackParams& params) const noexcept {
  if (capture_depth_.empty()) return 0;
  float mu, mv, du, dv;
  int px, py;
  frame_pixel(cu, cv_, z_m, a, mu, mv, px, py);
  if (px < 0 || py < 0 || px >= depth.width || py >= depth.height) return 0;
  camera_.color_to_depth(cu, cv_, z_m, du, dv);
  const int cx = static_cast<int>(std::lround(du)), cy = static_cast<int>(std::lround(dv));
  if (cx < 0 || cy < 0 || cx >= capture_depth_.width || cy >= capture_depth_.height) return 0;
  const float d_m = static_cast<float>(depth.at(px, py)) / 1000.f;
  const float part_m = static_cast<float>(capture_depth_.at(cx, cy)) / 1000.f;
  if (!(part_m > 0) || !(d_m < z_m - static_cast<float>(params.visible_near_m)) ||
      !(d_m > part_m + static_cast<float>(params.part_margin_m)))
    return 0;
  return d_m;
}

int Tracker::update_region(int hole, int frame, DepthView depth, ColorView color, const TrackParams& params) {
  const std::size_t k = static_cast<std::size_t>(hole - 1);
  const cv::Rect r = region_roi_[k];
  const SwayMap& a = motion(hole, frame);
  const float min_gain = static_cast<float>(params.phase_min_gain_px);
  int left = 0;
  for (int y = r.y; y < r.y + r.height; ++y) {
    const std::uint8_t* reg = region_buf_.ptr<std::uint8_t>(y);
    std::int16_t* src = src_map_buf_.ptr<std::int16_t>(y);
    std::int16_t* first = seen_first_buf_.ptr<std::int16_t>(y);
    float* z = zhid_buf_.ptr<float>(y);
    const std::uint8_t* faces = hole_map_buf_.ptr<std::uint8_t>(y);
    for (int x = r.x; x < r.x + r.width; ++x) {
      if (reg[x] != hole) continue;
      const float fx = static_cast<float>(x), fy = static_cast<float>(y);
      float z_seen = 0;
      if (src[x] >= 0) {
        // Seen already: an older frame within the window replaces the one
        // taken when its pixel grid lies nearer the mapped point (fewer
        // neighbours blended into the texel).
        if (first[x] - frame <= params.phase_window_frames &&
            grid_offset(a, fx, fy, z[x]) < grid_offset(motion(hole, src[x]), fx, fy, z[x]) - min_gain &&
            point_seen(fx, fy, z[x], a, depth, color, params, &z_seen)) {
          src[x] = static_cast<std::int16_t>(frame);
          z[x] = z_seen;
        }
        continue;
      }
      if (src[x] != kUnseen) continue;
      bool seen = point_seen(fx, fy, z[x], a, depth, color, params, &z_seen);
      if (!seen && faces[x] != hole) {
        // No filled face here: z[x] is the depth of the visible body around
        // the part, a guess. Behind a hand the surface may be farther (the
        // other arm of a turned body, 15-20 cm behind the chest); a frame
        // that shows a surface there, still on the person, says where it is.
        const float z_behind = depth_behind(fx, fy, z[x], a, depth, params);
        seen = z_behind > 0 && point_seen(fx, fy, z_behind, a, depth, color, params, &z_seen);
      }
      if (!seen && faces[x] == hole) {
        // A filled patch can lie centimetres behind the surface it stands
        // for (6 cm at the belly on one side-step seed): a frame showing a
        // surface nearer than the patch, yet behind the part the capture
        // frame has there, shows the hidden body.
        const float z_front = depth_in_front(fx, fy, z[x], a, depth, params);
        seen = z_front > 0 && point_seen(fx, fy, z_front, a, depth, color, params, &z_seen);
      }
      if (seen) {
        // The frame's own depth of the surface: the sway map's parallax term
        // needs it, and a filled patch lies 3-5 cm in front of the body where
        // it curves away at the hole's ends (0.4-0.5 px off at 13 px/m).
        src[x] = static_cast<std::int16_t>(frame);
        first[x] = static_cast<std::int16_t>(frame);
        z[x] = z_seen;
      } else {
        ++left;
      }
    }
  }
  return left;
}

int Tracker::part_overlap(int hole, int frame, DepthView depth, const TrackParams& params, int part) {
  const std::size_t k = static_cast<std::size_t>(hole - 1);
  const int b = feat_start_[k], n = feat_start_[k + 1] - b;
  // Frame pixel -> capture pixel: the inverse of the sway map.
  const SwayMap& a = motion(hole, frame);
  const float det = a.m[0] * a.m[4] - a.m[1] * a.m[3];
  if (!(std::fabs(det) > 1e-6f)) return 0;
  const float i0 = a.m[4] / det, i1 = -a.m[1] / det, i3 = -a.m[3] / det, i4 = a.m[0] / det;
  const int r = std::max(1, params.overlap_radius_px);
  const int stamp = (frame * static_cast<int>(max_holes_) + static_cast<int>(k)) * (kMaxHoleParts + 1) + part + 1;
  const double margin_mm = params.part_margin_m * 1000.0;
  int count = 0;
  for (int i = 0; i < n; ++i) {
    const auto ui = static_cast<std::size_t>(b + i);
    if (part >= 0 && feat_part_[ui] != part) continue;
    const cv::Point2f q = feat_track_[ui * max_frames_ + static_cast<std::size_t>(frame)];
    if (!std::isfinite(q.x) || !std::isfinite(q.y)) continue;
    const int qx = static_cast<int>(std::lround(q.x)), qy = static_cast<int>(std::lround(q.y));
    for (int y = std::max(0, qy - r); y <= std::min(height_ - 1, qy + r); ++y)
      for (int x = std::max(0, qx - r); x <= std::min(width_ - 1, qx + r); ++x) {
        if ((x - qx) * (x - qx) + (y - qy) * (y - qy) > r * r) continue;
        int& st = stamp_buf_.at<int>(y, x);
        if (st == stamp) continue;
        st = stamp;
        // The body the capture frame has there: the surface the part hides
        // (its region) or, elsewhere, the visible body at the hole's depth
        // (the part on its way across the hip or belly). The part passing its
        // own upper arm counts too, which puts arm-across's onset a frame
        // (twice: two) early over 6 seeds; the region alone made it 4-5
        // frames late on three of them, the arm reaching the body well
        // before the surface it ends up hiding. One part of a hole of two
        // (two crossed forearms) counts the region only where a filled face
        // lies behind it: the part mask floods over both arms and the upper
        // arm they reach, whose pixels beyond the footprint hide nothing and,
        // counted, put both-arms' onsets 1-3 frames early (6 seeds: 3 of 12
        // onsets within a frame, 10 of 12 with the footprint alone; on one
        // arm, arm-across kept its onsets and side-step's came 2-4 frames
        // late, so the single part keeps the whole region).
        const float fx = static_cast<float>(x) - a.m[2], fy = static_cast<float>(y) - a.m[5];
        const int cx = static_cast<int>(std::lround(i0 * fx + i1 * fy)), cy = static_cast<int>(std::lround(i3 * fx + i4 * fy));
        if (cx < 0 || cy < 0 || cx >= width_ || cy >= height_) continue;
        const std::uint8_t region = region_buf_.at<std::uint8_t>(cy, cx);
        float zb = 0;
        if (region == hole && (part < 0 || hole_map_buf_.at<std::uint8_t>(cy, cx) == hole)) zb = zhid_buf_.at<float>(cy, cx);
        else if (region == 0 && at_body_depth(k, zvis_buf_.at<float>(cy, cx))) zb = zvis_buf_.at<float>(cy, cx);
        if (zb <= 0) continue;
        float du, dv;
        camera_.color_to_depth(static_cast<float>(x), static_cast<float>(y), zb, du, dv);
        const int ix = static_cast<int>(std::lround(du)), iy = static_cast<int>(std::lround(dv));
        if (ix < 0 || iy < 0 || ix >= depth.width || iy >= depth.height) continue;
        const std::uint16_t d = depth.at(ix, iy);
        if (d != 0 && d < zb * 1000.0 - margin_mm) ++count;
      }
  }
  return count;
}

int Tracker::overlap_onset(std::size_t h, const int* overlap, int n_processed, const TrackParams& params) const noexcept {
  int first = -1;
  bool clear_before = false;
  for (int i = n_processed - 1; i >= 1; --i) {
    const int k = processed_[static_cast<std::size_t>(i)];
    const int ov = overlap[k];
    if (ov < 0) continue;
    if (ov < params.onset_min_px) clear_before = true;
    else if (clear_before) {
      first = k;
      break;
    }
  }
  // Every feature lost while the part still lay over the body: the onset is
  // that oldest frame or earlier, and the region count is no better a guess
  // (the upper arm moves it): the frame it was last seen.
  if (first < 0) {
    bool lost = false;
    for (int i = n_processed - 1; i >= 1; --i) {
      const auto k = static_cast<std::size_t>(processed_[static_cast<std::size_t>(i)]);
      const int ov = overlap[k];
      if (ov < 0) {
        lost = lost || left_at_[h * max_frames_ + k] >= 0;
        continue;
      }
      if (lost && ov >= params.onset_min_px) first = static_cast<int>(k);
      break;
    }
  }
  return first;
}

void Tracker::split_hole_parts(const Mesh& mesh, std::size_t h, const FrameSequence& frames, int n_processed,
                               const TrackParams& params) {
  HoleTrack& ht = holes_[h];
  const int b = feat_start_[h], n = feat_start_[h + 1] - b;
  if (n < 2 * params.part_split.min_part_features) return;  // n <= kMaxHoleFeatures (pick_features)
  const auto track_at = [&](int i, int k) {
    return feat_track_[static_cast<std::size_t>(b + i) * max_frames_ + static_cast<std::size_t>(k)];
  };
  // Each feature's motion from the capture frame back to the oldest frame
  // it was tracked into (the arms swung in from their own sides there).
  std::array<cv::Point2f, kMaxHoleFeatures> motion;
  for (int j = 0; j < n; ++j) {
    cv::Point2f m(kNaN, kNaN);
    for (int i = n_processed - 1; i >= 1; --i) {
      const cv::Point2f q = track_at(j, processed_[static_cast<std::size_t>(i)]);
      if (!std::isfinite(q.x)) continue;
      m = q - feat_capture_[static_cast<std::size_t>(b + j)];
      break;
    }
    motion[static_cast<std::size_t>(j)] = m;
  }
  const auto un = static_cast<std::size_t>(n);
  if (split_parts({&feat_capture_[static_cast<std::size_t>(b)], un}, {motion.data(), un},
                  {&feat_part_[static_cast<std::size_t>(b)], un}, params.part_split) < 2)
    return;
  ht.parts = 2;
  const int hole = static_cast<int>(h + 1);
  for (int p = 0; p < kMaxHoleParts; ++p) {
    int* overlap = &part_overlap_at_[(h * kMaxHoleParts + static_cast<std::size_t>(p)) * max_frames_];
    std::fill_n(overlap, max_frames_, -1);
    for (int i = 1; i < n_processed; ++i) {
      const int k = processed_[static_cast<std::size_t>(i)];
      if (overlap_at_[h * max_frames_ + static_cast<std::size_t>(k)] < 0) continue;
      bool any = false;
      for (int j = 0; j < n && !any; ++j)
        any = feat_part_[static_cast<std::size_t>(b + j)] == p && std::isfinite(track_at(j, k).x);
      if (any) overlap[k] = part_overlap(hole, k, frames.depths[static_cast<std::size_t>(k)], params, p);
    }
    const int onset = overlap_onset(h, overlap, n_processed, params);
    // A part whose own count finds no onset keeps the hole's.
    ht.part_onset_frame[p] = onset >= 0 ? onset : ht.onset_frame;
    ht.part_faces[p] = 0;
  }
  // Each face lies behind the part of the feature nearest its centroid in
  // the capture frame (the features were picked on the part in front).
  for (auto fh : mesh.faces()) {
    if (mesh.data(fh).hole != hole) continue;
    OpenMesh::Vec2f centre(0, 0);
    int m = 0;
    for (auto vh : mesh.fv_range(fh))
      if (vok_[static_cast<std::size_t>(vh.idx())]) centre += vpx_[static_cast<std::size_t>(vh.idx())], ++m;
    std::uint8_t part = 0;
    if (m > 0) {
      centre /= static_cast<float>(m);
      float nearest = std::numeric_limits<float>::max();
      for (int j = 0; j < n; ++j) {
        const cv::Point2f& q = feat_capture_[static_cast<std::size_t>(b + j)];
        const float d = (q.x - centre[0]) * (q.x - centre[0]) + (q.y - centre[1]) * (q.y - centre[1]);
        if (d < nearest) nearest = d, part = feat_part_[static_cast<std::size_t>(b + j)];
      }
    }
    face_part_[static_cast<std::size_t>(fh.idx())] = part;
    ++ht.part_faces[part];
  }
}

bool Tracker::recovered_pixel(int x, int y, int& frame, float& fx, float& fy) const noexcept {
  frame = kVisible;
  if (!regions_ready_ || x < 0 || y < 0 || x >= width_ || y >= height_ || n_holes_ == 0) return false;
  const int hole = region_buf_.at<std::uint8_t>(y, x);
  if (hole == 0) return false;
  frame = src_map_buf_.at<std::int16_t>(y, x);
  if (frame == kUnseen && capture_index_ >= 0) {
    // As core/texture colours an unseen face: the nearest visible body texel
    // of the capture frame along 8 directions, never the occluder.
    for (int r = 1; r <= kUnseenSearchPx; ++r)
      for (const auto& d : kEightDirections)
        if (body_texel(hole, x + d[0] * r, y + d[1] * r)) {
          frame = capture_index_;
          fx = static_cast<float>(x + d[0] * r);
          fy = static_cast<float>(y + d[1] * r);
          return true;
        }
    return false;
  }
  if (frame < 0) return false;
  motion(hole, frame).apply(static_cast<float>(x), static_cast<float>(y), zhid_buf_.at<float>(y, x), fx, fy);
  return true;
}

float Tracker::footprint_extent(int hole, float fx, float fy, float dx, float dy) const noexcept {
  const std::size_t k = static_cast<std::size_t>(hole - 1);
  float best = 0;
  if (part_n_[k] > 0) {
    for (int i = 0; i < part_n_[k]; ++i) {
      const cv::Point2f& p = part_pts_[k * kPartSamples + static_cast<std::size_t>(i)];
      best = std::max(best, (p.x - fx) * dx + (p.y - fy) * dy);
    }
    return best;
  }
  for (int i = hole_vertex_start_[k + 1]; i < hole_vertex_start_[k + 2]; ++i) {
    const auto& p = vpx_[static_cast<std::size_t>(hole_vertices_[static_cast<std::size_t>(i)])];
    best = std::max(best, (p[0] - fx) * dx + (p[1] - fy) * dy);
  }
  return best;
}

Result<TrackStats> Tracker::run_impl(const Mesh& mesh, const FrameSequence& frames, const TrackParams& params) {
  TrackStats stats;
  stats.rule_used = params.rule;
  n_faces_ = n_vertices_ = n_holes_ = 0;
  regions_ready_ = false;
  capture_index_ = -1;
  if (mesh.n_faces() > max_faces_)
    return fail(Errc::LimitExceeded, "track: mesh of " + std::to_string(mesh.n_faces()) +
                                         " faces exceeds core.limits.max_triangles");
  if (mesh.n_vertices() > max_vertices_)
    return fail(Errc::LimitExceeded, "track: mesh of " + std::to_string(mesh.n_vertices()) +
                                         " vertices exceeds the mesh capacity (core.limits.max_samples)");
  if (!frames.depth_intrinsics.valid()) return fail(Errc::InvalidInput, "track: invalid depth intrinsics");
  if (!frames.registration.registered && !frames.color_intrinsics.valid())
    return fail(Errc::InvalidInput, "track: invalid colour intrinsics (colour not registered to depth)");
  if (frames.colors.size() > max_frames_)
    return fail(Errc::LimitExceeded, "track: " + std::to_string(frames.colors.size()) +
                                         " colour frames exceed core.limits.max_frames");
  n_faces_ = mesh.n_faces();
  n_vertices_ = mesh.n_vertices();
  camera_ = CameraModel(frames);
  visible_near_m_ = params.visible_near_m;
  visible_far_m_ = params.visible_far_m;
  band_near_ = static_cast<float>(params.body_band_near_m);
  band_far_ = static_cast<float>(params.body_band_far_m);

  int max_hole = 0;
  for (auto fh : mesh.faces()) max_hole = std::max(max_hole, static_cast<int>(mesh.data(fh).hole));
  if (static_cast<std::size_t>(max_hole) > max_holes_)
    return fail(Errc::LimitExceeded, "track: hole id " + std::to_string(max_hole) + " exceeds core.limits.max_holes");
  n_holes_ = static_cast<std::size_t>(max_hole);
  std::fill_n(face_frame_.begin(), n_faces_, kVisible);
  std::fill_n(face_part_.begin(), n_faces_, 0);
  // Hidden faces grouped by hole (counting sort, mesh order within a hole):
  // the per-frame visibility pass visits a hole's faces only. Hole k's are
  // hole_faces_[hole_face_start_[k - 1], hole_face_start_[k]).
  std::fill_n(hole_face_start_.begin(), n_holes_ + 1, 0);
  for (auto fh : mesh.faces())
    if (const int hole = mesh.data(fh).hole; hole > 0) {
      face_frame_[static_cast<std::size_t>(fh.idx())] = kUnseen;
      ++stats.unseen_faces;
      ++hole_face_start_[static_cast<std::size_t>(hole)];
    }
  for (std::size_t k = 1; k <= n_holes_; ++k) hole_face_start_[k] += hole_face_start_[k - 1];
  std::copy_n(hole_face_start_.begin(), n_holes_, hole_face_cursor_.begin());
  for (auto fh : mesh.faces())
    if (const int hole = mesh.data(fh).hole; hole > 0)
      hole_faces_[static_cast<std::size_t>(hole_face_cursor_[static_cast<std::size_t>(hole - 1)]++)] = fh.idx();
  std::fill_n(motion_valid_.begin(), max_holes_ * max_frames_, 0);
  std::fill_n(left_at_.begin(), max_holes_ * max_frames_, -1);
  std::fill_n(overlap_at_.begin(), max_holes_ * max_frames_, -1);
  for (std::size_t k = 0; k < n_holes_; ++k) holes_[k] = HoleTrack{static_cast<int>(k + 1)};
  stats.holes = static_cast<int>(n_holes_);

  const int c = frames.capture_index;
  const int n_colors = static_cast<int>(frames.colors.size());
  if (frames.colors.size() < frames.depths.size()) stats.warnings |= kTrackFewerFrames;
  if (c < 0 || c >= n_colors || frames.colors[static_cast<std::size_t>(c)].empty()) {
    stats.warnings |= kTrackNoCaptureColor;
    if (stats.unseen_faces) stats.warnings |= kTrackUnseenFaces;
    return stats;
  }
  const ColorView& capture = frames.colors[static_cast<std::size_t>(c)];
  if (capture.width > limits_.max_width || capture.height > limits_.max_height)
    return fail(Errc::LimitExceeded, "track: colour frame " + std::to_string(capture.width) + "x" +
                                         std::to_string(capture.height) +
                                         " exceeds core.limits.max_width x core.limits.max_height");
  width_ = capture.width;
  height_ = capture.height;
  for (int k = 0; k < n_colors; ++k) {
    const ColorView& f = frames.colors[static_cast<std::size_t>(k)];
    if (f.empty()) stats.warnings |= kTrackMissingFrames;
    else if (!usable(f, width_, height_)) stats.warnings |= kTrackFrameSize;
    else ++stats.frames;
  }
  if (n_holes_ == 0) return stats;

  for (auto vh : mesh.vertices()) {
    const auto vi = static_cast<std::size_t>(vh.idx());
    float u = 0, v = 0;
    vok_[vi] = camera_.to_color(mesh.point(vh), u, v) ? 1 : 0;
    vpx_[vi] = OpenMesh::Vec2f(u, v);
  }
  if (auto r = build_footprints(mesh, frames, params, stats); !r) return std::unexpected(r.error());
  header(region_buf_, width_, height_).setTo(0);
  header(stamp_buf_, width_, height_).setTo(-1);
  header(src_map_buf_, width_, height_).setTo(kVisible);

  // Earlier usable frames, and whether any has depth.
  int earlier = 0;
  bool any_depth = false;
  for (int k = 0; k < c; ++k) {
    if (!usable(frames.colors[static_cast<std::size_t>(k)], width_, height_)) continue;
    ++earlier;
    if (static_cast<std::size_t>(k) < frames.depths.size() && !frames.depths[static_cast<std::size_t>(k)].empty())
      any_depth = true;
  }
  if (earlier == 0) {
    stats.warnings |= kTrackSingleFrame | kTrackNoSource;
    if (stats.unseen_faces) stats.warnings |= kTrackUnseenFaces;
    return stats;
  }
  SourceRule rule = params.rule;
  if (rule != SourceRule::Displacement && !any_depth) {
    rule = SourceRule::Displacement;
    stats.warnings |= kTrackNoFrameDepth;
  }
  stats.rule_used = rule;

  regions_ready_ = true;  // pick_features() builds them
  capture_index_ = c;
  capture_depth_ = static_cast<std::size_t>(c) < frames.depths.size() ? frames.depths[static_cast<std::size_t>(c)]
                                                                    : DepthView{};
  capture_color_ = capture;
  if (auto r = pick_features(mesh, params); !r) return std::unexpected(r.error());
  for (std::size_t h = 0; h < n_holes_; ++h) border_box_[h] = cv::Rect();
  build_pyramid(capture, 0, c, 0, params);
  border_templates_.prepare(pyramid_[0], {border_capture_.data(), static_cast<std::size_t>(border_start_[n_holes_])},
                            sway_lk_params(params));
  std::copy_n(border_capture_.begin(), border_start_[n_holes_], border_guess_.begin());
  std::fill_n(guess_frame_.begin(), n_holes_, c);
  const int total_feat = feat_start_[n_holes_];
  for (std::size_t k = 0; k < n_holes_; ++k) {
    hole_done_[k] = 0;
    if (holes_[k].features == 0) {
      stats.warnings |= kTrackNoFeatures;
      if (rule != SourceRule::Visibility) hole_done_[k] = 1;
    }
    // f in the capture frame.
    const int b = feat_start_[k], n = feat_start_[k + 1] - b;
    cv::Point2f f(0, 0);
    if (n > 0) {
      for (int i = 0; i < n; ++i) {
        scratch_x_[static_cast<std::size_t>(i)] = feat_capture_[static_cast<std::size_t>(b + i)].x;
        scratch_y_[static_cast<std::size_t>(i)] = feat_capture_[static_cast<std::size_t>(b + i)].y;
      }
      f = cv::Point2f(median_of(scratch_x_, static_cast<std::size_t>(n)), median_of(scratch_y_, static_cast<std::size_t>(n)));
    }
    hole_f_[k * max_frames_ + static_cast<std::size_t>(c)] = f;
  }
  std::copy_n(feat_capture_.begin(), total_feat, feat_prev_.begin());
  std::fill_n(feat_track_.begin(), static_cast<std::size_t>(total_feat) * max_frames_, cv::Point2f(kNaN, kNaN));
  for (int i = 0; i < total_feat; ++i)
    feat_track_[static_cast<std::size_t>(i) * max_frames_ + static_cast<std::size_t>(c)] = feat_capture_[static_cast<std::size_t>(i)];
  std::fill_n(feat_part_.begin(), total_feat, 0);

  for (std::size_t h = 0; h < n_holes_; ++h) {
    stable_[h] = 0;
    first_left_[h] = -1;
    prev_left_[h] = -100;
    oldest_[h] = -1;
  }
  int n_processed = 0;
  processed_[static_cast<std::size_t>(n_processed++)] = c;
  int next_slot = 0;  // pyramid of the frame after k (initially the capture frame)
  for (int k = c - 1; k >= 0; --k) {
    bool all_done = true;
    for (std::size_t h = 0; h < n_holes_; ++h) all_done = all_done && hole_done_[h];
    if (all_done) break;
    const ColorView& color = frames.colors[static_cast<std::size_t>(k)];
    if (!usable(color, width_, height_)) continue;
    const int slot = next_slot == 1 ? 2 : 1;
    build_pyramid(color, slot, k, n_processed, params);
    ++stats.frames_tracked;
    if (total_feat > 0) {
      const std::size_t un = static_cast<std::size_t>(total_feat);
      const LkSupport support = prepare_part_search(frames, n_processed, params);
      lk_track(pyramid_[static_cast<std::size_t>(next_slot)], pyramid_[static_cast<std::size_t>(slot)],
               {feat_in_.data(), un}, {feat_next_.data(), un}, {lk_status_.data(), un}, {lk_err_.data(), un},
               lk_params(params), LkGuess{{feat_guess_.data(), un}, params.part_search_level}, support);
      for (int i = 0; i < total_feat; ++i) {
        const auto ui = static_cast<std::size_t>(i);
        const cv::Point2f q = feat_next_[ui];
        if (!lk_status_[ui] || lk_err_[ui] > params.max_track_error || q.x < 0 || q.y < 0 ||
            q.x >= static_cast<float>(width_) || q.y >= static_cast<float>(height_))
          feat_alive_[ui] = 0;
      }
      std::copy_n(feat_prev_.begin(), total_feat, feat_before_.begin());
      std::copy_n(feat_next_.begin(), total_feat, feat_prev_.begin());
    }
    processed_[static_cast<std::size_t>(n_processed++)] = k;
    const DepthView depth = static_cast<std::size_t>(k) < frames.depths.size() ? frames.depths[static_cast<std::size_t>(k)]
                                                                              : DepthView{};
    // The frame two tracked frames later (nearer the capture) gives d.
    const int later = processed_[static_cast<std::size_t>(std::max(0, n_processed - 3))];
    for (std::size_t h = 0; h < n_holes_; ++h) {
      if (hole_done_[h]) continue;
      HoleTrack& ht = holes_[h];
      const int hole = static_cast<int>(h + 1);
      const int b = feat_start_[h], n = feat_start_[h + 1] - b;
      int alive = 0;
      for (int i = 0; i < n; ++i) {
        const auto ui = static_cast<std::size_t>(b + i);
        feat_track_[ui * max_frames_ + static_cast<std::size_t>(k)] =
            feat_alive_[ui] ? feat_next_[ui] : cv::Point2f(kNaN, kNaN);
        if (!feat_alive_[ui]) continue;
        scratch_x_[static_cast<std::size_t>(alive)] = feat_next_[ui].x;
        scratch_y_[static_cast<std::size_t>(alive)] = feat_next_[ui].y;
        ++alive;
      }
      ht.features_alive = alive;
      bool fitted = false;
      if (rule == SourceRule::Visibility && alive > 0 && !depth.empty()) {
        fit_motion(hole, k, slot, params);
        fitted = true;
        overlap_at_[h * max_frames_ + static_cast<std::size_t>(k)] = part_overlap(hole, k, depth, params);
      }
      const cv::Point2f fc = hole_f_[h * max_frames_ + static_cast<std::size_t>(c)];
      bool source_here = false;
      if (alive > 0) {
        const cv::Point2f f(median_of(scratch_x_, static_cast<std::size_t>(alive)),
                            median_of(scratch_y_, static_cast<std::size_t>(alive)));
        hole_f_[h * max_frames_ + static_cast<std::size_t>(k)] = f;
        cv::Point2f d = hole_f_[h * max_frames_ + static_cast<std::size_t>(later)] - f;
        if (std::hypot(d.x, d.y) < 0.5f) d = fc - f;
        const float len = std::hypot(d.x, d.y);
        if (rule == SourceRule::Scout || (rule == SourceRule::Visibility && ht.onset_frame < 0)) {
          if (len >= 0.5f && !depth.empty()) {
            const float dx = d.x / len, dy = d.y / len;
            const float t = footprint_extent(hole, fc.x, fc.y, dx, dy) + static_cast<float>(params.scout_margin_px);
            if (!on_body(depth, f.x + t * dx, f.y + t * dy, hole)) {
              ht.onset_frame = processed_[static_cast<std::size_t>(n_processed - 2)];
              ht.scout_frame = k;
              if (rule == SourceRule::Scout) source_here = true;
            }
          }
        } else if (rule == SourceRule::Displacement) {
          const cv::Point2f m = f - fc;
          const float ml = std::hypot(m.x, m.y);
          if (ml > 0.5f) {
            const float ex = m.x / ml, ey = m.y / ml;
            const float span = footprint_extent(hole, fc.x, fc.y, ex, ey) + footprint_extent(hole, fc.x, fc.y, -ex, -ey);
            if (ml > span + static_cast<float>(params.scout_margin_px)) {
              ht.onset_frame = processed_[static_cast<std::size_t>(n_processed - 2)];
              source_here = true;
            }
          }
        }
      } else {
        if (ht.features > 0) stats.warnings |= kTrackFeaturesLost;
        if (rule != SourceRule::Visibility) {
          hole_done_[h] = 1;
          continue;
        }
      }
      if (source_here) {
        ht.source_frame = k;
        hole_done_[h] = 1;
        fit_motion(hole, k, slot, params);
      }
      if (rule == SourceRule::Visibility && !depth.empty() && depth.width > 0) {
        if (!fitted) fit_motion(hole, k, slot, params);
        bool left = false;
        for (int i = hole_face_start_[h]; i < hole_face_start_[h + 1]; ++i) {
          const Mesh::FaceHandle fh(hole_faces_[static_cast<std::size_t>(i)]);
          const auto fi = static_cast<std::size_t>(fh.idx());
          std::int16_t& ff = face_frame_[fi];
          if (ff >= 0) {
            // As update_region() does for its pixels.
            if (face_first_[fi] - k <= params.phase_window_frames && nearer_grid(mesh, fh, hole, k, ff, params) &&
                face_seen(mesh, fh, hole, k, depth, color, params))
              ff = static_cast<std::int16_t>(k);
            continue;
          }
          if (ff != kUnseen) continue;
          if (face_seen(mesh, fh, hole, k, depth, color, params)) ff = face_first_[fi] = static_cast<std::int16_t>(k);
          else left = true;
        }
        // Region pixels no frame from k on has seen: those frame k hides
        // (plus, for good, those over no body at all). Done when every face
        // and pixel is seen, or the count has not moved for a few frames
        // (older frames show nothing new).
        const int region_left = update_region(hole, k, depth, color, params);
        left_at_[h * max_frames_ + static_cast<std::size_t>(k)] = region_left;
        // Stable only once the occluder has moved off some of the region: at
        // the end of a motion the arm rests for a few frames, and stopping
        // then would leave most of the region unseen.
        if (first_left_[h] < 0) first_left_[h] = region_left;
        const bool revealed = first_left_[h] - region_left >= params.onset_min_px;
        stable_[h] = revealed && std::abs(region_left - prev_left_[h]) <= 2 ? stable_[h] + 1 : 0;
        prev_left_[h] = region_left;
        oldest_[h] = k;
        if ((!left && region_left == 0) || stable_[h] >= params.stable_frames) hole_done_[h] = 1;
      }
    }
    next_slot = slot;
  }

  for (auto fh : mesh.faces()) {
    const int hole = mesh.data(fh).hole;
    if (hole <= 0) continue;
    std::int16_t& ff = face_frame_[static_cast<std::size_t>(fh.idx())];
    if (rule != SourceRule::Visibility) {
      const int src = holes_[static_cast<std::size_t>(hole - 1)].source_frame;
      if (src >= 0) ff = static_cast<std::int16_t>(src);
    } else if (ff == kUnseen && params.unseen_from_scout) {
      const int src = holes_[static_cast<std::size_t>(hole - 1)].scout_frame;
      if (src >= 0) ff = static_cast<std::int16_t>(src);
    }
    if (ff == kUnseen) ++holes_[static_cast<std::size_t>(hole - 1)].faces_unseen;
  }
  // Visibility's onset, as the synth truth counts it: the earliest frame
  // hiding onset_min_px region pixels that only older frames show.
  if (rule == SourceRule::Visibility)
    for (std::size_t h = 0; h < n_holes_; ++h) {
      if (oldest_[h] < 0) continue;
      const int final_left = left_at_[h * max_frames_ + static_cast<std::size_t>(oldest_[h])];
      int onset = -1;
      for (int i = n_processed - 1; i >= 1; --i) {
        const int k = processed_[static_cast<std::size_t>(i)];
        if (k < oldest_[h] || left_at_[h * max_frames_ + static_cast<std::size_t>(k)] < 0) continue;
        if (left_at_[h * max_frames_ + static_cast<std::size_t>(k)] - final_left >= params.onset_min_px) {
          onset = k;
          break;
        }
      }
      // Hidden already in the oldest frame looked at: no onset within the sequence seen.
      if (onset >= 0 && onset > oldest_[h]) holes_[h].onset_frame = onset;
      else holes_[h].onset_frame = -1;
      // The paper's onset where the part was tracked: the first frame in
      // which the part lies over the body (eq. 4's scouting point reaching
      // it), counted as onset_min_px pixels around the tracked features whose
      // depth is nearer than the body surface the capture frame knows there.
      // The region count above also moves when another part (the upper arm)
      // passes over the region, which is no onset of this occluder.
      const int first = overlap_onset(h, &overlap_at_[h * max_frames_], n_processed, params);
      if (first >= 0) holes_[h].onset_frame = first;
      if (params.split_parts) split_hole_parts(mesh, h, frames, n_processed, params);
    }
  // The region maps: one frame per hole (Scout, Displacement), or the scout's
  // frame for pixels no depth saw (Visibility).
  for (std::size_t h = 0; h < n_holes_; ++h) {
    const int hole = static_cast<int>(h + 1);
    const int fill = rule != SourceRule::Visibility ? holes_[h].source_frame
                     : params.unseen_from_scout    ? holes_[h].scout_frame
                                                   : -1;
    if (fill < 0) continue;
    const cv::Rect r = region_roi_[h];
    for (int y = r.y; y < r.y + r.height; ++y) {
      const std::uint8_t* reg = region_buf_.ptr<std::uint8_t>(y);
      std::int16_t* src = src_map_buf_.ptr<std::int16_t>(y);
      for (int x = r.x; x < r.x + r.width; ++x)
        if (reg[x] == hole && src[x] == kUnseen) src[x] = static_cast<std::int16_t>(fill);
    }
  }
  stats.unseen_faces = stats.recovered_faces = 0;
  for (std::size_t h = 0; h < n_holes_; ++h) {
    HoleTrack& ht = holes_[h];
    stats.unseen_faces += ht.faces_unseen;
    stats.recovered_faces += ht.faces - ht.faces_unseen;
    if (rule != SourceRule::Visibility && ht.source_frame < 0 && ht.faces > 0) stats.warnings |= kTrackNoSource;
    if (const int sf = ht.source_frame >= 0 ? ht.source_frame : ht.scout_frame; sf >= 0) {
      const cv::Rect r = hole_roi_[h];
      const float cx = static_cast<float>(r.x) + 0.5f * static_cast<float>(r.width);
      const float cy = static_cast<float>(r.y) + 0.5f * static_cast<float>(r.height);
      float mx, my;
      motion(ht.hole, sf).apply(cx, cy, mx, my);
      ht.sway_px = std::hypot(mx - cx, my - cy);
    }
  }
  if (stats.unseen_faces > 0) stats.warnings |= kTrackUnseenFaces;
  return stats;
}

}  // namespace boothscan::core
