// tools/synth/true_motion.h — the ground truth of how the body moved over a
// rendered sequence: where the body surface behind a capture-frame pixel lies
// in another frame. Each part moves rigidly with its pose (its primitive's
// texture frame), so a point on it keeps its part-local coordinates; sway,
// a step or a turn are all in the poses.
#pragma once

#include <array>
#include <optional>
#include <vector>

#include "core/error.h"
#include "tools/synth/body_model.h"
#include "tools/synth/ray_cast.h"
#include "tools/synth/synth.h"

namespace boothscan::synth {

class TrueMotion {
 public:
  // `output` must be render_sequence(params) of the whole sequence. Errors:
  // InvalidInput for a capture_frame_only render or frames that disagree
  // with params.frames.
  static core::Result<TrueMotion> make(const SynthParams& params, const SynthOutput& output);

  // The surface point that the render without the occluders (truth.hidden_*)
  // shows at capture-frame pixel (x, y), carried to frame `frame` and
  // projected: that frame's pixel position (pixel centres are integers, as
  // the intrinsics put them), its depth there and its part. nullopt where that render shows
  // no body part there, the point falls behind the camera, or the pixel or
  // frame is out of range.
  struct Moved {
    std::array<double, 2> pixel;
    double z_m = 0;  // its depth in that frame
    Part part = Part::Background;
  };
  std::optional<Moved> pixel_in_frame(int x, int y, int frame) const;

 private:
  core::Intrinsics k_;
  Scene capture_;                 // the capture frame's primitives
  PrimitiveMask occluders_ = 0;   // left out, as the hidden render does
  std::vector<std::vector<Primitive>> frames_;
};

}  // namespace boothscan::synth
