#include "core/obj_writer.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/image_io.h"
#include "tests/support/temp_dir.h"

namespace boothscan::core {
namespace {

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int count_prefix(const std::string& text, const std::string& prefix) {
  int n = 0;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) n += line.rfind(prefix, 0) == 0;
  return n;
}

struct Quad {
  Mesh mesh;
  ColorImage texture{4, 4};
  std::vector<ObjMaterial> materials{{"texture_0.png", {}}, {"texture_1.png", {}}};
  std::vector<std::uint8_t> material;
  std::vector<FaceUv> uv;
  Quad() {
    auto a = mesh.add_vertex({0, 0, 2});
    auto b = mesh.add_vertex({0, 0.1, 2});
    auto c = mesh.add_vertex({0.1, 0.1, 2});
    auto d = mesh.add_vertex({0.1, 0, 2});
    mesh.add_face(a, b, c);
    mesh.add_face(a, c, d);
    mesh.update_normals();
    materials[0].texture = texture.view();
    materials[1].texture = texture.view();
    material = {0, 1};
    uv.resize(2);
    for (auto& f : uv) f.uv = {OpenMesh::Vec2f{0.1f, 0.2f}, {0.3f, 0.4f}, {0.5f, 0.6f}};
  }
  MeshTexturing texturing() const { return {materials, material, uv}; }
};

TEST(ObjWriter, WritesFlippedVerticesGroupedFacesAndEveryTexture) {
  test::TempDir dir;
  Quad quad;
  auto stats = write_obj_model(dir.path(), quad.mesh, quad.texturing());
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->vertices, 4);
  EXPECT_EQ(stats->faces, 2);
  const std::string obj = read_text(dir.path() / "model.obj");
  EXPECT_EQ(count_prefix(obj, "v "), 4);
  EXPECT_EQ(count_prefix(obj, "vn "), 4);
  EXPECT_EQ(count_prefix(obj, "f "), 2);
  EXPECT_EQ(count_prefix(obj, "usemtl "), 2);
  EXPECT_NE(obj.find("v 0.000000 -0.100000 -2.000000"), std::string::npos)
      << "camera y down / z away must become OBJ y up / z toward the viewer";
  // Camera-facing normals (z < 0) become OBJ normals toward the viewer (z > 0).
  std::istringstream lines(obj);
  for (std::string line; std::getline(lines, line);)
    if (line.rfind("vn ", 0) == 0) {
      double x = 0, y = 0, z = 0;
      ASSERT_EQ(std::sscanf(line.c_str(), "vn %lf %lf %lf", &x, &y, &z), 3) << line;
      EXPECT_NEAR(z, 1.0, 1e-6) << line;
    }
  const std::string mtl = read_text(dir.path() / "model.mtl");
  EXPECT_NE(mtl.find("map_Kd texture_1.png"), std::string::npos);
  ColorImage back;
  EXPECT_TRUE(read_color(dir.path() / "texture_0.png", back));
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "model.obj.tmp"));
}

TEST(ObjWriter, RefusesATextureNameWithASpaceAndWritesNothing) {
  test::TempDir dir;
  Quad quad;
  quad.materials[1].texture_file = "texture 1.png";
  auto stats = write_obj_model(dir.path(), quad.mesh, quad.texturing());
  ASSERT_FALSE(stats);
  EXPECT_EQ(stats.error().code, Errc::InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "model.obj"));
}

TEST(ObjWriter, RefusesAMaterialIndexOutOfRangeBeforeWriting) {
  test::TempDir dir;
  Quad quad;
  quad.material[1] = 7;
  auto stats = write_obj_model(dir.path(), quad.mesh, quad.texturing());
  ASSERT_FALSE(stats);
  EXPECT_NE(stats.error().message.find("material 7"), std::string::npos) << stats.error().message;
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "texture_0.png"));
}

TEST(ObjWriter, SkipsDeletedFacesAndRenumbersVertices) {
  test::TempDir dir;
  Quad quad;
  // Deleting the second face leaves its one unshared vertex isolated and deleted.
  quad.mesh.delete_face(quad.mesh.face_handle(1), true);
  auto stats = write_obj_model(dir.path(), quad.mesh, quad.texturing());
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->faces, 1);
  EXPECT_EQ(stats->vertices, 3);
  const std::string obj = read_text(dir.path() / "model.obj");
  EXPECT_NE(obj.find("f 1/1/1 2/2/2 3/3/3"), std::string::npos) << obj;
}

}  // namespace
}  // namespace boothscan::core
