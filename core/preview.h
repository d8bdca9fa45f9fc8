// core/preview.h — the kiosk preview: the textured model rendered from a
// three-quarter view by a small software rasteriser (z-buffer, perspective-
// correct texturing, Lambert shading), no GPU.
//
// The view: the mesh's bounding box centre is the pivot; the model turns
// yaw_deg about the vertical axis and pitch_deg down, and a pinhole camera on
// the original optical axis frames the whole model with margin_fraction of
// empty border. Materials are sampled nearest-texel. Faces without texture
// (material index out of range, empty texture) are drawn in flat grey.
//
// Fixed memory: the image and the z-buffer are allocated at construction
// (PreviewParams width x height); render() allocates nothing.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/error.h"
#include "core/frame.h"
#include "core/mesh.h"
#include "core/obj_writer.h"

namespace boothscan::core {

struct PreviewParams {
  int width = 480;               // pixels (portrait: a standing person)
  int height = 640;
  double yaw_deg = 35;           // turn of the model about the vertical axis
  double pitch_deg = 10;         // seen from slightly above
  double margin_fraction = 0.06;
  Bgr8 background{40, 36, 32};
  double ambient = 0.35;         // shading = ambient + (1 - ambient) * max(0, n.l)
};

struct PreviewStats {
  int faces_drawn = 0;
  int pixels_drawn = 0;
};

class PreviewRenderer {
 public:
  explicit PreviewRenderer(const PreviewParams& params = {});

  // Renders `mesh` (camera frame, metres) with `texturing` into the preview
  // image. Errors: InvalidInput (texturing spans shorter than the faces).
  Result<PreviewStats> render(const Mesh& mesh, const MeshTexturing& texturing);
  ColorView image() const noexcept { return image_.view(); }
  const PreviewParams& params() const noexcept { return params_; }

 private:
  PreviewParams params_;
  ColorImage image_;
  std::vector<float> zbuf_;
};

// Calls fn(x, y, b0, b1, b2) for every pixel centre (integer x, y) inside the
// triangle (x0,y0),(x1,y1),(x2,y2) (either winding) and inside [0,w)x[0,h),
// with barycentric weights b0+b1+b2 = 1. Degenerate triangles draw nothing.
template <class Fn>
inline void raster_triangle(float x0, float y0, float x1, float y1, float x2, float y2, int w, int h, Fn&& fn) {
  const float area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0);
  if (!(std::fabs(area) > 1e-12f)) return;
  const float inv = 1.f / area;
  const int xmin = std::max(0, static_cast<int>(std::ceil(std::min({x0, x1, x2}))));
  const int xmax = std::min(w - 1, static_cast<int>(std::floor(std::max({x0, x1, x2}))));
  const int ymin = std::max(0, static_cast<int>(std::ceil(std::min({y0, y1, y2}))));
  const int ymax = std::min(h - 1, static_cast<int>(std::floor(std::max({y0, y1, y2}))));
  for (int y = ymin; y <= ymax; ++y) {
    const float py = static_cast<float>(y);
    for (int x = xmin; x <= xmax; ++x) {
      const float px = static_cast<float>(x);
      const float b0 = ((x1 - px) * (y2 - py) - (x2 - px) * (y1 - py)) * inv;
      const float b1 = ((x2 - px) * (y0 - py) - (x0 - px) * (y2 - py)) * inv;
      const float b2 = 1.f - b0 - b1;
      if (b0 < -1e-5f || b1 < -1e-5f || b2 < -1e-5f) continue;
      fn(x, y, b0, b1, b2);
    }
  }
}

}  // namespace boothscan::core
