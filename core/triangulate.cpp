#include "core/triangulate.h"

#include <algorithm>
#include <string>

namespace boothscan::core {

namespace {

constexpr std::int32_t kNone = -1;

inline int next3(int i) { return i == 2 ? 0 : i + 1; }
inline int prev3(int i) { return i == 0 ? 2 : i - 1; }

inline bool opposite_strict(std::int64_t p, std::int64_t q) { return (p > 0 && q < 0) || (p < 0 && q > 0); }

std::string point_text(std::int32_t index, PixelPoint p) {
  return "point " + std::to_string(index) + " (" + std::to_string(p.x) + ", " + std::to_string(p.y) + ")";
}

}  // namespace

CdtCapacity cdt_capacity(const Limits& limits) {
  return {limits.max_samples + limits.max_contour_points, limits.max_contour_points};
}

ConstrainedDelaunay::ConstrainedDelaunay(const Limits& limits) : ConstrainedDelaunay(cdt_capacity(limits)) {}

ConstrainedDelaunay::ConstrainedDelaunay(const CdtCapacity& capacity) : capacity_(capacity) {
  const int n = std::max(capacity_.max_points, 3);
  capacity_.max_constraints = std::max(capacity_.max_constraints, 0);
  // Euler: at most 2n - 5 triangles and 3n - 6 edges for n points.
  max_tris_ = 2 * n;
  max_edges_ = 3 * n;
  const auto un = static_cast<std::size_t>(n);
  keys_.resize(un);
  rep_.resize(un);
  first_input_.resize(un);
  pts_.resize(un);
  vtri_.resize(un);
  hull_next_.resize(un);
  hull_prev_.resize(un);
  hull_tri_.resize(un);
  radial_.resize(un);
  hull_hash_.resize(un);  // sqrt(n) buckets are used
  tris_.resize(static_cast<std::size_t>(max_tris_));
  stack_.resize(static_cast<std::size_t>(max_tris_));
  crossing_.resize(static_cast<std::size_t>(max_edges_));
  fresh_.resize(static_cast<std::size_t>(max_edges_));
  depth_.resize(static_cast<std::size_t>(max_tris_));
  // 0-1 BFS pushes a triangle at most once per incoming edge plus once as a seed.
  deque_.resize(static_cast<std::size_t>(4 * max_tris_ + 1));
  out_.resize(static_cast<std::size_t>(max_tris_));
}

std::int32_t ConstrainedDelaunay::representative(std::int32_t input_index) const {
  if (input_index < 0 || input_index >= n_input_) return input_index;
  return first_input_[static_cast<std::size_t>(rep_[static_cast<std::size_t>(input_index)])];
}

int ConstrainedDelaunay::index_of(std::int32_t tri, std::int32_t vertex) const {
  const Tri& t = tris_[static_cast<std::size_t>(tri)];
  return t.v[0] == vertex ? 0 : (t.v[1] == vertex ? 1 : 2);
}

std::int32_t ConstrainedDelaunay::add_tri(std::int32_t a, std::int32_t b, std::int32_t c) {
  const std::int32_t id = n_tris_++;
  tris_[static_cast<std::size_t>(id)] = Tri{{a, b, c}, {kNone, kNone, kNone}, 0};
  vtri_[static_cast<std::size_t>(a)] = vtri_[static_cast<std::size_t>(b)] = vtri_[static_cast<std::size_t>(c)] = id;
  return id;
}

// Replaces the diagonal b-c of the quadrilateral (a, b, d, c) formed by
// t = (a, b, c) and its neighbour u = (d, c, b) across b-c with a-d:
// t becomes (a, b, d), u becomes (d, c, a). The caller checked convexity.
void ConstrainedDelaunay::flip(std::int32_t t, int i) {
  Tri& T = tris_[static_cast<std::size_t>(t)];
  const std::int32_t u = T.n[i];
  Tri& U = tris_[static_cast<std::size_t>(u)];
  const int j = U.n[0] == t ? 0 : (U.n[1] == t ? 1 : 2);
  const std::int32_t a = T.v[i], b = T.v[next3(i)], c = T.v[prev3(i)], d = U.v[j];
  const std::int32_t n_ab = T.n[prev3(i)], n_ca = T.n[next3(i)];
  const std::int32_t n_bd = U.n[next3(j)], n_dc = U.n[prev3(j)];
  const int c_ab = (T.c >> prev3(i)) & 1, c_ca = (T.c >> next3(i)) & 1;
  const int c_bd = (U.c >> next3(j)) & 1, c_dc = (U.c >> prev3(j)) & 1;
  T = Tri{{a, b, d}, {n_bd, u, n_ab}, static_cast<std::uint8_t>(c_bd | (c_ab << 2))};
  U = Tri{{d, c, a}, {n_ca, t, n_dc}, static_cast<std::uint8_t>(c_ca | (c_dc << 2))};
  if (n_bd != kNone) {
    Tri& N = tris_[static_cast<std::size_t>(n_bd)];
    N.n[N.n[0] == u ? 0 : (N.n[1] == u ? 1 : 2)] = t;
  } else {
    hull_tri_[static_cast<std::size_t>(b)] = t;
  }
  if (n_ca != kNone) {
    Tri& N = tris_[static_cast<std::size_t>(n_ca)];
    N.n[N.n[0] == t ? 0 : (N.n[1] == t ? 1 : 2)] = u;
  } else {
    hull_tri_[static_cast<std::size_t>(c)] = u;
  }
  if (n_ab == kNone) hull_tri_[static_cast<std::size_t>(a)] = t;
  if (n_dc == kNone) hull_tri_[static_cast<std::size_t>(d)] = u;
  vtri_[static_cast<std::size_t>(a)] = vtri_[static_cast<std::size_t>(b)] = vtri_[static_cast<std::size_t>(d)] = t;
  vtri_[static_cast<std::size_t>(c)] = u;
  ++flips_;
}

// Lawson's legalisation after inserting p: stack_[0..stack_size) holds the
// triangles incident to p whose edge opposite p may be illegal. Entries stay
// distinct and incident to p, so the stack never outgrows the triangle count.
void ConstrainedDelaunay::legalize_around(std::int32_t p, int stack_size) {
  while (stack_size > 0) {
    const std::int32_t t = stack_[static_cast<std::size_t>(--stack_size)];
    const int i = index_of(t, p);
    const Tri& T = tris_[static_cast<std::size_t>(t)];
    const std::int32_t u = T.n[i];
    if (u == kNone) continue;
    const Tri& U = tris_[static_cast<std::size_t>(u)];
    const int j = U.n[0] == t ? 0 : (U.n[1] == t ? 1 : 2);
    const auto& P = pts_;
    if (incircle(P[static_cast<std::size_t>(T.v[0])], P[static_cast<std::size_t>(T.v[1])],
                 P[static_cast<std::size_t>(T.v[2])], P[static_cast<std::size_t>(U.v[j])]) > 0) {
      flip(t, i);
      stack_[static_cast<std::size_t>(stack_size++)] = t;
      stack_[static_cast<std::size_t>(stack_size++)] = u;
    }
  }
}

// Pseudo-angle of v around the sweep centre, in [0, hash_size_): a start
// hint for the hull search only; every decision is still an exact orient2d.
int ConstrainedDelaunay::hull_bucket(std::int32_t v) const {
  const PixelPoint p = pts_[static_cast<std::size_t>(v)];
  const std::int64_t dx = 2 * std::int64_t{p.x} - centre2_x_, dy = 2 * std::int64_t{p.y} - centre2_y_;
  const std::int64_t s = (dx < 0 ? -dx : dx) + (dy < 0 ? -dy : dy);
  if (s == 0) return 0;
  const std::int64_t num = dy > 0 ? 3 * s - dx : s + dx;  // in [0, 4s]
  const auto bucket = static_cast<int>(num * hash_size_ / (4 * s));
  return bucket >= hash_size_ ? hash_size_ - 1 : bucket;
}

// Radial sweep (after Delaunator): points in order of distance from a centre.
// Each point is then outside the hull of the earlier ones (they lie in a
// closed disc it is on or outside of, and no two points coincide), so it only
// ever adds triangles on visible hull edges: no point location, no
// super-triangle. Growing outward keeps triangles round, so Lawson flips stay
// few: on the 20k-point silhouette input of the oracle test an (x, y) sweep
// made 12 flips per point, this makes 4. The hull is a linked list with an
// angular hash to find a visible edge quickly.
Result<void> ConstrainedDelaunay::triangulate_points() {
  const int n = n_unique_;
  auto at = [&](std::int32_t v) { return pts_[static_cast<std::size_t>(v)]; };
  if (n < 3) return {};
  std::int32_t min_x = kMaxPixelCoordinate, max_x = 0, min_y = kMaxPixelCoordinate, max_y = 0;
  for (int v = 0; v < n; ++v) {
    const PixelPoint p = at(v);
    min_x = std::min(min_x, p.x);
    max_x = std::max(max_x, p.x);
    min_y = std::min(min_y, p.y);
    max_y = std::max(max_y, p.y);
  }
  centre2_x_ = std::int64_t{min_x} + max_x;
  centre2_y_ = std::int64_t{min_y} + max_y;
  for (int v = 0; v < n; ++v) {
    const PixelPoint p = at(v);
    const std::int64_t dx = 2 * std::int64_t{p.x} - centre2_x_, dy = 2 * std::int64_t{p.y} - centre2_y_;
    radial_[static_cast<std::size_t>(v)] = {dx * dx + dy * dy, v};
  }
  std::sort(radial_.begin(), radial_.begin() + n, [](const RadialKey& l, const RadialKey& r) {
    return l.dist2 != r.dist2 ? l.dist2 < r.dist2 : l.v < r.v;
  });
  auto ord = [&](int s) { return radial_[static_cast<std::size_t>(s)].v; };

  int k = 2;
  while (k < n && orient2d(at(ord(0)), at(ord(1)), at(ord(k))) == 0) ++k;
  if (k == n) return {};  // all collinear: no triangle
  // The collinear run 0..k-1 in order along its line (ids are (x, y) order),
  // then the fan from the first point off it: the only triangulation.
  std::sort(radial_.begin(), radial_.begin() + k, [](const RadialKey& l, const RadialKey& r) { return l.v < r.v; });
  // Renumber vertices in insertion order: neighbours in the mesh are then
  // neighbours in memory (measured ~8% faster on the 20k-point input).
  for (int s = 0; s < n; ++s) vtri_[static_cast<std::size_t>(radial_[static_cast<std::size_t>(s)].v)] = s;
  for (int s = 0; s < n; ++s) {
    const std::int32_t old = radial_[static_cast<std::size_t>(s)].v;
    const PixelPoint p = at(old);
    keys_[static_cast<std::size_t>(s)] = (std::uint64_t(std::uint32_t(p.x)) << 32) | std::uint32_t(p.y);
    hull_next_[static_cast<std::size_t>(s)] = first_input_[static_cast<std::size_t>(old)];
  }
  for (int s = 0; s < n; ++s) {
    const std::uint64_t key = keys_[static_cast<std::size_t>(s)];
    pts_[static_cast<std::size_t>(s)] = {static_cast<std::int32_t>(key >> 32), static_cast<std::int32_t>(key & 0xffffffffu)};
    first_input_[static_cast<std::size_t>(s)] = hull_next_[static_cast<std::size_t>(s)];
    radial_[static_cast<std::size_t>(s)].v = s;
  }
  for (int i = 0; i < n_input_; ++i)
    rep_[static_cast<std::size_t>(i)] = vtri_[static_cast<std::size_t>(rep_[static_cast<std::size_t>(i)])];
  const std::int32_t apex = ord(k);
  const bool left = orient2d(at(ord(0)), at(ord(1)), at(apex)) > 0;
  for (int i = 0; i + 1 < k; ++i) {
    const std::int32_t t = left ? add_tri(ord(i), ord(i + 1), apex) : add_tri(ord(i + 1), ord(i), apex);
    if (i > 0) {
      // Shared edge (ord(i), apex) with triangle t-1.
      Tri& T = tris_[static_cast<std::size_t>(t)];
      Tri& Prev = tris_[static_cast<std::size_t>(t - 1)];
      if (left) {
        T.n[1] = t - 1;
        Prev.n[0] = t;
      } else {
        T.n[0] = t - 1;
        Prev.n[1] = t;
      }
    }
  }
  auto link = [&](std::int32_t from, std::int32_t to, std::int32_t tri) {
    hull_next_[static_cast<std::size_t>(from)] = to;
    hull_prev_[static_cast<std::size_t>(to)] = from;
    hull_tri_[static_cast<std::size_t>(from)] = tri;
  };
  if (left) {  // hull 0 -> 1 -> .. -> k-1 -> apex -> 0
    for (int i = 0; i + 1 < k; ++i) link(ord(i), ord(i + 1), i);
    link(ord(k - 1), apex, k - 2);
    link(apex, ord(0), 0);
  } else {  // hull 0 -> apex -> k-1 -> .. -> 1 -> 0
    link(ord(0), apex, 0);
    link(apex, ord(k - 1), k - 2);
    for (int i = 0; i + 1 < k; ++i) link(ord(i + 1), ord(i), i);
  }
  hash_size_ = 1;
  while (hash_size_ * hash_size_ < n) ++hash_size_;
  std::fill(hull_hash_.begin(), hull_hash_.begin() + hash_size_, kNone);
  for (int i = 0; i <= k; ++i) hull_hash_[static_cast<std::size_t>(hull_bucket(ord(i)))] = ord(i);

  for (int s = k + 1; s < n; ++s) {
    const std::int32_t p = ord(s);
    const PixelPoint pp = at(p);
    // A hull vertex near p's angle, then forward to the first visible edge.
    std::int32_t q = kNone;
    const int key = hull_bucket(p);
    for (int j = 0; j < hash_size_ && q == kNone; ++j) {
      const std::int32_t h = hull_hash_[static_cast<std::size_t>((key + j) % hash_size_)];
      if (h != kNone && hull_next_[static_cast<std::size_t>(h)] != h) q = h;
    }
    if (q == kNone)
      return fail(Errc::Internal, "triangulate: sweep lost the hull at " +
                                      point_text(first_input_[static_cast<std::size_t>(p)], pp));
    const std::int32_t q0 = q;
    while (orient2d(at(q), at(hull_next_[static_cast<std::size_t>(q)]), pp) >= 0) {
      q = hull_next_[static_cast<std::size_t>(q)];
      if (q == q0)
        return fail(Errc::Internal, "triangulate: sweep found no hull edge visible from " +
                                        point_text(first_input_[static_cast<std::size_t>(p)], pp));
    }
    std::int32_t end = q;
    while (orient2d(at(end), at(hull_next_[static_cast<std::size_t>(end)]), pp) < 0)
      end = hull_next_[static_cast<std::size_t>(end)];
    std::int32_t start = q;
    while (orient2d(at(hull_prev_[static_cast<std::size_t>(start)]), at(start), pp) < 0)
      start = hull_prev_[static_cast<std::size_t>(start)];
    int stack_size = 0;
    std::int32_t prev_t = kNone;
    for (std::int32_t v = start; v != end;) {
      const std::int32_t w = hull_next_[static_cast<std::size_t>(v)];
      const std::int32_t t = add_tri(p, w, v);
      // Edge w-v (opposite p) is the old hull edge v->w.
      const std::int32_t old = hull_tri_[static_cast<std::size_t>(v)];
      Tri& O = tris_[static_cast<std::size_t>(old)];
      const int oi = prev3(index_of(old, v));  // old has v->w; opposite vertex precedes v
      O.n[oi] = t;
      Tri& T = tris_[static_cast<std::size_t>(t)];
      T.n[0] = old;
      if (prev_t != kNone) {
        T.n[1] = prev_t;  // edge v-p
        tris_[static_cast<std::size_t>(prev_t)].n[2] = t;
        hull_next_[static_cast<std::size_t>(v)] = v;  // v left the hull
      } else {
        hull_tri_[static_cast<std::size_t>(start)] = t;  // edge start->p
      }
      stack_[static_cast<std::size_t>(stack_size++)] = t;
      prev_t = t;
      v = w;
    }
    hull_tri_[static_cast<std::size_t>(p)] = prev_t;  // edge p->end
    vtri_[static_cast<std::size_t>(p)] = prev_t;
    hull_next_[static_cast<std::size_t>(start)] = p;
    hull_prev_[static_cast<std::size_t>(p)] = start;
    hull_next_[static_cast<std::size_t>(p)] = end;
    hull_prev_[static_cast<std::size_t>(end)] = p;
    hull_hash_[static_cast<std::size_t>(hull_bucket(p))] = p;
    hull_hash_[static_cast<std::size_t>(hull_bucket(start))] = start;
    legalize_around(p, stack_size);
  }
  return {};
}

// Finds a triangle holding edge a-b (either direction) by circulating around
// a; `index` is the edge's index in it (the vertex opposite).
bool ConstrainedDelaunay::find_edge(std::int32_t a, std::int32_t b, std::int32_t& tri, int& index) const {
  const std::int32_t t0 = vtri_[static_cast<std::size_t>(a)];
  std::int32_t t = t0;
  int guard = n_tris_;
  do {
    const int k = index_of(t, a);
    const Tri& T = tris_[static_cast<std::size_t>(t)];
    if (T.v[next3(k)] == b) {
      tri = t;
      index = prev3(k);
      return true;
    }
    if (T.v[prev3(k)] == b) {
      tri = t;
      index = next3(k);
      return true;
    }
    t = T.n[next3(k)];
  } while (t != kNone && t != t0 && --guard > 0);
  if (t == kNone) {
    t = tris_[static_cast<std::size_t>(t0)].n[prev3(index_of(t0, a))];
    while (t != kNone && --guard > 0) {
      const int k = index_of(t, a);
      const Tri& T = tris_[static_cast<std::size_t>(t)];
      if (T.v[next3(k)] == b) {
        tri = t;
        index = prev3(k);
        return true;
      }
      if (T.v[prev3(k)] == b) {
        tri = t;
        index = next3(k);
        return true;
      }
      t = T.n[prev3(k)];
    }
  }
  return false;
}

void ConstrainedDelaunay::mark_constraint(std::int32_t tri, int index) {
  Tri& T = tris_[static_cast<std::size_t>(tri)];
  T.c = static_cast<std::uint8_t>(T.c | (1u << index));
  const std::int32_t u = T.n[index];
  if (u == kNone) return;
  Tri& U = tris_[static_cast<std::size_t>(u)];
  const int j = U.n[0] == tri ? 0 : (U.n[1] == tri ? 1 : 2);
  U.c = static_cast<std::uint8_t>(U.c | (1u << j));
}

Error ConstrainedDelaunay::point_on_constraint(std::int32_t vertex, std::int32_t a, std::int32_t b,
                                               int constraint_index) const {
  const auto fi = [&](std::int32_t v) { return first_input_[static_cast<std::size_t>(v)]; };
  return Error{Errc::InvalidInput,
               "triangulate: " + point_text(fi(vertex), pts_[static_cast<std::size_t>(vertex)]) +
                   " lies inside constraint " + std::to_string(constraint_index) + " (points " +
                   std::to_string(fi(a)) + "-" + std::to_string(fi(b)) +
                   "); constraint edges may meet points only at their ends"};
}

Result<void> ConstrainedDelaunay::check_collinear_constraint(std::int32_t a, std::int32_t b,
                                                             int constraint_index) const {
  // All points on one line, sorted along it: only neighbours in that order
  // can be joined without passing through a point.
  const std::int32_t lo = std::min(a, b), hi = std::max(a, b);
  if (hi - lo > 1) return std::unexpected(point_on_constraint(lo + 1, a, b, constraint_index));
  return {};
}

// Sloan (1993): collect the edges crossing a-b, flip each one whose
// quadrilateral is strictly convex until none crosses, then restore the
// Delaunay property on the new edges by flips (the constraint stays fixed).
Result<void> ConstrainedDelaunay::insert_constraint(std::int32_t a, std::int32_t b, int constraint_index,
                                                    CdtStats& stats) {
  std::int32_t tri;
  int index;
  if (find_edge(a, b, tri, index)) {
    if (((tris_[static_cast<std::size_t>(tri)].c >> index) & 1) == 0) {
      mark_constraint(tri, index);
      ++stats.constraints_inserted;
      ++stats.constraints_already_present;
    }
    return {};
  }
  const auto& P = pts_;
  auto at = [&](std::int32_t v) { return P[static_cast<std::size_t>(v)]; };
  const PixelPoint pa = at(a), pb = at(b);
  auto on_segment_ray = [&](std::int32_t v) {
    const PixelPoint pv = at(v);
    return orient2d(pa, pb, pv) == 0 &&
           std::int64_t{pv.x - pa.x} * (pb.x - pa.x) + std::int64_t{pv.y - pa.y} * (pb.y - pa.y) > 0;
  };

  // First crossed edge: the wedge at a that a->b enters (c right, d left).
  std::int32_t t = kNone, c = kNone, d = kNone;
  {
    const std::int32_t t0 = vtri_[static_cast<std::size_t>(a)];
    std::int32_t s = t0;
    bool backward = false;
    int guard = n_tris_ + 1;
    while (s != kNone && --guard > 0) {
      const int k = index_of(s, a);
      const Tri& S = tris_[static_cast<std::size_t>(s)];
      const std::int32_t sc = S.v[next3(k)], sd = S.v[prev3(k)];
      // A triangulation edge holds no point inside, so a point on ray a->b
      // before reaching b lies inside the constraint.
      if (on_segment_ray(sc)) return std::unexpected(point_on_constraint(sc, a, b, constraint_index));
      if (on_segment_ray(sd)) return std::unexpected(point_on_constraint(sd, a, b, constraint_index));
      if (orient2d(pa, pb, at(sc)) < 0 && orient2d(pa, pb, at(sd)) > 0) {
        t = s;
        c = sc;
        d = sd;
        break;
      }
      s = backward ? S.n[prev3(k)] : S.n[next3(k)];
      if (!backward && s == t0) break;
      if (!backward && s == kNone) {
        backward = true;
        s = tris_[static_cast<std::size_t>(t0)].n[prev3(index_of(t0, a))];
      }
    }
  }
  if (t == kNone)
    return fail(Errc::Internal, "triangulate: constraint " + std::to_string(constraint_index) +
                                    " leaves the triangulation at its first point");

  // Walk along a->b through the crossed triangles.
  int n_cross = 0;
  for (;;) {
    const Tri& T = tris_[static_cast<std::size_t>(t)];
    const int i = (T.v[0] != c && T.v[0] != d) ? 0 : ((T.v[1] != c && T.v[1] != d) ? 1 : 2);
    if ((T.c >> i) & 1) {
      const auto fi = [&](std::int32_t v) { return std::to_string(first_input_[static_cast<std::size_t>(v)]); };
      return fail(Errc::InvalidInput, "triangulate: constraint " + std::to_string(constraint_index) +
                                          " (points " + fi(a) + "-" + fi(b) +
                                          ") crosses the constraint edge between points " + fi(c) + " and " +
                                          fi(d) + "; constraint edges may meet only at shared ends");
    }
    if (n_cross == max_edges_)
      return fail(Errc::Internal, "triangulate: constraint " + std::to_string(constraint_index) +
                                      " crosses more edges than the triangulation holds");
    crossing_[static_cast<std::size_t>(n_cross++)] = {c, d};
    const std::int32_t u = T.n[i];
    if (u == kNone)
      return fail(Errc::Internal, "triangulate: constraint " + std::to_string(constraint_index) +
                                      " walked out of the hull");
    const Tri& U = tris_[static_cast<std::size_t>(u)];
    const int j = U.n[0] == t ? 0 : (U.n[1] == t ? 1 : 2);
    const std::int32_t e = U.v[j];
    if (e == b) break;
    const std::int64_t o = orient2d(pa, pb, at(e));
    if (o == 0) return std::unexpected(point_on_constraint(e, a, b, constraint_index));
    (o < 0 ? c : d) = e;
    t = u;
  }

  // Flip crossing edges; an edge in a non-convex quadrilateral waits its turn.
  // crossing_ is a ring: each pop pushes at most one edge back.
  int head = 0, count = n_cross, n_fresh = 0;
  long long budget = 16LL * n_cross * n_cross + 64;
  while (count > 0) {
    if (--budget < 0)
      return fail(Errc::Internal, "triangulate: constraint " + std::to_string(constraint_index) +
                                      " did not settle (flip budget exhausted)");
    const VertexPair e = crossing_[static_cast<std::size_t>(head)];
    head = head + 1 == n_cross ? 0 : head + 1;
    --count;
    if (!find_edge(e.a, e.b, tri, index))
      return fail(Errc::Internal, "triangulate: lost a crossing edge of constraint " +
                                      std::to_string(constraint_index));
    const Tri& T = tris_[static_cast<std::size_t>(tri)];
    const std::int32_t u = T.n[index];
    const Tri& U = tris_[static_cast<std::size_t>(u)];
    const std::int32_t x = T.v[index];
    const std::int32_t y = U.v[U.n[0] == tri ? 0 : (U.n[1] == tri ? 1 : 2)];
    const int tail = (head + count) % n_cross;
    if (!opposite_strict(orient2d(at(x), at(y), at(e.a)), orient2d(at(x), at(y), at(e.b)))) {
      crossing_[static_cast<std::size_t>(tail)] = e;
      ++count;
      continue;
    }
    flip(tri, index);
    const bool crosses = opposite_strict(orient2d(pa, pb, at(x)), orient2d(pa, pb, at(y))) &&
                         opposite_strict(orient2d(at(x), at(y), pa), orient2d(at(x), at(y), pb));
    if (crosses) {
      crossing_[static_cast<std::size_t>(tail)] = {x, y};
      ++count;
    } else {
      fresh_[static_cast<std::size_t>(n_fresh++)] = {x, y};
    }
  }
  if (!find_edge(a, b, tri, index))
    return fail(Errc::Internal, "triangulate: constraint " + std::to_string(constraint_index) +
                                    " missing after its crossing edges were flipped");
  mark_constraint(tri, index);
  ++stats.constraints_inserted;

  // Restore the Delaunay property on the new edges (other than a-b).
  for (int pass = 0, swapped = 1; swapped; ++pass) {
    if (pass > n_fresh + 8)
      return fail(Errc::Internal, "triangulate: constraint " + std::to_string(constraint_index) +
                                      " did not settle (Delaunay restoration)");
    swapped = 0;
    for (int f = 0; f < n_fresh; ++f) {
      const VertexPair e = fresh_[static_cast<std::size_t>(f)];
      if ((e.a == a && e.b == b) || (e.a == b && e.b == a)) continue;
      if (!find_edge(e.a, e.b, tri, index)) continue;
      const Tri& T = tris_[static_cast<std::size_t>(tri)];
      const std::int32_t u = T.n[index];
      if (u == kNone || ((T.c >> index) & 1)) continue;
      const Tri& U = tris_[static_cast<std::size_t>(u)];
      const std::int32_t x = T.v[index];
      const std::int32_t y = U.v[U.n[0] == tri ? 0 : (U.n[1] == tri ? 1 : 2)];
      if (incircle(at(T.v[0]), at(T.v[1]), at(T.v[2]), at(y)) <= 0) continue;
      if (!opposite_strict(orient2d(at(x), at(y), at(e.a)), orient2d(at(x), at(y), at(e.b)))) continue;
      flip(tri, index);
      fresh_[static_cast<std::size_t>(f)] = {x, y};
      swapped = 1;
    }
  }
  return {};
}

Result<CdtStats> ConstrainedDelaunay::build(std::span<const PixelPoint> points,
                                            std::span<const ConstraintEdge> constraints) {
  n_input_ = n_unique_ = n_tris_ = n_out_ = flips_ = 0;
  interior_kept_ = false;
  CdtStats stats;
  if (points.size() > static_cast<std::size_t>(capacity_.max_points))
    return fail(Errc::LimitExceeded, "triangulate: " + std::to_string(points.size()) +
                                         " points exceed core.limits.max_samples + "
                                         "core.limits.max_contour_points = " +
                                         std::to_string(capacity_.max_points));
  if (constraints.size() > static_cast<std::size_t>(capacity_.max_constraints))
    return fail(Errc::LimitExceeded, "triangulate: " + std::to_string(constraints.size()) +
                                         " constraint edges exceed core.limits.max_contour_points = " +
                                         std::to_string(capacity_.max_constraints));
  const int n = static_cast<int>(points.size());
  for (int i = 0; i < n; ++i) {
    const PixelPoint p = points[static_cast<std::size_t>(i)];
    if (p.x < 0 || p.y < 0 || p.x > kMaxPixelCoordinate || p.y > kMaxPixelCoordinate)
      return fail(Errc::InvalidInput, "triangulate: " + point_text(i, p) + " outside 0.." +
                                          std::to_string(kMaxPixelCoordinate));
    // 16 + 16 + 31 bits: sorting the keys sorts by (x, y), ties by index.
    keys_[static_cast<std::size_t>(i)] = (std::uint64_t(std::uint32_t(p.x)) << 47) |
                                         (std::uint64_t(std::uint32_t(p.y)) << 31) | std::uint64_t(i);
  }
  for (std::size_t k = 0; k < constraints.size(); ++k) {
    const ConstraintEdge e = constraints[k];
    if (e.a < 0 || e.a >= n || e.b < 0 || e.b >= n)
      return fail(Errc::InvalidInput, "triangulate: constraint " + std::to_string(k) + " (" +
                                          std::to_string(e.a) + ", " + std::to_string(e.b) +
                                          ") names a point outside 0.." + std::to_string(n - 1));
  }
  std::sort(keys_.begin(), keys_.begin() + n);
  n_input_ = n;
  for (int k = 0; k < n; ++k) {
    const std::uint64_t key = keys_[static_cast<std::size_t>(k)];
    const auto idx = static_cast<std::int32_t>(key & 0x7fffffffu);
    const PixelPoint p = points[static_cast<std::size_t>(idx)];
    if (n_unique_ > 0 && pts_[static_cast<std::size_t>(n_unique_ - 1)] == p) {
      rep_[static_cast<std::size_t>(idx)] = n_unique_ - 1;
      ++stats.duplicate_points;
      continue;
    }
    pts_[static_cast<std::size_t>(n_unique_)] = p;
    first_input_[static_cast<std::size_t>(n_unique_)] = idx;
    rep_[static_cast<std::size_t>(idx)] = n_unique_;
    ++n_unique_;
  }
  stats.unique_points = n_unique_;

  auto failed = [&](Error error) {
    n_tris_ = n_out_ = 0;
    return std::unexpected(std::move(error));
  };
  if (auto r = triangulate_points(); !r) return failed(std::move(r.error()));
  for (std::size_t k = 0; k < constraints.size(); ++k) {
    const std::int32_t a = rep_[static_cast<std::size_t>(constraints[k].a)];
    const std::int32_t b = rep_[static_cast<std::size_t>(constraints[k].b)];
    if (a == b) continue;
    const auto r = n_tris_ == 0 ? check_collinear_constraint(a, b, static_cast<int>(k))
                                : insert_constraint(a, b, static_cast<int>(k), stats);
    if (!r) return failed(std::move(r.error()));
    if (n_tris_ == 0) ++stats.constraints_inserted;
  }
  stats.flips = flips_;
  write_output();
  return stats;
}

void ConstrainedDelaunay::write_output() {
  // Internal order (a, b, c) turns clockwise on screen; emit (a, c, b). Output
  // edge (a, c) is internal edge 1, (c, b) is 0, (b, a) is 2.
  for (int t = 0; t < n_tris_; ++t) {
    const Tri& T = tris_[static_cast<std::size_t>(t)];
    CdtTriangle& o = out_[static_cast<std::size_t>(t)];
    o.v[0] = first_input_[static_cast<std::size_t>(T.v[0])];
    o.v[1] = first_input_[static_cast<std::size_t>(T.v[2])];
    o.v[2] = first_input_[static_cast<std::size_t>(T.v[1])];
    o.constrained = static_cast<std::uint8_t>(((T.c >> 1) & 1) | ((T.c & 1) << 1) | (T.c & 4));
  }
  n_out_ = n_tris_;
}

// Nesting depth by 0-1 BFS: crossing a constraint edge costs 1, any other
// edge 0, entering from outside the hull costs 1 through a constraint hull
// edge and 0 otherwise. Taking the minimum makes the result independent of
// the visiting order even for open constraint chains.
int ConstrainedDelaunay::keep_interior() {
  if (interior_kept_) return n_out_;
  interior_kept_ = true;
  constexpr std::int32_t kUnreached = 1 << 30;
  const int cap = 4 * max_tris_ + 1;
  int head = 0, tail = 0;
  auto push_front = [&](std::int32_t t) {
    head = head == 0 ? cap - 1 : head - 1;
    deque_[static_cast<std::size_t>(head)] = t;
  };
  auto push_back = [&](std::int32_t t) {
    deque_[static_cast<std::size_t>(tail)] = t;
    tail = tail + 1 == cap ? 0 : tail + 1;
  };
  for (int t = 0; t < n_tris_; ++t) depth_[static_cast<std::size_t>(t)] = kUnreached;
  for (int t = 0; t < n_tris_; ++t) {
    const Tri& T = tris_[static_cast<std::size_t>(t)];
    for (int i = 0; i < 3; ++i) {
      if (T.n[i] != kNone) continue;
      const std::int32_t w = (T.c >> i) & 1;
      if (w < depth_[static_cast<std::size_t>(t)]) {
        depth_[static_cast<std::size_t>(t)] = w;
        w == 0 ? push_front(t) : push_back(t);
      }
    }
  }
  while (head != tail) {
    const std::int32_t t = deque_[static_cast<std::size_t>(head)];
    head = head + 1 == cap ? 0 : head + 1;
    const Tri& T = tris_[static_cast<std::size_t>(t)];
    const std::int32_t dt = depth_[static_cast<std::size_t>(t)];
    for (int i = 0; i < 3; ++i) {
      const std::int32_t u = T.n[i];
      if (u == kNone) continue;
      const std::int32_t w = (T.c >> i) & 1;
      if (dt + w < depth_[static_cast<std::size_t>(u)]) {
        depth_[static_cast<std::size_t>(u)] = dt + w;
        w == 0 ? push_front(u) : push_back(u);
      }
    }
  }
  int kept = 0;
  for (int t = 0; t < n_out_; ++t) {
    if ((depth_[static_cast<std::size_t>(t)] & 1) == 0) continue;
    out_[static_cast<std::size_t>(kept++)] = out_[static_cast<std::size_t>(t)];
  }
  n_out_ = kept;
  return kept;
}

}  // namespace boothscan::core
