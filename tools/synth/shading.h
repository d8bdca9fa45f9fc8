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

// Colour of pixel (u, v)'s nearest hit (`hit`, cast along pixel_ray(k, u, v)),
// times `exposure` (1 = nominal), saturated to 8 bits. kHitNone gives the dark
// backdrop of an open booth. The albedo is averaged over the pixel's footprint
// on the surface (4x4 rays meeting the tangent plane at the hit), as a camera
// pixel integrates light over its area: point samples alias the shirt's 2.5-cm
// stripes (under 4 px wide at the booth's distance), and then no resampling of
// a frame at sub-pixel positions could match them.
core::Bgr8 shade(const Scene& scene, const core::Intrinsics& k, const Hit& hit, int u, int v, double exposure);

// Shades a whole hit buffer into `out` (resized to fit).
void shade_image(const Scene& scene, const core::Intrinsics& k, const HitBuffer& hits, double exposure,
                 core::ColorImage& out);

}  // namespace boothscan::synth
