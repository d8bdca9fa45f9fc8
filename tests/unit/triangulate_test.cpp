#include "core/triangulate.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstdint>
#include <map>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace boothscan::core {
namespace {

using Edge = std::pair<std::int32_t, std::int32_t>;

Edge undirected(std::int32_t a, std::int32_t b) { return a < b ? Edge{a, b} : Edge{b, a}; }

// Points on the boundary of the convex hull (collinear ones included), by
// Andrew's monotone chain on the distinct points, then a scan for points lying
// on the strict hull's edges.
int hull_boundary_points(const std::vector<PixelPoint>& points) {
  std::vector<PixelPoint> p = points;
  std::sort(p.begin(), p.end(), [](PixelPoint a, PixelPoint b) { return a.x != b.x ? a.x < b.x : a.y < b.y; });
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return static_cast<int>(p.size());
  std::vector<PixelPoint> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && orient2d(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && orient2d(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  h.resize(k - 1);
  if (h.size() < 3) return static_cast<int>(p.size());  // collinear
  int count = 0;
  for (const PixelPoint& q : p) {
    for (std::size_t i = 0; i < h.size(); ++i) {
      const PixelPoint a = h[i], b = h[(i + 1) % h.size()];
      if (orient2d(a, b, q) == 0 && std::min(a.x, b.x) <= q.x && q.x <= std::max(a.x, b.x) &&
          std::min(a.y, b.y) <= q.y && q.y <= std::max(a.y, b.y)) {
        ++count;
        break;
      }
    }
  }
  return count;
}

std::int64_t twice_hull_area(const std::vector<PixelPoint>& points) {
  std::vector<PixelPoint> p = points;
  std::sort(p.begin(), p.end(), [](PixelPoint a, PixelPoint b) { return a.x != b.x ? a.x < b.x : a.y < b.y; });
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return 0;
  std::vector<PixelPoint> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && orient2d(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && orient2d(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  std::int64_t area = 0;
  for (std::size_t i = 0; i + 2 < k; ++i) area += orient2d(h[0], h[i + 1], h[i + 2]);
  return area;
}

// The invariants of a CDT of the convex hull, checked from the output alone.
::testing::AssertionResult is_cdt(const std::vector<PixelPoint>& pts, const std::vector<ConstraintEdge>& cons,
                                  const ConstrainedDelaunay& cdt) {
  const auto tris = cdt.triangles();
  std::map<Edge, int> directed;  // (from, to) -> triangle
  std::set<Edge> flagged;
  std::int64_t area = 0;
  for (std::size_t t = 0; t < tris.size(); ++t) {
    const CdtTriangle& tr = tris[t];
    const std::int64_t o = orient2d(pts[tr.v[0]], pts[tr.v[1]], pts[tr.v[2]]);
    if (o >= 0)
      return ::testing::AssertionFailure() << "triangle " << t << " has orient2d " << o
                                           << ", expected < 0 (counter-clockwise on screen)";
    area -= o;
    for (int i = 0; i < 3; ++i) {
      const std::int32_t a = tr.v[i], b = tr.v[(i + 1) % 3];
      if (cdt.representative(a) != a) return ::testing::AssertionFailure() << "triangle uses merged point " << a;
      if (!directed.emplace(Edge{a, b}, static_cast<int>(t)).second)
        return ::testing::AssertionFailure() << "directed edge " << a << "->" << b << " in two triangles";
      if ((tr.constrained >> i) & 1) flagged.insert(undirected(a, b));
    }
  }
  const std::int64_t hull_area = twice_hull_area(pts);
  if (area != hull_area)
    return ::testing::AssertionFailure() << "triangles cover twice-area " << area << ", hull " << hull_area;
  std::set<std::pair<int, int>> distinct;
  for (const PixelPoint& p : pts) distinct.insert({p.x, p.y});
  const int n = static_cast<int>(distinct.size());
  const int h = hull_boundary_points(pts);
  const int expected = hull_area == 0 ? 0 : 2 * n - h - 2;
  if (static_cast<int>(tris.size()) != expected)
    return ::testing::AssertionFailure() << "expected 2n-h-2 = " << expected << " triangles (n=" << n
                                         << ", h=" << h << "), got " << tris.size();
  for (const ConstraintEdge& c : cons) {
    const std::int32_t a = cdt.representative(c.a), b = cdt.representative(c.b);
    if (a == b) continue;
    if (!directed.count({a, b}) && !directed.count({b, a}))
      return ::testing::AssertionFailure() << "constraint " << a << "-" << b << " is not an edge";
    if (!flagged.count(undirected(a, b)))
      return ::testing::AssertionFailure() << "constraint " << a << "-" << b << " not flagged";
  }
  std::set<Edge> constraint_set;
  for (const ConstraintEdge& c : cons) {
    const std::int32_t a = cdt.representative(c.a), b = cdt.representative(c.b);
    if (a != b) constraint_set.insert(undirected(a, b));
  }
  for (const Edge& e : flagged)
    if (!constraint_set.count(e))
      return ::testing::AssertionFailure() << "edge " << e.first << "-" << e.second << " flagged, not a constraint";
  for (const auto& [e, t] : directed) {
    const auto twin = directed.find({e.second, e.first});
    if (twin == directed.end() || constraint_set.count(undirected(e.first, e.second))) continue;
    const CdtTriangle& tr = tris[static_cast<std::size_t>(t)];
    const CdtTriangle& other = tris[static_cast<std::size_t>(twin->second)];
    const std::int32_t d = other.v[0] + other.v[1] + other.v[2] - e.first - e.second;
    // Output triangles are clockwise in orient2d terms: reverse for incircle.
    if (incircle(pts[tr.v[0]], pts[tr.v[2]], pts[tr.v[1]], pts[d]) > 0)
      return ::testing::AssertionFailure() << "edge " << e.first << "-" << e.second
                                           << " is not locally Delaunay (point " << d << " inside)";
  }
  return ::testing::AssertionSuccess();
}

CdtCapacity small_capacity() { return {4096, 1024}; }

TEST(CdtPredicates, ExactAtTheCoordinateBound) {
  const PixelPoint a{0, 0}, b{kMaxPixelCoordinate, 0}, c{kMaxPixelCoordinate, kMaxPixelCoordinate},
      d{0, kMaxPixelCoordinate};
  EXPECT_GT(orient2d(a, b, c), 0);
  EXPECT_EQ(orient2d(a, c, PixelPoint{kMaxPixelCoordinate / 2, kMaxPixelCoordinate / 2}), 0);
  EXPECT_EQ(incircle(a, b, c, d), 0) << "the corners of a square are cocircular";
  EXPECT_EQ(incircle(a, b, c, PixelPoint{1, 1}), 1);
  EXPECT_EQ(incircle(PixelPoint{0, 0}, PixelPoint{kMaxPixelCoordinate, 1}, PixelPoint{1, kMaxPixelCoordinate},
                     PixelPoint{kMaxPixelCoordinate, kMaxPixelCoordinate}),
            -1);
}

TEST(Triangulate, SquareGivesTwoTrianglesCounterClockwiseOnScreen) {
  ConstrainedDelaunay cdt(small_capacity());
  const std::vector<PixelPoint> pts{{0, 0}, {10, 0}, {10, 10}, {0, 10}};
  const std::vector<ConstraintEdge> cons{{0, 1}, {1, 2}, {2, 3}, {3, 0}};
  auto r = cdt.build(pts, cons);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(cdt.triangles().size(), 2u);
  EXPECT_TRUE(is_cdt(pts, cons, cdt));
  EXPECT_EQ(cdt.keep_interior(), 2) << "the whole square is inside its boundary";
}

TEST(Triangulate, CollinearPointsGiveNoTrianglesAndCheckConstraints) {
  ConstrainedDelaunay cdt(small_capacity());
  std::vector<PixelPoint> pts;
  for (int i = 0; i < 10; ++i) pts.push_back({3 * i, 2 * i + 5});
  std::reverse(pts.begin(), pts.end());
  auto r = cdt.build(pts, std::vector<ConstraintEdge>{{0, 1}, {5, 4}});
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(cdt.triangles().size(), 0u);
  auto bad = cdt.build(pts, std::vector<ConstraintEdge>{{0, 2}});
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, Errc::InvalidInput);
  EXPECT_NE(bad.error().message.find("point 1 "), std::string::npos) << bad.error().message;
}

TEST(Triangulate, CollinearRunPlusOnePointIsAFan) {
  ConstrainedDelaunay cdt(small_capacity());
  for (int apex_y : {-7, 7}) {
    std::vector<PixelPoint> pts;
    for (int i = 0; i < 12; ++i) pts.push_back({20, 10 + 5 * i});
    pts.push_back({20 + apex_y * 2, 30});  // left, then right of the run
    auto r = cdt.build(pts, {});
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_EQ(cdt.triangles().size(), 11u);
    EXPECT_TRUE(is_cdt(pts, {}, cdt));
  }
}

TEST(Triangulate, GridIsCocircularEverywhereAndStillCountsRight) {
  ConstrainedDelaunay cdt(small_capacity());
  std::vector<PixelPoint> pts;
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 25; ++x) pts.push_back({100 + 4 * x, 50 + 4 * y});
  std::vector<ConstraintEdge> cons;
  // A staircase and a long diagonal on the grid: constraints between grid
  // points that pass through no other grid point.
  for (int i = 0; i < 10; ++i) cons.push_back({i * 25 + i, i * 25 + i + 26});
  cons.push_back({3 * 25 + 15, 5 * 25 + 18});
  auto r = cdt.build(pts, cons);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(static_cast<int>(cdt.triangles().size()), 2 * 500 - (2 * 25 + 2 * 18) - 2);
  EXPECT_TRUE(is_cdt(pts, cons, cdt));
}

TEST(Triangulate, DuplicatePointsAreMergedIntoTheLowestIndex) {
  ConstrainedDelaunay cdt(small_capacity());
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> coord(0, 60);
  std::vector<PixelPoint> pts;
  for (int i = 0; i < 300; ++i) pts.push_back({coord(rng), coord(rng)});
  std::vector<ConstraintEdge> cons{{0, 0}};
  auto r = cdt.build(pts, cons);
  ASSERT_TRUE(r) << r.error().message;
  std::set<std::pair<int, int>> distinct;
  for (auto p : pts) distinct.insert({p.x, p.y});
  EXPECT_EQ(r->unique_points, static_cast<int>(distinct.size()));
  EXPECT_EQ(r->duplicate_points, 300 - static_cast<int>(distinct.size()));
  ASSERT_GT(r->duplicate_points, 0) << "the test needs duplicates";
  for (int i = 0; i < 300; ++i) {
    const int rep = cdt.representative(i);
    EXPECT_LE(rep, i);
    EXPECT_EQ(pts[rep], pts[i]);
    for (int j = 0; j < rep; ++j) EXPECT_FALSE(pts[j] == pts[i]) << "representative is not the lowest index";
  }
  EXPECT_TRUE(is_cdt(pts, {}, cdt));
}

// A silhouette-like polygon: an outer square ring with a square hole (the gap
// between an arm and the waist), samples on a grid inside.
struct Ring {
  std::vector<PixelPoint> pts;
  std::vector<ConstraintEdge> cons;
  void add_loop(const std::vector<PixelPoint>& corners, int step) {
    const int first = static_cast<int>(pts.size());
    for (std::size_t k = 0; k < corners.size(); ++k) {
      const PixelPoint a = corners[k], b = corners[(k + 1) % corners.size()];
      const int len = std::max(std::abs(b.x - a.x), std::abs(b.y - a.y));
      for (int s = 0; s < len; s += step)
        pts.push_back({a.x + (b.x - a.x) * s / len, a.y + (b.y - a.y) * s / len});
    }
    const int last = static_cast<int>(pts.size());
    for (int i = first; i < last; ++i) cons.push_back({i, i + 1 == last ? first : i + 1});
  }
};

TEST(Triangulate, KeepInteriorDropsOutsideAndHoleTriangles) {
  Ring ring;
  // Outer contour is an L shape (concave): hull triangles outside it must go.
  ring.add_loop({{10, 10}, {110, 10}, {110, 60}, {60, 60}, {60, 110}, {10, 110}}, 5);
  ring.add_loop({{20, 20}, {20, 40}, {40, 40}, {40, 20}}, 5);  // hole
  for (int y = 12; y < 110; y += 7)
    for (int x = 12; x < 110; x += 7) {
      const bool in_l = x < 110 && y < 110 && !(x > 60 && y > 60);
      const bool in_hole = x >= 20 && x <= 40 && y >= 20 && y <= 40;
      const bool on_line = x == 60 || y == 60;
      if (in_l && !in_hole && !on_line) ring.pts.push_back({x, y});
    }
  ConstrainedDelaunay cdt(small_capacity());
  auto r = cdt.build(ring.pts, ring.cons);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(is_cdt(ring.pts, ring.cons, cdt));
  const int kept = cdt.keep_interior();
  EXPECT_GT(kept, 0);
  std::int64_t area2 = 0;
  for (const CdtTriangle& t : cdt.triangles()) {
    area2 -= orient2d(ring.pts[t.v[0]], ring.pts[t.v[1]], ring.pts[t.v[2]]);
    // The centroid of a kept triangle is inside the L and outside the hole.
    const int cx3 = ring.pts[t.v[0]].x + ring.pts[t.v[1]].x + ring.pts[t.v[2]].x;
    const int cy3 = ring.pts[t.v[0]].y + ring.pts[t.v[1]].y + ring.pts[t.v[2]].y;
    EXPECT_FALSE(cx3 > 3 * 20 && cx3 < 3 * 40 && cy3 > 3 * 20 && cy3 < 3 * 40) << "triangle in the hole kept";
    EXPECT_FALSE(cx3 > 3 * 60 && cy3 > 3 * 60) << "triangle outside the L kept";
  }
  const std::int64_t l_area = 100 * 100 - 50 * 50, hole_area = 20 * 20;
  EXPECT_EQ(area2, 2 * (l_area - hole_area)) << "kept triangles must tile the L minus the hole exactly";
}

// Random segments between random points, kept when they cross no earlier one
// and hold no point inside (the generator of the oracle test, smaller).
std::vector<ConstraintEdge> random_constraints(const std::vector<PixelPoint>& pts, int tries, std::mt19937& rng) {
  std::vector<ConstraintEdge> cons;
  std::uniform_int_distribution<int> pick(0, static_cast<int>(pts.size()) - 1);
  auto strictly_opposite = [](std::int64_t p, std::int64_t q) { return (p > 0 && q < 0) || (p < 0 && q > 0); };
  for (int k = 0; k < tries; ++k) {
    const int a = pick(rng), b = pick(rng);
    const PixelPoint pa = pts[a], pb = pts[b];
    if (pa == pb) continue;
    bool ok = true;
    for (const PixelPoint& q : pts) {
      if (q == pa || q == pb) continue;
      if (orient2d(pa, pb, q) == 0 && std::min(pa.x, pb.x) <= q.x && q.x <= std::max(pa.x, pb.x) &&
          std::min(pa.y, pb.y) <= q.y && q.y <= std::max(pa.y, pb.y)) {
        ok = false;
        break;
      }
    }
    for (std::size_t i = 0; ok && i < cons.size(); ++i) {
      const PixelPoint c = pts[cons[i].a], d = pts[cons[i].b];
      if (strictly_opposite(orient2d(pa, pb, c), orient2d(pa, pb, d)) &&
          strictly_opposite(orient2d(c, d, pa), orient2d(c, d, pb)))
        ok = false;
    }
    if (ok) cons.push_back({a, b});
  }
  return cons;
}

TEST(Triangulate, RandomConstraintsArePresentAndOtherEdgesLocallyDelaunay) {
  ConstrainedDelaunay cdt(small_capacity());
  std::mt19937 rng(11);
  for (int round = 0; round < 20; ++round) {
    const int span = round % 2 ? 40 : 3000;  // small span: many collinear/cocircular ties
    std::uniform_int_distribution<int> coord(0, span);
    std::vector<PixelPoint> pts;
    for (int i = 0; i < 200; ++i) pts.push_back({coord(rng), coord(rng)});
    const auto cons = random_constraints(pts, 60, rng);
    auto r = cdt.build(pts, cons);
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_TRUE(is_cdt(pts, cons, cdt)) << "round " << round;
  }
}

TEST(Triangulate, CrossingConstraintsAreAnError) {
  ConstrainedDelaunay cdt(small_capacity());
  const std::vector<PixelPoint> pts{{0, 0}, {10, 0}, {10, 10}, {0, 10}, {5, 2}};
  auto r = cdt.build(pts, std::vector<ConstraintEdge>{{0, 2}, {1, 3}});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::InvalidInput);
  EXPECT_NE(r.error().message.find("constraint 1"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("crosses"), std::string::npos) << r.error().message;
  EXPECT_TRUE(cdt.triangles().empty());
}

TEST(Triangulate, PointInsideAConstraintIsAnError) {
  ConstrainedDelaunay cdt(small_capacity());
  const std::vector<PixelPoint> pts{{0, 0}, {10, 0}, {10, 10}, {0, 10}, {5, 5}};
  auto r = cdt.build(pts, std::vector<ConstraintEdge>{{0, 2}});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::InvalidInput);
  EXPECT_NE(r.error().message.find("point 4 (5, 5)"), std::string::npos) << r.error().message;
  // Overlapping collinear constraints put an end point inside the other.
  auto overlap = cdt.build(pts, std::vector<ConstraintEdge>{{4, 2}, {0, 2}});
  ASSERT_FALSE(overlap);
  EXPECT_EQ(overlap.error().code, Errc::InvalidInput);
}

TEST(Triangulate, BadInputIsReportedNotCrashed) {
  ConstrainedDelaunay cdt(CdtCapacity{8, 4});
  std::vector<PixelPoint> pts(9, PixelPoint{1, 1});
  auto over = cdt.build(pts, {});
  ASSERT_FALSE(over);
  EXPECT_EQ(over.error().code, Errc::LimitExceeded);
  EXPECT_NE(over.error().message.find("core.limits.max_samples"), std::string::npos) << over.error().message;
  pts.resize(4);
  auto many = cdt.build(pts, std::vector<ConstraintEdge>(5, ConstraintEdge{0, 1}));
  ASSERT_FALSE(many);
  EXPECT_EQ(many.error().code, Errc::LimitExceeded);
  EXPECT_NE(many.error().message.find("core.limits.max_contour_points"), std::string::npos);
  auto index = cdt.build(pts, std::vector<ConstraintEdge>{{0, 4}});
  ASSERT_FALSE(index);
  EXPECT_EQ(index.error().code, Errc::InvalidInput);
  pts[2] = {-1, 3};
  auto range = cdt.build(pts, {});
  ASSERT_FALSE(range);
  EXPECT_EQ(range.error().code, Errc::InvalidInput);
  EXPECT_NE(range.error().message.find("point 2 (-1, 3)"), std::string::npos) << range.error().message;
}

TEST(Triangulate, CapacityComesFromLimits) {
  Limits limits;
  limits.max_samples = 100;
  limits.max_contour_points = 30;
  const CdtCapacity cap = cdt_capacity(limits);
  EXPECT_EQ(cap.max_points, 130);
  EXPECT_EQ(cap.max_constraints, 30);
}

TEST(Triangulate, RebuildGivesTheSameResult) {
  ConstrainedDelaunay cdt(small_capacity());
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> coord(0, 500);
  std::vector<PixelPoint> pts;
  for (int i = 0; i < 400; ++i) pts.push_back({coord(rng), coord(rng)});
  const auto cons = random_constraints(pts, 80, rng);
  ASSERT_TRUE(cdt.build(pts, cons));
  std::vector<CdtTriangle> first(cdt.triangles().begin(), cdt.triangles().end());
  ASSERT_TRUE(cdt.build(pts, cons));
  ASSERT_EQ(cdt.triangles().size(), first.size());
  for (std::size_t t = 0; t < first.size(); ++t)
    for (int i = 0; i < 3; ++i) EXPECT_EQ(cdt.triangles()[t].v[i], first[t].v[i]);
}

}  // namespace
}  // namespace boothscan::core
