// core/obj_writer.h — stage 13 (write): model.obj + model.mtl + texture PNGs.
//
// Coordinates: the mesh is in the depth camera's frame (metres, y down, z
// away); the OBJ is written in OBJ's usual frame (y up, z toward the viewer),
// i.e. (x, -y, -z) — a rotation, so face winding is kept. Normals (`vn`) are
// the mesh's vertex normals, rotated the same way: the caller must have
// called mesh.update_normals(). Deleted vertices and faces are skipped.
//
// Texturing: every face has a material index into `materials` and three UVs
// (corner order = mesh.fv_range(face)), in OBJ's convention ([0,1], origin
// bottom-left). Material k is named "material_k" and maps its texture with a
// relative `map_Kd` path. Texture file names must contain no spaces or path
// separators.
//
// Every file is written to a temporary name, fsynced and renamed (AtomicFile),
// textures first and model.obj last, so a complete model.obj implies its MTL
// and textures are in place.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>

#include "core/error.h"
#include "core/frame.h"
#include "core/mesh.h"

namespace boothscan::core {

struct ObjMaterial {
  std::string texture_file;  // e.g. "texture_0.png", relative to the output directory
  ColorView texture;         // written as PNG
};

struct FaceUv {
  std::array<OpenMesh::Vec2f, 3> uv;
};

struct MeshTexturing {
  std::span<const ObjMaterial> materials;
  std::span<const std::uint8_t> face_material;  // indexed by face idx(); size >= mesh.n_faces()
  std::span<const FaceUv> face_uv;              // indexed by face idx(); size >= mesh.n_faces()
};

struct ObjWriteStats {
  int vertices = 0;
  int texcoords = 0;
  int faces = 0;
  int materials = 0;
};

// Writes model.obj, model.mtl and each material's texture into `dir` (which
// must exist). Errors: InvalidInput (a material index out of range, a bad
// texture name, sizes of the spans too small), Io (naming the file).
Result<ObjWriteStats> write_obj_model(const std::filesystem::path& dir, const Mesh& mesh,
                                      const MeshTexturing& texturing);

// UVs of a pixel position in an image of width x height, OBJ convention:
// pixel centres at (x+0.5)/width, 1-(y+0.5)/height.
inline OpenMesh::Vec2f pixel_to_uv(float x, float y, int width, int height) noexcept {
  return {(x + 0.5f) / static_cast<float>(width), 1.f - (y + 0.5f) / static_cast<float>(height)};
}

}  // namespace boothscan::core
