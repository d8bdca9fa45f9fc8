#include "core/vertex_split.h"

#include <gtest/gtest.h>

#include <array>
#include <set>
#include <vector>

namespace boothscan::core {
namespace {

Limits split_limits() {
  Limits limits;
  limits.max_width = 64;
  limits.max_height = 48;
  limits.max_samples = 400;
  limits.max_contour_points = 100;
  limits.max_triangles = 800;
  limits.max_holes = 2;
  limits.max_loop_vertices = 50;
  return limits;
}

int live_faces(const Mesh& mesh) {
  int n = 0;
  for (auto f : mesh.faces())
    if (!mesh.status(f).deleted()) ++n;
  return n;
}

int non_manifold_vertices(const Mesh& mesh) {
  int n = 0;
  for (auto v : mesh.vertices())
    if (!mesh.status(v).deleted() && !mesh.is_manifold(v)) ++n;
  return n;
}

// The corners of every live face as points, in order, so a test can tell the
// surface is the same after the split (same triangles, same orientation).
std::multiset<std::vector<double>> face_points(const Mesh& mesh) {
  std::multiset<std::vector<double>> out;
  for (auto f : mesh.faces()) {
    if (mesh.status(f).deleted()) continue;
    std::vector<double> corners;
    for (auto v : mesh.fv_range(f))
      for (int i = 0; i < 3; ++i) corners.push_back(mesh.point(v)[i]);
    // Rotate so the smallest x comes first: the same oriented triangle whatever corner starts it.
    std::size_t best = 0;
    for (std::size_t c = 3; c < 9; c += 3)
      if (corners[c] < corners[best] || (corners[c] == corners[best] && corners[c + 1] < corners[best + 1])) best = c;
    std::vector<double> rotated(corners.begin() + static_cast<long>(best), corners.end());
    rotated.insert(rotated.end(), corners.begin(), corners.begin() + static_cast<long>(best));
    out.insert(rotated);
  }
  return out;
}

// Fans of faces around one centre vertex at (0,0,1), each fan a wedge of
// `per_fan` triangles, fans separated by empty wedges: a bowtie for two fans.
struct Bowtie {
  Mesh mesh;
  Mesh::VertexHandle centre;
};

Bowtie make_bowtie(int fans, int per_fan) {
  Bowtie b;
  reserve_mesh(b.mesh, split_limits());
  b.centre = b.mesh.add_vertex({0, 0, 1});
  b.mesh.data(b.centre).kind = VertexKind::Silhouette;
  b.mesh.data(b.centre).occluder = 2;
  const int slots = fans * (per_fan + 1);  // each fan plus one empty wedge
  std::vector<Mesh::VertexHandle> rim;
  for (int i = 0; i < slots; ++i) {
    const double a = 2 * 3.14159265358979 * i / slots;
    rim.push_back(b.mesh.add_vertex({std::cos(a), std::sin(a), 1}));
  }
  for (int f = 0; f < fans; ++f)
    for (int t = 0; t < per_fan; ++t) {
      const int i = f * (per_fan + 1) + t;
      const auto fh = b.mesh.add_face(b.centre, rim[static_cast<std::size_t>(i)],
                                      rim[static_cast<std::size_t>((i + 1) % slots)]);
      EXPECT_TRUE(fh.is_valid()) << "fan " << f << " face " << t;
      if (fh.is_valid()) b.mesh.data(fh).hole = static_cast<std::uint16_t>(f);
    }
  return b;
}

TEST(VertexSplit, GivesEachExtraFanOfABowtieItsOwnCopyOfTheVertex) {
  Bowtie b = make_bowtie(2, 3);
  ASSERT_FALSE(b.mesh.is_manifold(b.centre)) << "the test mesh must start as a bowtie";
  const auto before = face_points(b.mesh);
  const std::size_t vertices_before = b.mesh.n_vertices();

  VertexSplitter splitter(split_limits());
  auto stats = splitter.run(b.mesh);
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->vertices_split, 1);
  EXPECT_EQ(stats->copies_added, 1);
  EXPECT_EQ(stats->left, 0);
  EXPECT_EQ(non_manifold_vertices(b.mesh), 0);
  EXPECT_EQ(b.mesh.n_vertices(), vertices_before + 1);
  EXPECT_EQ(live_faces(b.mesh), 6);
  EXPECT_EQ(face_points(b.mesh), before) << "the same oriented triangles at the same points";
  const Mesh::VertexHandle copy(static_cast<int>(vertices_before));
  EXPECT_EQ(b.mesh.point(copy), b.mesh.point(b.centre));
  EXPECT_EQ(b.mesh.data(copy).kind, VertexKind::Silhouette);
  EXPECT_EQ(b.mesh.data(copy).occluder, 2);
  // Each fan's faces keep their hole id, all of one fan use the same centre,
  // and the two fans use different ones (which fan keeps the original is
  // OpenMesh's rotation order).
  int centre_of_fan[2] = {-1, -1};
  for (auto f : b.mesh.faces()) {
    if (b.mesh.status(f).deleted()) continue;
    int centre = -1;
    for (auto v : b.mesh.fv_range(f))
      if (v == b.centre || v == copy) {
        EXPECT_EQ(centre, -1) << "face " << f.idx() << " uses both centres";
        centre = v.idx();
      }
    const int fan = b.mesh.data(f).hole;
    ASSERT_TRUE(fan == 0 || fan == 1) << "face " << f.idx() << " lost its hole id";
    if (centre_of_fan[fan] == -1) centre_of_fan[fan] = centre;
    EXPECT_EQ(centre, centre_of_fan[fan]) << "face " << f.idx() << " of fan " << fan;
  }
  EXPECT_NE(centre_of_fan[0], centre_of_fan[1]) << "the two fans still share a vertex";
}

// Later stages keep per-edge and per-face marks by handle (the curtain
// stage's was-boundary flags, the fill's hole ids): the split must move the
// fan, not rebuild it. And the boundary must still be walkable: every
// boundary halfedge leads to one that starts where it ends.
TEST(VertexSplit, MovesEachFanWithoutAddingOrDeletingAFaceOrAnEdge) {
  Bowtie b = make_bowtie(3, 2);
  const std::size_t faces = b.mesh.n_faces(), edges = b.mesh.n_edges(), vertices = b.mesh.n_vertices();
  std::vector<std::array<int, 3>> corners_before;
  for (auto f : b.mesh.faces()) {
    std::array<int, 3> c{};
    int k = 0;
    for (auto v : b.mesh.fv_range(f)) c[static_cast<std::size_t>(k++)] = v.idx();
    corners_before.push_back(c);
  }
  VertexSplitter splitter(split_limits());
  auto stats = splitter.run(b.mesh);
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->copies_added, 2);
  EXPECT_EQ(b.mesh.n_faces(), faces);
  EXPECT_EQ(b.mesh.n_edges(), edges);
  EXPECT_EQ(b.mesh.n_vertices(), vertices + 2);
  ASSERT_EQ(splitter.copies().size(), 2u);
  for (const auto& c : splitter.copies()) EXPECT_EQ(c.original, b.centre);
  for (auto f : b.mesh.faces()) {
    EXPECT_FALSE(b.mesh.status(f).deleted()) << "face " << f.idx();
    int k = 0;
    for (auto v : b.mesh.fv_range(f)) {
      const int before = corners_before[static_cast<std::size_t>(f.idx())][static_cast<std::size_t>(k++)];
      if (before != b.centre.idx()) {
        EXPECT_EQ(v.idx(), before) << "face " << f.idx() << " changed a rim corner";
      }
    }
  }
  int boundary = 0;
  for (auto h : b.mesh.halfedges()) {
    if (!b.mesh.is_boundary(h)) continue;
    ++boundary;
    const auto next = b.mesh.next_halfedge_handle(h);
    EXPECT_TRUE(b.mesh.is_boundary(next)) << "halfedge " << h.idx();
    EXPECT_EQ(b.mesh.from_vertex_handle(next), b.mesh.to_vertex_handle(h)) << "halfedge " << h.idx();
  }
  EXPECT_EQ(boundary, 3 * 4) << "three fans of two triangles: four boundary halfedges each";
  EXPECT_EQ(non_manifold_vertices(b.mesh), 0);
}

TEST(VertexSplit, SplitsAVertexWithThreeFansIntoThree) {
  Bowtie b = make_bowtie(3, 2);
  VertexSplitter splitter(split_limits());
  auto stats = splitter.run(b.mesh);
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->vertices_split, 1);
  EXPECT_EQ(stats->copies_added, 2);
  EXPECT_EQ(non_manifold_vertices(b.mesh), 0);
  EXPECT_EQ(live_faces(b.mesh), 6);
}

TEST(VertexSplit, LeavesAManifoldMeshAsItIs) {
  Bowtie b = make_bowtie(1, 5);  // one open fan: manifold
  const std::size_t vertices = b.mesh.n_vertices(), faces = b.mesh.n_faces();
  VertexSplitter splitter(split_limits());
  auto stats = splitter.run(b.mesh);
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->vertices_split, 0);
  EXPECT_EQ(b.mesh.n_vertices(), vertices);
  EXPECT_EQ(b.mesh.n_faces(), faces) << "no face deleted and added again";
}

// The state the reconstruction fuzzer reached (tests/fuzz/corpus/reconstruct/
// vertex-split-met-a-deleted-face, in its clang build): halfedges at a
// non-manifold vertex naming faces already deleted. Made here directly, by
// marking faces deleted without unlinking them. OpenMesh aborts on deleting
// a deleted face; the splitter must leave the vertex and say so.
TEST(VertexSplit, LeavesAVertexWhoseFanNamesADeletedFace) {
  Bowtie b = make_bowtie(2, 2);
  for (auto f : b.mesh.faces()) b.mesh.status(f).set_deleted(true);
  ASSERT_FALSE(b.mesh.is_manifold(b.centre));
  const std::size_t vertices = b.mesh.n_vertices(), faces = b.mesh.n_faces();
  VertexSplitter splitter(split_limits());
  auto stats = splitter.run(b.mesh);
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->vertices_split, 1);
  EXPECT_EQ(stats->copies_added, 0);
  EXPECT_EQ(stats->left, 1);
  EXPECT_EQ(b.mesh.n_vertices(), vertices) << "no copy made for a fan that was not moved";
  EXPECT_EQ(b.mesh.n_faces(), faces);
}

TEST(VertexSplit, CountsWhatItCannotSplitWhenTheReservedRoomIsUsedUp) {
  Limits tiny = split_limits();
  tiny.max_samples = 3;  // capacity: fewer vertices than the bowtie already has
  tiny.max_contour_points = 0;
  tiny.max_holes = 0;
  Bowtie b = make_bowtie(2, 1);  // 5 vertices
  VertexSplitter splitter(tiny);
  auto stats = splitter.run(b.mesh);
  ASSERT_FALSE(stats) << "a mesh over the Limits the splitter was built for is an error";
  EXPECT_EQ(stats.error().code, Errc::LimitExceeded);
}

}  // namespace
}  // namespace boothscan::core
