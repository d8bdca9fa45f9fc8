// core/texture.h — stage 12 "texture": per-face materials and UVs (paper
// §6.2-6.3, multi-texturing).
//
// Visible faces (hole 0) take their UVs in the capture frame: material 0,
// texture_0.png = the capture colour frame. A recovered face takes its UVs in
// the colour frame stage 11 chose for it (Tracker::face_frame()), the
// capture-frame projection of each corner mapped through the body's motion
// capture -> that frame (Tracker::motion()); one material per source frame
// actually used, texture_1.png, texture_2.png ... in order of decreasing frame
// index. Projections go through the registration (CameraModel).
//
// A hidden face no frame saw is coloured from its surroundings: its three UVs
// point at the nearest capture-frame texel of visible body off every occluding
// part (Tracker::body_texel), searched along 8 directions from its centroid
// up to unseen_search_px; never at the occluder. Without one (or without a
// capture colour frame at all) it maps onto a small neutral grey texture, the
// last material.
//
// Fixed memory: per-face arrays and the material table sized from Limits;
// run() allocates nothing.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/frame.h"
#include "core/limits.h"
#include "core/mesh.h"
#include "core/obj_writer.h"
#include "core/track.h"

namespace boothscan::core {

struct TextureParams {
  int unseen_search_px = 80;  // how far an unseen face looks for visible body
};

struct TextureStats {
  int materials = 0;          // 1 + source frames used
  int visible_faces = 0;
  int recovered_faces = 0;    // textured from an earlier frame
  int unseen_faces = 0;       // coloured from their surroundings
  int unseen_unresolved = 0;  // of those, no body texel found within unseen_search_px
  bool capture_color_missing = false;  // every face on the grey placeholder
};

class Texturer {
 public:
  explicit Texturer(const Limits& limits);

  // Builds the texturing of `mesh` from the last run of `track` on the same
  // mesh and frames. Errors: LimitExceeded (mesh beyond Limits), InvalidInput
  // (invalid depth intrinsics).
  Result<TextureStats> run(const Mesh& mesh, const FrameSequence& frames, const Tracker& track,
                           const TextureParams& params = {});

  // The last run's texturing: views into this object, valid until the next run().
  MeshTexturing texturing() const noexcept {
    return {std::span<const ObjMaterial>(materials_.data(), n_materials_),
            std::span<const std::uint8_t>(face_material_.data(), n_faces_),
            std::span<const FaceUv>(face_uv_.data(), n_faces_)};
  }
  // The colour frame of material m (-1 for the placeholder).
  int material_frame(int m) const noexcept {
    return m >= 0 && static_cast<std::size_t>(m) < n_materials_ ? material_frame_[static_cast<std::size_t>(m)] : -1;
  }

 private:
  std::size_t max_faces_, max_vertices_, max_frames_;
  std::vector<ObjMaterial> materials_;       // names texture_k.png fixed at construction
  std::vector<int> material_frame_;          // frame per material
  std::vector<int> frame_material_;          // material per frame, -1 unused
  std::vector<std::uint8_t> face_material_;
  std::vector<FaceUv> face_uv_;
  std::vector<OpenMesh::Vec2f> vpx_;
  ColorImage placeholder_;
  std::size_t n_faces_ = 0, n_materials_ = 0;
};

}  // namespace boothscan::core
