#include "core/hole_fill.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <numbers>
#include <string>

#include <OpenMesh/Core/System/omstream.hh>

namespace boothscan::core {
namespace {

using Vec3 = OpenMesh::Vec3d;

// Cosines closer than this count as the same angle, so that flat loops (all
// dihedral angles ~0, equal up to rounding) are decided by area, as Liepa's
// lexicographic order intends. 1e-5 is 0.26 degrees near 0 and far less at
// larger angles.
constexpr float kCosTolerance = 1e-5f;
constexpr float kInvalid = -std::numeric_limits<float>::infinity();
// A triangle with (nearly) collinear corners: worse than any real dihedral
// angle (cos >= -1) but still usable when nothing else is.
constexpr float kDegenerate = -2.f;

bool better(float cos_a, float area_a, float cos_b, float area_b) {
  if (cos_a > cos_b + kCosTolerance) return true;
  if (cos_a < cos_b - kCosTolerance) return false;
  return area_a < area_b;
}

std::string loop_name(std::uint16_t hole_id) { return "fill: hole " + std::to_string(hole_id); }

// Interior angle at c of triangle (a, b, c).
double angle_at(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 u = a - c, v = b - c;
  return std::atan2(OpenMesh::cross(u, v).norm(), OpenMesh::dot(u, v));
}

}  // namespace

HoleFiller::HoleFiller(const Limits& limits)
    : max_loop_(std::max(3, std::min(limits.max_loop_vertices, 65535))),
      max_new_vertices_(2 * std::max(3, limits.max_loop_vertices)),
      max_faces_(limits.max_triangles) {
  // Once per process, before any run() (the flag orders the write before
  // every later construction on any thread).
  static std::once_flag quiet_openmesh;
  std::call_once(quiet_openmesh, [] { ::omerr().disable(); });
  const auto n = static_cast<std::size_t>(max_loop_);
  const std::size_t cells = n * (n - 1) / 2;
  min_cos_.resize(cells);
  area_.resize(cells);
  split_.resize(cells);
  forbidden_.resize((cells + 63) / 64);
  outside_normal_.resize(n);
  position_.resize(n);
  row_normal_.resize(n);
  loop_index_.resize(n);
  stack_.reserve(n);
  triangles_.reserve(n);
  sigma_loop_.resize(n);
  const auto new_vertices = static_cast<std::size_t>(max_new_vertices_);
  sigma_new_.reserve(new_vertices);
  patch_.reserve(n + 2 * new_vertices);
  // The loop and, behind it, room for one sub-loop copy.
  work_.resize(2 * n + 1);
  work_bridge_.resize(2 * n + 1);
  prefair_.resize(new_vertices);
  // Thin-plate rows reach the 2-ring: ~(valence+1)^2 entries, 96 covers a
  // mean valence of 8.
  col_.resize(new_vertices * 96);
  val_.resize(col_.size());
  row_start_.resize(new_vertices + 1);
  diag_.resize(new_vertices);
  for (auto* v : {&rhs_, &x_, &res_, &z_, &dir_, &adir_}) v->resize(3 * new_vertices);
}

std::size_t HoleFiller::cell(int i, int k) const noexcept {
  const auto si = static_cast<std::size_t>(i), n = static_cast<std::size_t>(n_);
  return si * n - si * (si + 1) / 2 + static_cast<std::size_t>(k - i - 1);
}

float HoleFiller::sigma_of(Mesh::VertexHandle vh) const noexcept {
  const auto idx = static_cast<std::size_t>(vh.idx());
  if (idx >= base_vertex_) return sigma_new_[idx - base_vertex_];
  const auto it = std::lower_bound(loop_index_.begin(), loop_index_.begin() + n_, std::pair<int, int>(vh.idx(), -1));
  return it != loop_index_.begin() + n_ && it->first == vh.idx() ? sigma_loop_[static_cast<std::size_t>(it->second)]
                                                                : 0.f;
}

Result<HoleFillStats> HoleFiller::fill(Mesh& mesh, std::span<const Mesh::VertexHandle> loop, std::uint16_t hole_id,
                                       const Intrinsics& intrinsics, const HoleFillParams& params,
                                       std::span<const std::uint8_t> bridge_after) {
  auto whole = fill_simple(mesh, loop, hole_id, intrinsics, params, bridge_after);
  if (whole || whole.error().code != Errc::InvalidInput) return whole;
  const std::size_t n = loop.size();
  // A loop that passes a vertex twice (two gaps of the body's boundary meet
  // there) is two holes touching at a point, and one patch over both is
  // often refused (that vertex would join two fans). Then split it at the
  // repeat with the shortest span (that sub-loop repeats nothing) until none
  // is left, and fill each simple loop on its own.
  std::copy(loop.begin(), loop.end(), work_.begin());
  for (std::size_t i = 0; i < n; ++i) work_bridge_[i] = i < bridge_after.size() ? bridge_after[i] : 0;
  std::size_t count = n;
  HoleFillStats total;
  total.loops = 0;
  int filled = 0;
  Error first_error{Errc::InvalidInput, ""};
  auto fill_part = [&](std::size_t begin, std::size_t size) {
    ++total.loops;
    if (size < 3) return;  // an edge walked there and back: nothing to fill
    auto r = fill_simple(mesh, std::span<const Mesh::VertexHandle>(work_.data() + begin, size), hole_id, intrinsics,
                         params, std::span<const std::uint8_t>(work_bridge_.data() + begin, size));
    if (r || r.error().code == Errc::Solver) {
      // A Solver error leaves a complete, unfaired patch: filled all the same.
      ++filled;
      if (r) {
        total.faces_added += r->faces_added;
        total.vertices_added += r->vertices_added;
        total.max_dihedral_deg = std::max(total.max_dihedral_deg, r->max_dihedral_deg);
        total.refinement_capped |= r->refinement_capped;
        total.fairing_order_used = std::max(total.fairing_order_used, r->fairing_order_used);
      }
    } else {
      ++total.loops_left_open;
      if (first_error.message.empty()) first_error = r.error();
    }
  };
  for (;;) {
    std::size_t best_i = 0, best_j = 0;
    for (std::size_t j = 1; j < count; ++j)
      for (std::size_t i = j; i-- > 0;)
        if (work_[i] == work_[j]) {
          if (best_j == 0 || j - i < best_j - best_i) best_i = i, best_j = j;
          break;  // a nearer i for this j is the shorter span
        }
    if (best_j == 0) break;
    // work_[best_i .. best_j-1] closes back to work_[best_j] == work_[best_i].
    // Fill it from a copy at the end of the buffer, then drop it from the
    // loop: the vertex stays once, with the flag of its second visit.
    const std::size_t size = best_j - best_i;
    std::copy_n(work_.begin() + static_cast<std::ptrdiff_t>(best_i), size,
                work_.begin() + static_cast<std::ptrdiff_t>(count));
    std::copy_n(work_bridge_.begin() + static_cast<std::ptrdiff_t>(best_i), size,
                work_bridge_.begin() + static_cast<std::ptrdiff_t>(count));
    fill_part(count, size);
    work_bridge_[best_i] = work_bridge_[best_j];
    std::copy(work_.begin() + static_cast<std::ptrdiff_t>(best_j + 1), work_.begin() + static_cast<std::ptrdiff_t>(count),
              work_.begin() + static_cast<std::ptrdiff_t>(best_i + 1));
    std::copy(work_bridge_.begin() + static_cast<std::ptrdiff_t>(best_j + 1),
              work_bridge_.begin() + static_cast<std::ptrdiff_t>(count),
              work_bridge_.begin() + static_cast<std::ptrdiff_t>(best_i + 1));
    count -= size;
  }
  if (total.loops == 0) return whole;  // no repeat: nothing else to try
  fill_part(0, count);
  if (filled == 0) {
    if (first_error.message.empty())
      first_error.message = loop_name(hole_id) + ": the loop encloses no area (its parts are edges walked there and back)";
    return std::unexpected(std::move(first_error));
  }
  return total;
}

Result<HoleFillStats> HoleFiller::fill_simple(Mesh& mesh, std::span<const Mesh::VertexHandle> loop,
                                              std::uint16_t hole_id, const Intrinsics& intrinsics,
                                              const HoleFillParams& params, std::span<const std::uint8_t> bridge_after) {
  HoleFillStats stats;
  const auto n = static_cast<std::int64_t>(loop.size());
  if (n > max_loop_)
    return fail(Errc::LimitExceeded, loop_name(hole_id) + ": loop of " + std::to_string(n) +
                                         " vertices exceeds core.limits.max_loop_vertices (" +
                                         std::to_string(max_loop_) + ")");
  if (n < 3)
    return fail(Errc::InvalidInput, loop_name(hole_id) + ": loop of " + std::to_string(n) + " vertices (at least 3)");
  if (hole_id == 0) return fail(Errc::InvalidInput, "fill: hole id 0 is reserved for seen surface");
  if (!intrinsics.valid()) return fail(Errc::InvalidInput, "fill: depth intrinsics are not valid");
  if (params.fairing_order < 0 || params.fairing_order > 2 || !(params.density_alpha > 0) || params.relax_passes < 0)
    return fail(Errc::InvalidInput, "fill: parameters out of range (fairing_order 0..2, density_alpha > 0)");
  if (mesh.n_faces() + static_cast<std::size_t>(n - 2) > static_cast<std::size_t>(max_faces_))
    return fail(Errc::LimitExceeded, loop_name(hole_id) + ": filling would exceed core.limits.max_triangles (" +
                                         std::to_string(max_faces_) + ")");
  for (std::int64_t i = 0; i < n; ++i) {
    const auto a = loop[static_cast<std::size_t>(i)], b = loop[static_cast<std::size_t>((i + 1) % n)];
    const bool valid = a.is_valid() && b.is_valid() && static_cast<std::size_t>(a.idx()) < mesh.n_vertices() &&
                       static_cast<std::size_t>(b.idx()) < mesh.n_vertices();
    const auto h = valid ? mesh.find_halfedge(a, b) : Mesh::HalfedgeHandle();
    const bool bridge = static_cast<std::size_t>(i) < bridge_after.size() && bridge_after[static_cast<std::size_t>(i)];
    // A bridge edge becomes a side of a new face; if the two vertices are
    // already joined, only a free boundary halfedge in loop order will do.
    if (bridge && valid && a != b && !mesh.find_halfedge(b, a).is_valid()) continue;
    if (!h.is_valid() || !mesh.is_boundary(h))
      return fail(Errc::InvalidInput, loop_name(hole_id) + ": loop vertices " + std::to_string(i) + " and " +
                                          std::to_string((i + 1) % n) +
                                          " are not joined by a boundary halfedge in loop order" +
                                          (bridge ? " (and cannot be bridged: they are joined by an edge)" : ""));
  }

  n_ = static_cast<int>(n);
  base_vertex_ = mesh.n_vertices();
  sigma_new_.clear();
  patch_.clear();
  if (auto r = triangulate(mesh, loop, stats); !r) return std::unexpected(std::move(r.error()));

  for (const auto& t : triangles_) {
    const auto fh = mesh.add_face(loop[static_cast<std::size_t>(t[0])], loop[static_cast<std::size_t>(t[1])],
                                  loop[static_cast<std::size_t>(t[2])]);
    if (!fh.is_valid()) {
      // Taken back, so the mesh is as it was: a half-filled hole would leave
      // faces that close nothing.
      for (auto added : patch_) mesh.delete_face(added, false);
      patch_.clear();
      return fail(Errc::InvalidInput, loop_name(hole_id) + ": the mesh refused a triangle of the fill " +
                                          "(the loop is not a simple boundary); the hole is left open");
    }
    mesh.data(fh).hole = hole_id;
    patch_.push_back(fh);
  }
  stats.faces_added = static_cast<int>(patch_.size());

  if (params.refine) refine(mesh, hole_id, params, stats);
  stats.vertices_added = static_cast<int>(mesh.n_vertices() - base_vertex_);
  stats.faces_added = static_cast<int>(patch_.size());

  // Fairing, checked: the thin plate has no outer ring to lean on along a
  // bridge edge and can swing new vertices past it, turning faces away from
  // the camera; then the membrane (which keeps each vertex within its
  // neighbours), and failing that the refined positions as they were.
  const std::size_t added = mesh.n_vertices() - base_vertex_;
  for (std::size_t i = 0; i < added; ++i) prefair_[i] = mesh.point(Mesh::VertexHandle(static_cast<int>(base_vertex_ + i)));
  Result<void> faired = fair(mesh, params.fairing_order);
  for (int order = params.fairing_order - 1; faired && order >= 0 && patch_faces_away(mesh); --order) {
    for (std::size_t i = 0; i < added; ++i)
      mesh.set_point(Mesh::VertexHandle(static_cast<int>(base_vertex_ + i)), prefair_[i]);
    faired = fair(mesh, order);
    stats.fairing_order_used = order;
  }
  if (faired && stats.fairing_order_used < 0) stats.fairing_order_used = params.fairing_order;
  for (std::size_t i = base_vertex_; i < mesh.n_vertices(); ++i) {
    const Mesh::VertexHandle vh(static_cast<int>(i));
    const auto& p = mesh.point(vh);
    auto& data = mesh.data(vh);
    data.kind = VertexKind::Filled;
    data.occluder = 0;
    if (p[2] > 0)
      data.pixel = OpenMesh::Vec2f(static_cast<float>(intrinsics.fx * p[0] / p[2] + intrinsics.cx),
                                   static_cast<float>(intrinsics.fy * p[1] / p[2] + intrinsics.cy));
  }
  if (!faired) return std::unexpected(std::move(faired.error()));
  return stats;
}

Result<void> HoleFiller::triangulate(Mesh& mesh, std::span<const Mesh::VertexHandle> loop, HoleFillStats& stats) {
  const int n = n_;
  // The DP reads positions ~n^3/2 times; OpenMesh's property lookup per read
  // (a dynamic_cast) would cost more than the arithmetic.
  for (int i = 0; i < n; ++i) position_[static_cast<std::size_t>(i)] = mesh.point(loop[static_cast<std::size_t>(i)]);
  auto at = [&](int i) -> const Vec3& { return position_[static_cast<std::size_t>(i)]; };

  // Scale sigma of each loop vertex (Liepa §4): mean length of the edges it
  // has before filling.
  for (int i = 0; i < n; ++i) {
    const auto vh = loop[static_cast<std::size_t>(i)];
    double sum = 0;
    int count = 0;
    for (auto heh : mesh.voh_range(vh)) {
      sum += mesh.calc_edge_length(heh);
      ++count;
    }
    if (count == 0) {
      // A vertex the loop brings in unjoined (core/loop_outline): the length
      // of its two loop edges stands for the edges it does not have.
      const auto prev = loop[static_cast<std::size_t>((i + n - 1) % n)];
      const auto next = loop[static_cast<std::size_t>((i + 1) % n)];
      sum = (mesh.point(vh) - mesh.point(prev)).norm() + (mesh.point(vh) - mesh.point(next)).norm();
      count = 2;
    }
    sigma_loop_[static_cast<std::size_t>(i)] = static_cast<float>(sum / count);
    loop_index_[static_cast<std::size_t>(i)] = {vh.idx(), i};
    const auto h = mesh.find_halfedge(vh, loop[static_cast<std::size_t>((i + 1) % n)]);
    // A bridge edge (no halfedge yet) has no face outside the loop.
    const auto outside = h.is_valid() ? mesh.face_handle(mesh.opposite_halfedge_handle(h)) : Mesh::FaceHandle();
    outside_normal_[static_cast<std::size_t>(i)] = outside.is_valid() ? mesh.calc_face_normal(outside) : Vec3(0, 0, 0);
  }
  std::sort(loop_index_.begin(), loop_index_.begin() + n);

  // A diagonal that is already an edge of the mesh (the loop touches itself
  // through the surface) would make that edge non-manifold: forbid it.
  const std::size_t cells = static_cast<std::size_t>(n) * static_cast<std::size_t>(n - 1) / 2;
  std::fill(forbidden_.begin(), forbidden_.begin() + static_cast<std::ptrdiff_t>((cells + 63) / 64), 0);
  auto forbid = [&](int i, int j) {
    if (i > j) std::swap(i, j);
    if (j - i == 1 || (i == 0 && j == n - 1)) return;
    const auto c = cell(i, j);
    forbidden_[c / 64] |= std::uint64_t{1} << (c % 64);
  };
  auto find_all = [&](int vidx, auto&& visit) {
    auto it = std::lower_bound(loop_index_.begin(), loop_index_.begin() + n, std::pair<int, int>(vidx, -1));
    for (; it != loop_index_.begin() + n && it->first == vidx; ++it) visit(it->second);
  };
  for (int i = 0; i < n; ++i) {
    const auto vh = loop[static_cast<std::size_t>(i)];
    find_all(vh.idx(), [&](int j) { if (j != i) forbid(i, j); });  // the loop passes this vertex twice
    for (auto nb : mesh.vv_range(vh)) find_all(nb.idx(), [&](int j) { forbid(i, j); });
    // A split vertex's copies (core/vertex_split) sit at one point: an edge
    // between them would have no length.
    for (int j = i + 2; j < n; ++j)
      if (at(i) == at(j)) forbid(i, j);
  }
  auto is_forbidden = [&](int i, int k) {
    const auto c = cell(i, k);
    return (forbidden_[c / 64] >> (c % 64)) & 1u;
  };

  // Unit normal of the triangle (i, split(i,k), k) a finished cell chose, or
  // of the outside face for a loop edge; zero when there is none (degenerate).
  auto cell_normal = [&](int i, int k) -> Vec3 {
    if (k == i + 1) return outside_normal_[static_cast<std::size_t>(i)];
    const int m = split_[cell(i, k)];
    Vec3 nrm = OpenMesh::cross(at(m) - at(i), at(k) - at(i));
    const double len = nrm.norm();
    return len > 0 ? nrm / len : Vec3(0, 0, 0);
  };
  auto dihedral_cos = [](const Vec3& a, const Vec3& b) -> double {
    // A missing neighbour (zero normal) constrains nothing.
    if (b.sqrnorm() == 0) return 2.0;
    return OpenMesh::dot(a, b);
  };

  for (int i = 0; i + 1 < n; ++i) {
    min_cos_[cell(i, i + 1)] = 2.f;  // no triangle yet: no angle
    area_[cell(i, i + 1)] = 0.f;
  }
  // Liepa's recurrence: W(i,k) = min over m of W(i,m) + W(m,k) + w(i,m,k),
  // where "+" is max on the angle and sum on the area.
  // Rows bottom-up, each left to right: cells (m,k), m > i, are from earlier
  // rows; cells (i,m), m < k, from this row, whose chosen normals row_normal_
  // keeps (a third of the work is recomputing neighbour normals otherwise).
  for (int i = n - 3; i >= 0; --i) {
    row_normal_[static_cast<std::size_t>(i + 1)] = outside_normal_[static_cast<std::size_t>(i)];
    for (int k = i + 2; k < n; ++k) {
      const auto c = cell(i, k);
      const bool top = (i == 0 && k == n - 1);
      float best_cos = kInvalid, best_area = std::numeric_limits<float>::infinity();
      int best_m = -1;
      if (top || !is_forbidden(i, k)) {
        const Vec3& pi = at(i);
        const Vec3& pk = at(k);
        for (int m = i + 1; m < k; ++m) {
          const auto c1 = cell(i, m), c2 = cell(m, k);
          if (min_cos_[c1] == kInvalid || min_cos_[c2] == kInvalid) continue;
          const Vec3& pm = at(m);
          const Vec3 e1 = pm - pi, e2 = pk - pi;
          Vec3 nrm = OpenMesh::cross(e1, e2);
          const double len = nrm.norm();
          double cmin = std::min(min_cos_[c1], min_cos_[c2]);
          if (len <= 1e-9 * e1.norm() * e2.norm()) {
            cmin = std::min<double>(cmin, kDegenerate);
            nrm = Vec3(0, 0, 0);
          } else {
            nrm /= len;
            // A hole seen by the camera (at the origin) is filled facing it: a
            // triangle turned away from it folds the patch, as bad as a
            // degenerate one (still used when nothing else closes the loop).
            if (OpenMesh::dot(nrm, pi + pm + pk) > 0) cmin = std::min<double>(cmin, kDegenerate);
            cmin = std::min(cmin, dihedral_cos(nrm, row_normal_[static_cast<std::size_t>(m)]));
            cmin = std::min(cmin, dihedral_cos(nrm, cell_normal(m, k)));
            if (top) cmin = std::min(cmin, dihedral_cos(nrm, outside_normal_[static_cast<std::size_t>(n - 1)]));
          }
          const float total_area = area_[c1] + area_[c2] + static_cast<float>(0.5 * len);
          if (best_m < 0 || better(static_cast<float>(cmin), total_area, best_cos, best_area)) {
            best_cos = static_cast<float>(cmin);
            best_area = total_area;
            best_m = m;
          }
        }
      }
      min_cos_[c] = best_m < 0 ? kInvalid : best_cos;
      area_[c] = best_area;
      split_[c] = static_cast<std::uint16_t>(std::max(best_m, 0));
      row_normal_[static_cast<std::size_t>(k)] = best_m < 0 ? Vec3(0, 0, 0) : cell_normal(i, k);
    }
  }
  const auto top = cell(0, n - 1);
  if (min_cos_[top] == kInvalid)
    return fail(Errc::InvalidInput, "fill: no triangulation of the loop avoids the mesh's existing edges");
  stats.max_dihedral_deg =
      std::acos(std::clamp(static_cast<double>(min_cos_[top]), -1.0, 1.0)) * 180.0 / std::numbers::pi;

  triangles_.clear();
  stack_.clear();
  stack_.push_back({0, n - 1});
  while (!stack_.empty()) {
    const auto [i, k] = stack_.back();
    stack_.pop_back();
    if (k - i < 2) continue;
    const int m = split_[cell(i, k)];
    triangles_.push_back({i, m, k});  // i < m < k: follows the boundary halfedges' direction
    stack_.push_back({i, m});
    stack_.push_back({m, k});
  }
  return {};
}

bool HoleFiller::relax(Mesh& mesh, std::uint16_t hole_id, Mesh::EdgeHandle eh) {
  if (mesh.is_boundary(eh)) return false;
  const auto h0 = mesh.halfedge_handle(eh, 0), h1 = mesh.halfedge_handle(eh, 1);
  if (mesh.data(mesh.face_handle(h0)).hole != hole_id || mesh.data(mesh.face_handle(h1)).hole != hole_id) return false;
  const Vec3& a = mesh.point(mesh.from_vertex_handle(h0));
  const Vec3& b = mesh.point(mesh.to_vertex_handle(h0));
  const Vec3& c = mesh.point(mesh.to_vertex_handle(mesh.next_halfedge_handle(h0)));
  const Vec3& d = mesh.point(mesh.to_vertex_handle(mesh.next_halfedge_handle(h1)));
  // Delaunay criterion on the two triangles' own planes: the opposite angles
  // sum to more than pi exactly when d lies inside the circle through a, b, c.
  if (angle_at(a, b, c) + angle_at(a, b, d) <= std::numbers::pi + 1e-9) return false;
  // Copies of a split vertex (core/vertex_split) share a point: an edge
  // between them would have no length and its two faces no area.
  if (c == d) return false;
  if (!mesh.is_flip_ok(eh)) return false;
  mesh.flip(eh);
  return true;
}

void HoleFiller::refine(Mesh& mesh, std::uint16_t hole_id, const HoleFillParams& params, HoleFillStats& stats) {
  const double alpha = params.density_alpha;
  auto relax_all = [&] {
    for (int pass = 0; pass < params.relax_passes; ++pass) {
      int flips = 0;
      for (std::size_t f = 0; f < patch_.size(); ++f) {
        // Collected first: a flip re-links the face's halfedges under a circulator.
        Mesh::EdgeHandle edges[3];
        int j = 0;
        for (auto heh : mesh.fh_range(patch_[f])) edges[j++] = mesh.edge_handle(heh);
        for (auto eh : edges) flips += relax(mesh, hole_id, eh) ? 1 : 0;
      }
      if (flips == 0) break;
    }
  };
  relax_all();
  for (;;) {
    bool any = false;
    const std::size_t count = patch_.size();
    for (std::size_t f = 0; f < count && !stats.refinement_capped; ++f) {
      const auto fh = patch_[f];
      Mesh::VertexHandle v[3];
      int j = 0;
      for (auto vh : mesh.fv_range(fh)) v[j++] = vh;
      const Vec3 centroid = (mesh.point(v[0]) + mesh.point(v[1]) + mesh.point(v[2])) / 3.0;
      const double sigma_c = (sigma_of(v[0]) + sigma_of(v[1]) + sigma_of(v[2])) / 3.0;
      // Liepa §4: split when, for every corner, alpha times its distance to
      // the centroid exceeds both the centroid's and the corner's scale.
      bool split = true;
      for (auto vh : v) {
        const double d = alpha * (centroid - mesh.point(vh)).norm();
        split = split && d > sigma_c && d > sigma_of(vh);
      }
      if (!split) continue;
      if (sigma_new_.size() >= static_cast<std::size_t>(max_new_vertices_) ||
          mesh.n_faces() + 2 > static_cast<std::size_t>(max_faces_)) {
        stats.refinement_capped = true;
        break;
      }
      const auto nv = mesh.add_vertex(centroid);
      sigma_new_.push_back(static_cast<float>(sigma_c));
      mesh.split_copy(fh, nv);  // copies `hole` to the two new faces
      for (auto nf : mesh.vf_range(nv))
        if (nf != fh) patch_.push_back(nf);
      // Liepa: relax the edges of the split triangle (those opposite nv).
      Mesh::EdgeHandle outer[3];
      int j2 = 0;
      for (auto heh : mesh.voh_range(nv)) outer[j2++] = mesh.edge_handle(mesh.next_halfedge_handle(heh));
      for (auto eh : outer) relax(mesh, hole_id, eh);
      any = true;
    }
    if (!any) break;
    relax_all();
    if (stats.refinement_capped) break;
  }
}

bool HoleFiller::patch_faces_away(const Mesh& mesh) const {
  for (auto fh : patch_) {
    Vec3 p[3];
    int j = 0;
    for (auto vh : mesh.fv_range(fh)) p[j++] = mesh.point(vh);
    const Vec3 nrm = OpenMesh::cross(p[1] - p[0], p[2] - p[0]);
    if (OpenMesh::dot(nrm, p[0] + p[1] + p[2]) > 0) return true;
  }
  return false;
}

Result<void> HoleFiller::fair(Mesh& mesh, int order) {
  const int m = static_cast<int>(mesh.n_vertices() - base_vertex_);
  if (order == 0 || m == 0) return {};
  if (m > max_new_vertices_)
    return fail(Errc::Solver, "fill: fairing system of " + std::to_string(m) + " vertices exceeds its workspace");
  const auto base = static_cast<int>(base_vertex_);
  const auto cap = col_.size();
  auto unknown = [&](Mesh::VertexHandle vh) { return vh.idx() >= base; };
  std::size_t nnz = 0;
  bool overflow = false;
  std::fill(rhs_.begin(), rhs_.begin() + 3 * m, 0.0);
  std::fill(diag_.begin(), diag_.begin() + m, 0.0);
  // Graph Laplacian L = D - adjacency (uniform umbrella weights scaled by the
  // valence, which keeps the system symmetric). Order 1 solves L x = 0 on the
  // new vertices, order 2 solves L D^-1 L x = 0 (thin plate), both symmetric
  // positive definite once the loop (and for order 2 its outer ring) is fixed.
  // Rows are stored as they are produced (compressed rows; a column may
  // repeat within a row, the product sums it).
  for (int r = 0; r < m; ++r) {
    row_start_[static_cast<std::size_t>(r)] = static_cast<int>(nnz);
    const Mesh::VertexHandle vi(base + r);
    const double di = mesh.valence(vi);
    auto add = [&](Mesh::VertexHandle vk, double value) {
      if (unknown(vk)) {
        const int c = vk.idx() - base;
        if (c == r) diag_[static_cast<std::size_t>(r)] += value;
        if (nnz == cap) {
          overflow = true;
          return;
        }
        col_[nnz] = c;
        val_[nnz++] = value;
      } else {
        const Vec3& p = mesh.point(vk);
        double* b = &rhs_[3 * static_cast<std::size_t>(r)];
        b[0] -= value * p[0];
        b[1] -= value * p[1];
        b[2] -= value * p[2];
      }
    };
    if (order == 1) {
      add(vi, di);
      for (auto vj : mesh.vv_range(vi)) add(vj, -1.0);
      continue;
    }
    auto row_of_l = [&](Mesh::VertexHandle vj, double coeff) {  // coeff * (row j of L)
      add(vj, coeff * mesh.valence(vj));
      for (auto vk : mesh.vv_range(vj)) add(vk, -coeff);
    };
    row_of_l(vi, di / di);
    for (auto vj : mesh.vv_range(vi)) row_of_l(vj, -1.0 / mesh.valence(vj));
  }
  row_start_[static_cast<std::size_t>(m)] = static_cast<int>(nnz);
  if (overflow)
    return fail(Errc::Solver, "fill: fairing system of " + std::to_string(m) + " vertices has more than " +
                                  std::to_string(cap) + " entries");
  for (int r = 0; r < m; ++r)
    if (!(diag_[static_cast<std::size_t>(r)] > 0))
      return fail(Errc::Solver, "fill: fairing system of " + std::to_string(m) + " vertices is not positive definite");

  // Jacobi-preconditioned conjugate gradients on the fixed arrays, the three
  // coordinates at once, started from the refined positions. The system is
  // small (tens to a few thousand unknowns) and well enough conditioned that
  // a relative residual of 1e-12 is reached in a few hundred iterations; the
  // positions then agree with a direct factorisation to far below a
  // micrometre.
  const auto M = static_cast<std::size_t>(m);
  double* x = x_.data();
  double* res = res_.data();
  double* z = z_.data();
  double* dir = dir_.data();
  double* adir = adir_.data();
  auto multiply = [&](const double* in, double* out) {
    for (std::size_t r = 0; r < M; ++r) {
      double a0 = 0, a1 = 0, a2 = 0;
      for (int e = row_start_[r]; e < row_start_[r + 1]; ++e) {
        const double v = val_[static_cast<std::size_t>(e)];
        const double* q = in + 3 * static_cast<std::size_t>(col_[static_cast<std::size_t>(e)]);
        a0 += v * q[0];
        a1 += v * q[1];
        a2 += v * q[2];
      }
      out[3 * r] = a0;
      out[3 * r + 1] = a1;
      out[3 * r + 2] = a2;
    }
  };
  for (std::size_t r = 0; r < M; ++r) {
    const Vec3& p = prefair_[r];
    for (int c = 0; c < 3; ++c) x[3 * r + static_cast<std::size_t>(c)] = p[c];
  }
  multiply(x, adir);
  std::array<double, 3> rz{}, bnorm{}, rnorm{};
  for (std::size_t i = 0; i < 3 * M; ++i) {
    res[i] = rhs_[i] - adir[i];
    z[i] = res[i] / diag_[i / 3];
    dir[i] = z[i];
    rz[i % 3] += res[i] * z[i];
    bnorm[i % 3] += rhs_[i] * rhs_[i];
    rnorm[i % 3] += res[i] * res[i];
  }
  constexpr double kTolerance = 1e-12;
  // A column with a zero right-hand side converges to zero: measure it
  // against the size of the positions instead.
  double scale = 0;
  for (std::size_t i = 0; i < 3 * M; ++i) scale = std::max(scale, std::abs(x[i]));
  std::array<double, 3> goal{};
  for (int c = 0; c < 3; ++c) goal[c] = kTolerance * kTolerance * std::max(bnorm[c], scale * scale * 1e-6);
  auto converged = [&] { return rnorm[0] <= goal[0] && rnorm[1] <= goal[1] && rnorm[2] <= goal[2]; };
  const int max_iterations = 20 * m + 200;
  for (int it = 0; it < max_iterations && !converged(); ++it) {
    multiply(dir, adir);
    std::array<double, 3> pap{};
    for (std::size_t i = 0; i < 3 * M; ++i) pap[i % 3] += dir[i] * adir[i];
    std::array<double, 3> alpha{};
    for (int c = 0; c < 3; ++c) {
      if (rnorm[c] <= goal[c]) continue;  // this column is done: leave it
      if (!(pap[c] > 0))
        return fail(Errc::Solver, "fill: fairing system of " + std::to_string(m) + " vertices is not positive definite");
      alpha[c] = rz[c] / pap[c];
    }
    std::array<double, 3> rz_next{};
    rnorm = {};
    for (std::size_t i = 0; i < 3 * M; ++i) {
      const std::size_t c = i % 3;
      x[i] += alpha[c] * dir[i];
      res[i] -= alpha[c] * adir[i];
      z[i] = res[i] / diag_[i / 3];
      rz_next[c] += res[i] * z[i];
      rnorm[c] += res[i] * res[i];
    }
    for (std::size_t i = 0; i < 3 * M; ++i) {
      const std::size_t c = i % 3;
      if (alpha[c] == 0) continue;
      dir[i] = z[i] + rz_next[c] / rz[c] * dir[i];
    }
    for (int c = 0; c < 3; ++c)
      if (alpha[c] != 0) rz[c] = rz_next[c];
  }
  bool finite = true;
  for (std::size_t i = 0; i < 3 * M; ++i) finite = finite && std::isfinite(x[i]);
  if (!converged() || !finite)
    return fail(Errc::Solver, "fill: fairing solve failed for " + std::to_string(m) + " vertices");
  for (std::size_t r = 0; r < M; ++r)
    mesh.set_point(Mesh::VertexHandle(base + static_cast<int>(r)), Vec3(x[3 * r], x[3 * r + 1], x[3 * r + 2]));
  return {};
}

}  // namespace boothscan::core
