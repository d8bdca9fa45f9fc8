#include "core/curtain.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace boothscan::core {

namespace {
// parent_ mark of a part too small to be an occluder (ids are -1..-255).
constexpr int kDroppedPart = -256;

constexpr int kMaxMarginPx = 16;

std::uint16_t depth_at(DepthView depth, float u, float v) {
  const int x = std::clamp(static_cast<int>(std::lround(u)), 0, depth.width - 1);
  const int y = std::clamp(static_cast<int>(std::lround(v)), 0, depth.height - 1);
  return depth.at(x, y);
}

template <class Range>
int count_alive(const Range& range) {
  int n = 0;
  for (auto it = range.begin(); it != range.end(); ++it) ++n;
  return n;
}

}  // namespace

CurtainRemover::CurtainRemover(const Limits& limits) : otsu_(256) {
  const MeshCapacity cap = mesh_capacity(limits);
  max_vertices_ = cap.vertices;
  max_edges_ = cap.edges;
  weight_.resize(max_edges_);
  positive_.reserve(max_edges_);
  curtain_.reserve(max_edges_);
  behind_.resize(max_vertices_);
  was_boundary_.resize(max_edges_);
  side_.resize(max_vertices_);
  parent_.resize(max_vertices_);
  parts_.reserve(max_vertices_);
  anchors_.reserve(max_vertices_);
  join_.reserve(max_vertices_);
  members_.reserve(max_vertices_);
  // A profile spans at most the image diagonal plus both margins.
  const auto samples = static_cast<std::size_t>(limits.max_width + limits.max_height + 2 * kMaxMarginPx + 4);
  profile_.reserve(samples);
  diffs_.reserve(samples);
}

double CurtainRemover::edge_weight(const Mesh& mesh, Mesh::EdgeHandle eh) {
  const auto h = mesh.halfedge_handle(eh, 0);
  const Mesh::Point d = mesh.point(mesh.to_vertex_handle(h)) - mesh.point(mesh.from_vertex_handle(h));
  const double len = d.norm();
  if (!(len > 0.0)) return -1.0;
  // Eq. 1: W = |e.Z| with e the unit edge direction; p = v1 - v0.
  const double w = std::abs(d[2]) / len;
  return w * (std::abs(d[2]) - std::abs(d[0]) - std::abs(d[1]));
}

bool CurtainRemover::is_step(DepthView depth, OpenMesh::Vec2f p0, OpenMesh::Vec2f p1, const CurtainParams& params,
                             float z0_mm, float z1_mm) {
  const OpenMesh::Vec2f d = p1 - p0;
  const float span = std::max(std::abs(d[0]), std::abs(d[1]));
  if (!(span > 0.f)) return false;
  // Steps of one pixel along the dominant axis, so no pixel is read twice.
  const OpenMesh::Vec2f dir = d / span;
  const int inner = std::max(1, static_cast<int>(std::lround(span)));
  const int margin = std::clamp(params.margin_px, 0, kMaxMarginPx);
  auto inside = [&](OpenMesh::Vec2f p) {
    return p[0] >= -0.5f && p[1] >= -0.5f && p[0] <= depth.width - 0.5f && p[1] <= depth.height - 0.5f;
  };
  // Endpoint depths: the first and last valid pixel between the endpoints.
  // Pixels without depth between them (a sensor drops pixels along
  // discontinuities) are skipped; none valid at all means no surface to judge.
  float z0 = 0.f, z1 = 0.f, largest_pixel_change = 0.f;  // between neighbouring pixels
  bool gap = false;
  for (int i = 0; i <= inner; ++i) {
    const OpenMesh::Vec2f p = p0 + d * (static_cast<float>(i) / static_cast<float>(inner));
    const std::uint16_t z = depth_at(depth, p[0], p[1]);
    if (z == 0) {
      gap = true;
      continue;
    }
    if (z1 != 0.f) largest_pixel_change = std::max(largest_pixel_change, std::abs(static_cast<float>(z) - z1));
    if (z0 == 0.f) z0 = z;
    z1 = z;
  }
  if (z0 == 0.f && !(z0_mm > 0.f && z1_mm > 0.f)) return false;
  // The vertices' own depths where given: a silhouette vertex on the rim of a
  // hole in the mask has no depth pixel of its own.
  if (z0_mm > 0.f && z1_mm > 0.f) z0 = z0_mm, z1 = z1_mm;
  const float jump = std::abs(z1 - z0);
  if (jump < params.min_step_mm) return false;
  // Context: up to `margin` valid pixels beyond each endpoint, outward,
  // skipping pixels without depth (edge loss, flying-pixel rejection) for up
  // to twice the margin; the image border ends it. The median change per
  // pixel there is the surface's own slope.
  auto context_slope = [&](OpenMesh::Vec2f from, OpenMesh::Vec2f step, float z_end) -> float {
    profile_.clear();
    profile_.push_back(z_end);
    for (int i = 1; i <= 2 * margin && static_cast<int>(profile_.size()) <= margin; ++i) {
      const OpenMesh::Vec2f p = from + step * static_cast<float>(i);
      if (!inside(p)) break;
      const std::uint16_t z = depth_at(depth, p[0], p[1]);
      if (z != 0) profile_.push_back(z);
    }
    if (profile_.size() < 2) return -1.f;  // no context: the silhouette or the border
    diffs_.clear();
    for (std::size_t i = 1; i < profile_.size(); ++i) diffs_.push_back(std::abs(profile_[i] - profile_[i - 1]));
    auto mid = diffs_.begin() + static_cast<std::ptrdiff_t>(diffs_.size() / 2);
    std::nth_element(diffs_.begin(), mid, diffs_.end());
    return *mid;
  };
  const float before = context_slope(p0, -dir, z0);
  const float after = context_slope(p1, dir, z1);
  // No context on one side (image border, silhouette): a ramp cut by the
  // silhouette looks like a step; keep the surface. A curtain edge there has
  // neighbours with context whose removal takes its faces.
  if (before < 0.f || after < 0.f) return false;
  // A ramp changes by about as much per pixel beside the edge as along it; a
  // step is one jump between surfaces that are flat next to it. The jump must
  // exceed step_ratio times what the steeper side's slope would give over the
  // edge's length (a gap of missing pixels between the endpoints counts as a
  // discontinuity already, so only the noise floor applies there).
  const double typical = std::max<double>({before, after, params.noise_mm});
  if (gap) return jump >= params.step_ratio * params.noise_mm;
  if (jump >= params.step_ratio * typical * inner) return true;
  // The whole-edge test spreads the jump over the edge's length. Where a
  // forearm crosses its own upper arm, an edge of 3-5 pixels runs from the
  // upper arm, which slopes toward the camera under the forearm (11-14 mm a
  // pixel after the 5x5 median), to the forearm, and the 60-mm jump, all of
  // it between two pixels, is less than twice that slope over the edge: the
  // curtain stayed (both-arms noise seeds 2, 4, 10, 11 and 14). A jump
  // between neighbouring pixels is a step when the near side is the flatter
  // one. Where the near side slopes too, the torso's flank turning away in
  // front of the far arm (side-step), the jump stays surface: cutting it
  // there opened the hole behind the forearm onto the silhouette, and no
  // hole was found (side-step seed 5).
  if (!params.pixel_jump) return false;
  const float near_slope = z0 < z1 ? before : after, far_slope = z0 < z1 ? after : before;
  return near_slope < far_slope && largest_pixel_change >= params.min_step_mm &&
         largest_pixel_change >= params.step_ratio * typical;
}

void CurtainRemover::copy_vertex_marks(Mesh::VertexHandle from, Mesh::VertexHandle to) noexcept {
  const auto f = static_cast<std::size_t>(from.idx()), t = static_cast<std::size_t>(to.idx());
  if (!from.is_valid() || !to.is_valid() || f >= behind_.size() || t >= behind_.size()) return;
  behind_[t] = behind_[f];  // the bridge's only per-vertex mark; side_ is run()'s own scratch
}

int CurtainRemover::find_root(int v) {
  while (parent_[static_cast<std::size_t>(v)] != v) {
    auto& p = parent_[static_cast<std::size_t>(v)];
    p = parent_[static_cast<std::size_t>(p)];  // path halving
    v = p;
  }
  return v;
}

int CurtainRemover::root_slot(int v) const noexcept {
  while (parent_[static_cast<std::size_t>(v)] >= 0) v = parent_[static_cast<std::size_t>(v)];
  return parent_[static_cast<std::size_t>(v)];
}

void CurtainRemover::label_occluders(Mesh& mesh, const CurtainParams& params, CurtainStats& stats) {
  auto unite = [this](int a, int b) {
    a = find_root(a);
    b = find_root(b);
    if (a != b) parent_[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
  };
  auto is_curtain = [this](Mesh::EdgeHandle eh) {
    return was_boundary_[static_cast<std::size_t>(eh.idx())] & 2;
  };
  const int n_vertices = static_cast<int>(mesh.n_vertices());
  for (int v = 0; v < n_vertices; ++v) parent_[static_cast<std::size_t>(v)] = v;
  // Near-side vertices of one part are joined by an edge of the part, or by a
  // common neighbour on the part (not a far endpoint): sparse rims and grid
  // corners leave rim vertices two edges apart.
  for (auto vh : mesh.vertices()) {
    if (side_[static_cast<std::size_t>(vh.idx())] != 1) continue;
    for (auto heh : mesh.voh_range(vh)) {
      if (is_curtain(mesh.edge_handle(heh))) continue;
      const auto w = mesh.to_vertex_handle(heh);
      const auto side_w = side_[static_cast<std::size_t>(w.idx())];
      if (side_w == 1) {
        unite(vh.idx(), w.idx());
      } else if (side_w == 0) {
        for (auto heh2 : mesh.voh_range(w)) {
          const auto x = mesh.to_vertex_handle(heh2);
          if (!is_curtain(mesh.edge_handle(heh2)) && side_[static_cast<std::size_t>(x.idx())] == 1)
            unite(vh.idx(), x.idx());
        }
      }
    }
  }
  parts_.clear();
  for (auto vh : mesh.vertices()) {
    const auto i = static_cast<std::size_t>(vh.idx());
    if (side_[i] == 1 && find_root(vh.idx()) == vh.idx()) parts_.push_back({0, vh.idx()});
  }
  // Count members: parts_ is sorted by root, so a binary search finds a part.
  for (auto vh : mesh.vertices()) {
    if (side_[static_cast<std::size_t>(vh.idx())] != 1) continue;
    const int root = find_root(vh.idx());
    auto it = std::lower_bound(parts_.begin(), parts_.end(), root,
                               [](const std::pair<int, int>& p, int r) { return p.second < r; });
    ++it->first;
  }
  std::sort(parts_.begin(), parts_.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second < b.second;
  });
  // A "part" of one or two near-side vertices is a step on the body's own
  // flank (a grazing surface the step test cannot tell from a jump), not an
  // arm: it would cut a notch and break the hole's boundary chain there.
  // Such parts get no id and run() keeps their edges as surface, unless they
  // are fragments of a part's rim (join_fragments).
  std::size_t keep = 0;
  while (keep < parts_.size() && parts_[keep].first >= params.min_part_vertices) ++keep;
  // From here a root's parent slot holds -(index + 1) of its part in parts_
  // (negative, so a walk up the tree stops there): find_root is done with.
  for (std::size_t k = 0; k < parts_.size(); ++k)
    parent_[static_cast<std::size_t>(parts_[k].second)] = -static_cast<int>(k + 1);
  join_fragments(mesh, keep, params.join_part_mm * 1e-3, stats);
  parts_.resize(keep);
  stats.occluders = static_cast<int>(parts_.size());
  stats.occluders_truncated = parts_.size() > 255;
  // The root's parent slot now holds its id.
  for (std::size_t k = 0; k < parts_.size(); ++k)
    parent_[static_cast<std::size_t>(parts_[k].second)] = -static_cast<int>(std::min<std::size_t>(k + 1, 255));
  for (auto vh : mesh.vertices()) {
    if (side_[static_cast<std::size_t>(vh.idx())] != 1) continue;
    const int slot = root_slot(vh.idx());
    if (slot == kDroppedPart) {
      mesh.data(vh).occluder = 0;
      side_[static_cast<std::size_t>(vh.idx())] = 3;
      continue;
    }
    mesh.data(vh).occluder = static_cast<std::uint8_t>(-slot);
  }
}

void CurtainRemover::join_fragments(const Mesh& mesh, std::size_t keep, double join_m, CurtainStats& stats) {
  auto part_of = [this](int v) { return static_cast<std::size_t>(-root_slot(v) - 1); };
  // A small group joins the part of the nearest near-side vertex within
  // join_m, of a part or of a group already joined to one: a rim broken into
  // fragments joins link by link. Passes repeat until none joins, so the
  // result does not hang on the order of the groups; each pass compares the
  // groups still alone only with the anchors the last pass added (the older
  // ones were all farther than join_m), so the whole costs one comparison
  // per (small-group vertex, anchor) pair.
  anchors_.clear();
  members_.clear();
  join_.assign(parts_.size(), -1);  // capacity: max_vertices_
  if (keep < parts_.size() && join_m > 0) {
    for (auto vh : mesh.vertices()) {
      if (side_[static_cast<std::size_t>(vh.idx())] != 1) continue;
      const std::size_t k = part_of(vh.idx());
      if (k < keep)
        anchors_.push_back(vh.idx());
      else
        members_.push_back({static_cast<int>(k), vh.idx()});
    }
    std::sort(members_.begin(), members_.end());  // each group's vertices together
    std::size_t seen = 0;
    for (bool grew = true; grew;) {
      grew = false;
      const std::size_t upto = anchors_.size();
      for (std::size_t i = 0; i < members_.size();) {
        const int k = members_[i].first;
        std::size_t j = i;
        while (j < members_.size() && members_[j].first == k) ++j;
        if (join_[static_cast<std::size_t>(k)] < 0) {
          float best = static_cast<float>(join_m);
          int target = -1;
          for (std::size_t m = i; m < j; ++m) {
            const Mesh::Point p = mesh.point(Mesh::VertexHandle(members_[m].second));
            for (std::size_t a = seen; a < upto; ++a) {
              const auto d = static_cast<float>((p - mesh.point(Mesh::VertexHandle(anchors_[a]))).norm());
              if (d < best) {
                best = d;
                target = parts_[part_of(anchors_[a])].second;
              }
            }
          }
          if (target >= 0) {
            // The group's root hangs under the part's root and takes its id;
            // its vertices are anchors from the next pass on.
            join_[static_cast<std::size_t>(k)] = target;
            parent_[static_cast<std::size_t>(parts_[static_cast<std::size_t>(k)].second)] = target;
            for (std::size_t m = i; m < j; ++m) anchors_.push_back(members_[m].second);
            grew = true;
          }
        }
        i = j;
      }
      seen = upto;
    }
  }
  for (std::size_t k = keep; k < parts_.size(); ++k) {
    const bool joined = join_[k] >= 0;
    parent_[static_cast<std::size_t>(parts_[k].second)] = joined ? join_[k] : kDroppedPart;
    ++(joined ? stats.parts_joined : stats.parts_dropped);
  }
}

Result<CurtainStats> CurtainRemover::run(Mesh& mesh, DepthView depth, const CurtainParams& params) {
  if (mesh.n_vertices() > max_vertices_ || mesh.n_edges() > max_edges_)
    return fail(Errc::LimitExceeded, "curtain: mesh of " + std::to_string(mesh.n_vertices()) + " vertices, " +
                                         std::to_string(mesh.n_edges()) +
                                         " edges exceeds core.limits.max_samples / core.limits.max_triangles");
  if (depth.empty()) return fail(Errc::InvalidInput, "curtain: empty depth image");
  if (static_cast<std::size_t>(depth.width + depth.height + 4) > profile_.capacity() - 2 * kMaxMarginPx)
    return fail(Errc::InvalidInput, "curtain: depth image " + std::to_string(depth.width) + "x" +
                                        std::to_string(depth.height) +
                                        " exceeds core.limits.max_width x core.limits.max_height");
  CurtainStats stats;
  const std::size_t n_edges = mesh.n_edges(), n_vertices = mesh.n_vertices();
  std::fill_n(behind_.begin(), n_vertices, std::uint8_t{0});
  std::fill_n(side_.begin(), n_vertices, std::uint8_t{0});
  std::fill_n(was_boundary_.begin(), n_edges, std::uint8_t{0});
  std::fill_n(weight_.begin(), n_edges, -1.f);
  for (auto vh : mesh.vertices()) mesh.data(vh).occluder = 0;

  positive_.clear();
  float max_f = 0.f;
  for (auto eh : mesh.edges()) {
    const auto i = static_cast<std::size_t>(eh.idx());
    was_boundary_[i] = mesh.is_boundary(eh) ? 1 : 0;
    const float f = static_cast<float>(edge_weight(mesh, eh));
    weight_[i] = f;
    if (f > 0.f) {
      positive_.push_back(f);
      max_f = std::max(max_f, f);
    }
  }
  stats.positive_edges = static_cast<int>(positive_.size());
  // The paper excludes F <= 0 (regular surface) and thresholds the rest.
  stats.threshold_f = positive_.empty() ? 0.0 : otsu_.threshold(positive_, max_f);

  curtain_.clear();
  for (auto eh : mesh.edges()) {
    const auto i = static_cast<std::size_t>(eh.idx());
    if (!(weight_[i] > 0.f)) continue;
    if (params.test != CurtainTest::Step && !(weight_[i] > stats.threshold_f)) continue;
    ++stats.candidate_edges;
    const auto h = mesh.halfedge_handle(eh, 0);
    const auto a = mesh.from_vertex_handle(h), b = mesh.to_vertex_handle(h);
    if (params.test != CurtainTest::Otsu &&
        !is_step(depth, mesh.data(a).pixel, mesh.data(b).pixel, params, static_cast<float>(mesh.point(a)[2] * 1e3),
                 static_cast<float>(mesh.point(b)[2] * 1e3))) {
      ++stats.ramp_edges;
      continue;
    }
    curtain_.push_back(eh);
    was_boundary_[i] |= 2;  // bit 1: curtain edge (cleared before returning)
    const bool a_near = mesh.point(a)[2] < mesh.point(b)[2];
    const auto near_v = a_near ? a : b, far_v = a_near ? b : a;
    // The near end of any curtain edge is on an occluding part, even when it
    // is also the far end of another: an arm reaching toward the camera is in
    // front of the body at the elbow and behind its own hand. Counted as
    // body, such a vertex would sit on the hole's boundary and the fill
    // would join the arm to the body behind it (measured on both-arms).
    if (side_[static_cast<std::size_t>(far_v.idx())] == 0) side_[static_cast<std::size_t>(far_v.idx())] = 2;
    side_[static_cast<std::size_t>(near_v.idx())] = 1;
  }
  stats.curtain_edges = static_cast<int>(curtain_.size());
  label_occluders(mesh, params, stats);
  // Edges whose near end is on a dropped part stay surface.
  if (stats.parts_dropped > 0) {
    std::size_t kept = 0;
    for (auto eh : curtain_) {
      const auto h = mesh.halfedge_handle(eh, 0);
      const auto a = mesh.from_vertex_handle(h), b = mesh.to_vertex_handle(h);
      const auto near_v = mesh.point(a)[2] < mesh.point(b)[2] ? a : b;
      if (side_[static_cast<std::size_t>(near_v.idx())] == 3) {
        was_boundary_[static_cast<std::size_t>(eh.idx())] &= 1;
        continue;
      }
      curtain_[kept++] = eh;
    }
    stats.curtain_edges_kept_as_surface = static_cast<int>(curtain_.size() - kept);
    curtain_.resize(kept);  // shrinks: no allocation
    stats.curtain_edges = static_cast<int>(kept);
  }

  // Far-side marks for the bridge: the far end and, because the paper deletes
  // it, the one-ring that becomes the new boundary.
  for (auto eh : curtain_) {
    const auto h = mesh.halfedge_handle(eh, 0);
    auto a = mesh.from_vertex_handle(h), b = mesh.to_vertex_handle(h);
    if (side_[static_cast<std::size_t>(a.idx())] == 2) std::swap(a, b);  // a near, b far
    const std::uint8_t id = mesh.data(a).occluder;
    if (id == 0) continue;  // both ends far: no occluder to attribute
    behind_[static_cast<std::size_t>(b.idx())] = id;
    for (auto w : mesh.vv_range(b)) {
      auto& mark = behind_[static_cast<std::size_t>(w.idx())];
      if (side_[static_cast<std::size_t>(w.idx())] != 1 && mark == 0) mark = id;
    }
  }

  const auto faces_before = count_alive(mesh.faces());
  const auto vertices_before = count_alive(mesh.vertices());
  // The paper deletes "a vertex having a smaller z value" in its depth
  // image's convention, where brighter (larger) means nearer: that is the
  // endpoint farther from the camera, larger z in our frame. Deleting it keeps
  // the occluding arm intact (its surface is seen) and opens the occluded
  // surface, which hole filling rebuilds anyway; it also takes every face
  // around that vertex, so a curtain face whose other crossing edge fell
  // under the threshold goes too.
  for (auto eh : curtain_) {
    const auto i = static_cast<std::size_t>(eh.idx());
    was_boundary_[i] &= 1;
    if (mesh.status(eh).deleted()) continue;
    if (params.removal == CurtainRemoval::FarVertex) {
      const auto h = mesh.halfedge_handle(eh, 0);
      const auto a = mesh.from_vertex_handle(h), b = mesh.to_vertex_handle(h);
      const auto far_v = mesh.point(a)[2] < mesh.point(b)[2] ? b : a;
      if (!mesh.status(far_v).deleted()) mesh.delete_vertex(far_v, true);
    } else {
      for (int s = 0; s < 2; ++s) {
        const auto fh = mesh.face_handle(mesh.halfedge_handle(eh, s));
        if (fh.is_valid() && !mesh.status(fh).deleted()) mesh.delete_face(fh, true);
      }
    }
  }
  stats.faces_deleted = faces_before - count_alive(mesh.faces());
  stats.vertices_deleted = vertices_before - count_alive(mesh.vertices());
  return stats;
}

}  // namespace boothscan::core
