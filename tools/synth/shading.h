// tools/synth/shading.h — the colour camera's view: procedural textures fixed
// to each part's own frame (so they move with the part), one fixed
// directional light plus ambient, and an exposure gain.
//
// Textures are meant to make texture errors visible: a gingham check on the
// shirt, ringed sleeves of another colour on the upper arms, skin with a soft
// banded pattern on forearms and hands, twill trousers, a tiled wall and a
// planked floor. No shadows are cast, so a surface has the same colour whether
// or not something is in front of it (the hidden-surface truth relies on it).
#pragma once

#include "core/frame.h"
#include "tools/synth/ray_cast.h"

namespace boothscan::synth {

// Colour of one pixel's nearest hit along `ray` (pixel_ray), times `exposure`
// (1 = nominal), saturated to 8 bits. kHitNone gives the dark backdrop of an
// open booth.
core::Bgr8 shade(const Scene& scene, const Hit& hit, Vec3 ray, double exposure);

// Shades a whole hit buffer into `out` (resized to fit).
void shade_image(const Scene& scene, const core::Intrinsics& k, const HitBuffer& hits, double exposure,
                 core::ColorImage& out);

}  // namespace boothscan::synth
