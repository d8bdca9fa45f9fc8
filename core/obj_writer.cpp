#include "core/obj_writer.h"

#include <cinttypes>
#include <cstdio>
#include <limits>
#include <vector>

#include "core/atomic_file.h"
#include "core/image_io.h"

namespace boothscan::core {
namespace {

bool safe_file_name(const std::string& name) {
  if (name.empty() || name == "." || name == "..") return false;
  for (char c : name)
    if (c == '/' || c == '\\' || c == ' ' || static_cast<unsigned char>(c) < 0x20) return false;
  return true;
}

}  // namespace

Result<ObjWriteStats> write_obj_model(const std::filesystem::path& dir, const Mesh& mesh,
                                      const MeshTexturing& texturing) {
  const std::size_t n_faces = mesh.n_faces();
  if (texturing.face_material.size() < n_faces || texturing.face_uv.size() < n_faces)
    return fail(Errc::InvalidInput, "write_obj_model: texturing has fewer entries than the mesh has faces");
  if (texturing.materials.empty() || texturing.materials.size() > 255)
    return fail(Errc::InvalidInput, "write_obj_model: need 1..255 materials");
  for (const auto& material : texturing.materials)
    if (!safe_file_name(material.texture_file))
      return fail(Errc::InvalidInput, "write_obj_model: texture file name '" + material.texture_file +
                                          "' must be a plain name without spaces");

  for (auto f : mesh.faces())
    if (!mesh.status(f).deleted() && texturing.face_material[f.idx()] >= texturing.materials.size())
      return fail(Errc::InvalidInput, "write_obj_model: face " + std::to_string(f.idx()) +
                                          " names material " + std::to_string(texturing.face_material[f.idx()]) +
                                          " of " + std::to_string(texturing.materials.size()));

  ObjWriteStats stats;
  stats.materials = static_cast<int>(texturing.materials.size());

  for (const auto& material : texturing.materials)
    if (auto written = write_png_color(dir / material.texture_file, material.texture); !written)
      return std::unexpected(written.error());

  {
    auto mtl = AtomicFile::create(dir / "model.mtl");
    if (!mtl) return std::unexpected(mtl.error());
    std::FILE* out = mtl->stream();
    std::fprintf(out, "# boothscan %s\n", BOOTHSCAN_VERSION);
    for (std::size_t k = 0; k < texturing.materials.size(); ++k)
      std::fprintf(out, "\nnewmtl material_%zu\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nillum 1\nmap_Kd %s\n", k,
                   texturing.materials[k].texture_file.c_str());
    if (auto done = mtl->commit(); !done) return std::unexpected(done.error());
  }

  auto obj = AtomicFile::create(dir / "model.obj");
  if (!obj) return std::unexpected(obj.error());
  std::FILE* out = obj->stream();
  std::fprintf(out, "# boothscan %s: metres, y up, z toward the viewer\nmtllib model.mtl\n", BOOTHSCAN_VERSION);

  // OBJ indices are 1-based and count only what was written, so deleted
  // vertices need a renumbering.
  std::vector<std::int32_t> obj_index(mesh.n_vertices(), 0);
  std::int32_t next = 1;
  for (auto v : mesh.vertices()) {
    if (mesh.status(v).deleted()) continue;
    obj_index[v.idx()] = next++;
    const auto& p = mesh.point(v);
    const auto& n = mesh.normal(v);
    std::fprintf(out, "v %.6f %.6f %.6f\nvn %.5f %.5f %.5f\n", p[0], -p[1], -p[2], n[0], -n[1], -n[2]);
  }
  stats.vertices = next - 1;

  // One vt per (vertex, material) when every face agrees on it, else one per
  // corner: `vt_of[v]` remembers the last vt written for v in the material
  // being written and the UV it had.
  std::vector<std::int32_t> vt_of(mesh.n_vertices(), 0);
  std::vector<OpenMesh::Vec2f> vt_uv(mesh.n_vertices());
  std::int32_t next_vt = 1;
  for (std::size_t m = 0; m < texturing.materials.size(); ++m) {
    bool any = false;
    std::fill(vt_of.begin(), vt_of.end(), 0);
    for (auto f : mesh.faces()) {
      if (mesh.status(f).deleted() || texturing.face_material[f.idx()] != m) continue;
      if (!any) {
        std::fprintf(out, "usemtl material_%zu\n", m);
        any = true;
      }
      std::int32_t corner_vt[3];
      int corner = 0;
      for (auto v : mesh.fv_range(f)) {
        const auto& uv = texturing.face_uv[f.idx()].uv[corner];
        if (vt_of[v.idx()] == 0 || vt_uv[v.idx()] != uv) {
          std::fprintf(out, "vt %.6f %.6f\n", uv[0], uv[1]);
          vt_of[v.idx()] = next_vt++;
          vt_uv[v.idx()] = uv;
        }
        corner_vt[corner++] = vt_of[v.idx()];
      }
      corner = 0;
      std::fputs("f", out);
      for (auto v : mesh.fv_range(f)) {
        const std::int32_t i = obj_index[v.idx()];
        std::fprintf(out, " %" PRId32 "/%" PRId32 "/%" PRId32, i, corner_vt[corner++], i);
      }
      std::fputc('\n', out);
      ++stats.faces;
    }
  }
  stats.texcoords = next_vt - 1;
  if (auto done = obj->commit(); !done) return std::unexpected(done.error());
  return stats;
}

}  // namespace boothscan::core
