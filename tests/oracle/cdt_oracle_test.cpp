// CGAL oracle for core/triangulate: on thousands of random and grid-degenerate
// point sets with random non-crossing constraints, our CDT has as many
// triangles as CGAL's Constrained_Delaunay_triangulation_2, holds every
// constraint edge, and every other edge is locally Delaunay (exact in-circle).
// On random simple polygons with holes, the interior we keep equals CGAL's
// faces whose centroid is inside by the even-odd rule. The file also proves
// that build() allocates nothing (a counting global operator new) and prints
// the time for a silhouette-sized input. CGAL is used here only.
#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <map>
#include <new>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "core/triangulate.h"

// ------------------------------------------------ allocation counting
namespace {
long g_allocations = 0;
}  // namespace

void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace boothscan::core {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Tds = CGAL::Triangulation_data_structure_2<CGAL::Triangulation_vertex_base_2<K>,
                                                 CGAL::Constrained_triangulation_face_base_2<K>>;
// No_constraint_intersection_tag: CGAL throws if our generator ever produced
// crossing constraints or a point inside one.
using Cgal = CGAL::Constrained_Delaunay_triangulation_2<K, Tds, CGAL::No_constraint_intersection_tag>;

using Edge = std::pair<std::int32_t, std::int32_t>;
Edge undirected(std::int32_t a, std::int32_t b) { return a < b ? Edge{a, b} : Edge{b, a}; }

bool strictly_opposite(std::int64_t p, std::int64_t q) { return (p > 0 && q < 0) || (p < 0 && q > 0); }

bool on_closed_segment(PixelPoint a, PixelPoint b, PixelPoint q) {
  return orient2d(a, b, q) == 0 && std::min(a.x, b.x) <= q.x && q.x <= std::max(a.x, b.x) &&
         std::min(a.y, b.y) <= q.y && q.y <= std::max(a.y, b.y);
}

bool segments_cross(PixelPoint a, PixelPoint b, PixelPoint c, PixelPoint d) {
  return strictly_opposite(orient2d(a, b, c), orient2d(a, b, d)) &&
         strictly_opposite(orient2d(c, d, a), orient2d(c, d, b));
}

struct Case {
  std::vector<PixelPoint> pts;
  std::vector<ConstraintEdge> cons;
};

// Random segments kept when they cross no earlier one and hold no point.
void add_random_constraints(Case& c, int tries, std::mt19937& rng) {
  std::uniform_int_distribution<int> pick(0, static_cast<int>(c.pts.size()) - 1);
  for (int k = 0; k < tries; ++k) {
    const int a = pick(rng), b = pick(rng);
    const PixelPoint pa = c.pts[a], pb = c.pts[b];
    if (pa == pb) continue;
    bool ok = true;
    for (const PixelPoint& q : c.pts)
      if (!(q == pa) && !(q == pb) && on_closed_segment(pa, pb, q)) {
        ok = false;
        break;
      }
    for (std::size_t i = 0; ok && i < c.cons.size(); ++i)
      ok = !segments_cross(pa, pb, c.pts[c.cons[i].a], c.pts[c.cons[i].b]);
    if (ok) c.cons.push_back({a, b});
  }
}

struct Summary {
  int cases = 0;
  long triangles = 0;
  long constraints = 0;
  long interior = 0;
};

// Our CDT against CGAL's: same triangle count, every constraint present, every
// other edge locally Delaunay. Returns our triangle count through `ours`.
::testing::AssertionResult matches_cgal(const Case& c, ConstrainedDelaunay& cdt, Summary& sum) {
  auto r = cdt.build(c.pts, c.cons);
  if (!r) return ::testing::AssertionFailure() << "build failed: " << r.error().message;
  Cgal ref;
  std::vector<Cgal::Vertex_handle> vh(c.pts.size());
  try {
    for (std::size_t i = 0; i < c.pts.size(); ++i) vh[i] = ref.insert(K::Point_2(c.pts[i].x, c.pts[i].y));
    // CGAL counts a constraint given twice as an intersection: insert each once.
    std::set<std::pair<Cgal::Vertex_handle, Cgal::Vertex_handle>> inserted;
    for (const ConstraintEdge& e : c.cons)
      if (vh[e.a] != vh[e.b] && inserted.insert(std::minmax(vh[e.a], vh[e.b])).second)
        ref.insert_constraint(vh[e.a], vh[e.b]);
  } catch (const std::exception& ex) {
    return ::testing::AssertionFailure() << "CGAL refused the input: " << ex.what();
  }
  const auto tris = cdt.triangles();
  if (tris.size() != ref.number_of_faces())
    return ::testing::AssertionFailure() << "CGAL has " << ref.number_of_faces() << " triangles, we have "
                                         << tris.size() << " (" << c.pts.size() << " points, " << c.cons.size()
                                         << " constraints)";
  std::map<Edge, int> directed;
  std::set<Edge> flagged;
  for (std::size_t t = 0; t < tris.size(); ++t) {
    const CdtTriangle& tr = tris[t];
    if (orient2d(c.pts[tr.v[0]], c.pts[tr.v[1]], c.pts[tr.v[2]]) >= 0)
      return ::testing::AssertionFailure() << "triangle " << t << " not counter-clockwise on screen";
    for (int i = 0; i < 3; ++i) {
      if (!directed.emplace(Edge{tr.v[i], tr.v[(i + 1) % 3]}, static_cast<int>(t)).second)
        return ::testing::AssertionFailure() << "a directed edge is in two triangles";
      if ((tr.constrained >> i) & 1) flagged.insert(undirected(tr.v[i], tr.v[(i + 1) % 3]));
    }
  }
  std::set<Edge> constraint_set;
  for (const ConstraintEdge& e : c.cons) {
    const std::int32_t a = cdt.representative(e.a), b = cdt.representative(e.b);
    if (a == b) continue;
    constraint_set.insert(undirected(a, b));
    if (!tris.empty() && !directed.count({a, b}) && !directed.count({b, a}))
      return ::testing::AssertionFailure() << "constraint " << a << "-" << b << " is not an edge";
  }
  if (tris.size() > 0 && flagged != constraint_set)
    return ::testing::AssertionFailure() << flagged.size() << " edges flagged, " << constraint_set.size()
                                         << " distinct constraints";
  for (const auto& [e, t] : directed) {
    const auto twin = directed.find({e.second, e.first});
    if (twin == directed.end() || constraint_set.count(undirected(e.first, e.second))) continue;
    const CdtTriangle& tr = tris[static_cast<std::size_t>(t)];
    const CdtTriangle& other = tris[static_cast<std::size_t>(twin->second)];
    const std::int32_t d = other.v[0] + other.v[1] + other.v[2] - e.first - e.second;
    if (incircle(c.pts[tr.v[0]], c.pts[tr.v[2]], c.pts[tr.v[1]], c.pts[d]) > 0)
      return ::testing::AssertionFailure() << "edge " << e.first << "-" << e.second << " not locally Delaunay";
  }
  ++sum.cases;
  sum.triangles += static_cast<long>(tris.size());
  sum.constraints += static_cast<long>(constraint_set.size());
  return ::testing::AssertionSuccess();
}

TEST(CdtOracle, RandomPointsWithRandomConstraintsMatchCgal) {
  ConstrainedDelaunay cdt(CdtCapacity{1024, 256});
  std::mt19937 rng(2024);
  Summary sum;
  for (int k = 0; k < 2000; ++k) {
    Case c;
    const int n = 3 + static_cast<int>(rng() % 250);
    // Wide spans are generic; narrow ones give duplicates, collinear and
    // cocircular ties.
    const int span = k % 3 == 0 ? 4095 : (k % 3 == 1 ? 100 : 12);
    std::uniform_int_distribution<int> coord(0, span);
    for (int i = 0; i < n; ++i) c.pts.push_back({coord(rng), coord(rng)});
    add_random_constraints(c, n / 3, rng);
    ASSERT_TRUE(matches_cgal(c, cdt, sum)) << "case " << k;
  }
  std::printf("random: %d cases, %ld triangles, %ld constraints, all equal to CGAL\n", sum.cases, sum.triangles,
              sum.constraints);
}

TEST(CdtOracle, GridDegeneratePointSetsMatchCgal) {
  ConstrainedDelaunay cdt(CdtCapacity{1024, 256});
  std::mt19937 rng(77);
  Summary sum;
  for (int k = 0; k < 1500; ++k) {
    Case c;
    const int w = 2 + static_cast<int>(rng() % 20), h = 1 + static_cast<int>(rng() % 20);
    const int step = 1 + static_cast<int>(rng() % 8);
    const int keep_percent = 30 + static_cast<int>(rng() % 71);  // sparse grids leave co-circular gaps
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        if (static_cast<int>(rng() % 100) < keep_percent) c.pts.push_back({50 + step * x, 70 + step * y});
    if (c.pts.size() < 2) continue;
    std::shuffle(c.pts.begin(), c.pts.end(), rng);
    add_random_constraints(c, static_cast<int>(c.pts.size()) / 2, rng);
    ASSERT_TRUE(matches_cgal(c, cdt, sum)) << "case " << k << " grid " << w << "x" << h;
  }
  std::printf("grid: %d cases, %ld triangles, %ld constraints, all equal to CGAL\n", sum.cases, sum.triangles,
              sum.constraints);
}

// A random star-shaped loop around (cx, cy) with radii in [r_min, r_max].
void add_star_loop(Case& c, int cx, int cy, int r_min, int r_max, int vertices, std::mt19937& rng) {
  std::vector<double> angles(static_cast<std::size_t>(vertices));
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (double& a : angles) a = 2.0 * M_PI * unit(rng);
  std::sort(angles.begin(), angles.end());
  const int first = static_cast<int>(c.pts.size());
  for (double a : angles) {
    const double r = r_min + (r_max - r_min) * unit(rng);
    c.pts.push_back({cx + static_cast<int>(std::lround(r * std::cos(a))),
                     cy + static_cast<int>(std::lround(r * std::sin(a)))});
  }
  const int last = static_cast<int>(c.pts.size());
  for (int i = first; i < last; ++i) c.cons.push_back({i, i + 1 == last ? first : i + 1});
}

// Even-odd rule for 3 * q against every constraint segment (scaled by 3), so
// a triangle centroid is tested exactly.
bool inside_even_odd(const Case& c, std::int64_t qx3, std::int64_t qy3) {
  bool inside = false;
  for (const ConstraintEdge& e : c.cons) {
    const std::int64_t ax = 3 * c.pts[e.a].x, ay = 3 * c.pts[e.a].y;
    const std::int64_t bx = 3 * c.pts[e.b].x, by = 3 * c.pts[e.b].y;
    if ((ay > qy3) == (by > qy3)) continue;
    // x of the crossing > qx3  <=>  (qx3 - ax)(by - ay) < (qy3 - ay)(bx - ax), sign-adjusted.
    const std::int64_t lhs = (qx3 - ax) * (by - ay), rhs = (qy3 - ay) * (bx - ax);
    if (by > ay ? lhs < rhs : lhs > rhs) inside = !inside;
  }
  return inside;
}

// Star polygons can self-touch after rounding; keep only valid inputs.
bool valid_polygons(const Case& c) {
  for (std::size_t i = 0; i < c.cons.size(); ++i) {
    const PixelPoint a = c.pts[c.cons[i].a], b = c.pts[c.cons[i].b];
    if (a == b) return false;
    for (std::size_t k = 0; k < c.pts.size(); ++k)
      if (static_cast<int>(k) != c.cons[i].a && static_cast<int>(k) != c.cons[i].b &&
          on_closed_segment(a, b, c.pts[k]))
        return false;
    for (std::size_t j = i + 1; j < c.cons.size(); ++j)
      if (segments_cross(a, b, c.pts[c.cons[j].a], c.pts[c.cons[j].b])) return false;
  }
  return true;
}

TEST(CdtOracle, PolygonsWithHolesKeepTheEvenOddInteriorLikeCgal) {
  ConstrainedDelaunay cdt(CdtCapacity{1024, 256});
  std::mt19937 rng(5);
  Summary sum;
  int attempts = 0;
  while (sum.cases < 600 && attempts < 5000) {
    ++attempts;
    Case c;
    const int R = 40 + static_cast<int>(rng() % 400);
    add_star_loop(c, 600, 600, R / 2, R, 5 + static_cast<int>(rng() % 40), rng);  // outer contour
    add_star_loop(c, 600, 600, R / 10, R / 3, 3 + static_cast<int>(rng() % 15), rng);  // hole (arm gap)
    if (rng() % 2) add_star_loop(c, 600 + 2 * R + 50, 600, R / 4, R / 2, 4 + static_cast<int>(rng() % 10), rng);
    std::uniform_int_distribution<int> ux(600 - R, 600 + 3 * R), uy(600 - R, 600 + R);
    const int samples = static_cast<int>(rng() % 150);
    for (int i = 0; i < samples; ++i) c.pts.push_back({ux(rng), uy(rng)});
    if (!valid_polygons(c)) continue;
    ASSERT_TRUE(matches_cgal(c, cdt, sum)) << "polygon case " << sum.cases;
    const int kept = cdt.keep_interior();
    for (const CdtTriangle& t : cdt.triangles()) {
      const auto& p = c.pts;
      ASSERT_TRUE(inside_even_odd(c, p[t.v[0]].x + p[t.v[1]].x + p[t.v[2]].x, p[t.v[0]].y + p[t.v[1]].y + p[t.v[2]].y))
          << "kept a triangle outside the polygons (case " << sum.cases << ")";
    }
    Cgal ref;
    std::vector<Cgal::Vertex_handle> vh(c.pts.size());
    for (std::size_t i = 0; i < c.pts.size(); ++i) vh[i] = ref.insert(K::Point_2(c.pts[i].x, c.pts[i].y));
    for (const ConstraintEdge& e : c.cons) ref.insert_constraint(vh[e.a], vh[e.b]);
    int cgal_inside = 0;
    for (auto f : ref.finite_face_handles()) {
      std::int64_t x3 = 0, y3 = 0;
      for (int i = 0; i < 3; ++i) {
        x3 += static_cast<std::int64_t>(f->vertex(i)->point().x());
        y3 += static_cast<std::int64_t>(f->vertex(i)->point().y());
      }
      cgal_inside += inside_even_odd(c, x3, y3);
    }
    ASSERT_EQ(kept, cgal_inside) << "interior triangles: CGAL (even-odd) vs ours, case " << sum.cases;
    sum.interior += kept;
  }
  ASSERT_GE(sum.cases, 300) << "too few valid polygons generated (" << attempts << " attempts)";
  std::printf("polygons: %d cases (%d attempts), %ld triangles, %ld interior, all equal to CGAL\n", sum.cases,
              attempts, sum.triangles, sum.interior);
}

double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

// A silhouette-sized input: ~18k samples inside a 1500-point outer contour
// with a 500-point hole, i.e. ~20k points and 2k constraint edges.
Case silhouette_case() {
  Case c;
  std::mt19937 rng(99);
  const int cx = 640, cy = 360;
  auto loop = [&](int vertices, double rx, double ry, double wobble) {
    const int first = static_cast<int>(c.pts.size());
    for (int i = 0; i < vertices; ++i) {
      const double a = 2.0 * M_PI * i / vertices;
      const double r = 1.0 + wobble * std::sin(7 * a);
      c.pts.push_back({cx + static_cast<int>(std::lround(rx * r * std::cos(a))),
                       cy + static_cast<int>(std::lround(ry * r * std::sin(a)))});
    }
    const int last = static_cast<int>(c.pts.size());
    for (int i = first; i < last; ++i) c.cons.push_back({i, i + 1 == last ? first : i + 1});
  };
  loop(1500, 600, 340, 0.04);
  loop(500, 120, 80, 0.1);
  std::uniform_int_distribution<int> ux(cx - 560, cx + 560), uy(cy - 300, cy + 300);
  std::set<std::pair<int, int>> taken;
  for (const PixelPoint& p : c.pts) taken.insert({p.x, p.y});
  while (c.pts.size() < 20000) {
    const PixelPoint q{ux(rng), uy(rng)};
    bool on_edge = !taken.insert({q.x, q.y}).second;
    for (const ConstraintEdge& e : c.cons)
      if (!on_edge && on_closed_segment(c.pts[e.a], c.pts[e.b], q)) {
        on_edge = true;
        break;
      }
    if (!on_edge) c.pts.push_back(q);
  }
  return c;
}

TEST(CdtOracle, BuildAllocatesNothingAndPrintsItsTime) {
  const Case c = silhouette_case();
  Limits limits;
  ConstrainedDelaunay cdt(limits);
  ASSERT_TRUE(cdt.build(c.pts, c.cons));  // warm-up

  const long before = g_allocations;
  double best_ms = 1e9, best_cpu_ms = 1e9;
  CdtStats stats;
  int kept = 0;
  for (int run = 0; run < 5; ++run) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = thread_cpu_ms();
    auto r = cdt.build(c.pts, c.cons);
    kept = cdt.keep_interior();
    const double c1 = thread_cpu_ms();
    const auto t1 = std::chrono::steady_clock::now();
    if (!r) break;
    stats = *r;
    best_ms = std::min(best_ms, std::chrono::duration<double, std::milli>(t1 - t0).count());
    best_cpu_ms = std::min(best_cpu_ms, c1 - c0);
  }
  const long allocations = g_allocations - before;
  EXPECT_EQ(allocations, 0) << "build() + keep_interior() must not allocate";
  ASSERT_GT(stats.unique_points, 19900) << "the samples were meant to be distinct";

  double cgal_ms = 1e9, cgal_cpu_ms = 1e9;
  std::size_t cgal_faces = 0;
  for (int run = 0; run < 3; ++run) {
    std::vector<K::Point_2> points;
    for (const PixelPoint& p : c.pts) points.emplace_back(p.x, p.y);
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = thread_cpu_ms();
    Cgal ref;
    ref.insert(points.begin(), points.end());
    for (const ConstraintEdge& e : c.cons) ref.insert_constraint(points[e.a], points[e.b]);
    const double c1 = thread_cpu_ms();
    const auto t1 = std::chrono::steady_clock::now();
    cgal_faces = ref.number_of_faces();
    cgal_ms = std::min(cgal_ms, std::chrono::duration<double, std::milli>(t1 - t0).count());
    cgal_cpu_ms = std::min(cgal_cpu_ms, c1 - c0);
  }
  ConstrainedDelaunay check(limits);
  ASSERT_TRUE(check.build(c.pts, c.cons));
  EXPECT_EQ(check.triangles().size(), cgal_faces);
  std::printf("silhouette-sized: %zu points (%d distinct), %zu constraints: ours %.2f ms wall / %.2f ms CPU best of "
              "5 (build + keep_interior, %d flips, %zu hull triangles, %d kept), CGAL CDT %.2f ms wall / %.2f ms CPU; "
              "%ld allocations in our runs\n",
              c.pts.size(), stats.unique_points, c.cons.size(), best_ms, best_cpu_ms, stats.flips,
              check.triangles().size(), kept, cgal_ms, cgal_cpu_ms, allocations);
}

}  // namespace
}  // namespace boothscan::core
