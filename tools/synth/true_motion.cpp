#include "tools/synth/true_motion.h"

#include <string>

namespace boothscan::synth {

core::Result<TrueMotion> TrueMotion::make(const SynthParams& params, const SynthOutput& output) {
  if (params.capture_frame_only || static_cast<int>(output.frames.size()) != params.frames)
    return core::fail(core::Errc::InvalidInput, "true motion: needs the whole sequence (" +
                                                    std::to_string(params.frames) + " frames), the output has " +
                                                    std::to_string(output.frames.size()));
  TrueMotion m;
  m.k_ = output.intrinsics;
  const Placement placement{params.distance_m, params.camera_height_m};
  for (const SynthFrame& f : output.frames) m.frames_.push_back(build_body(params.body, f.pose, placement));
  m.capture_.primitives = m.frames_.back();
  for (const OccluderTruth& o : output.truth.occluders) m.occluders_ |= mask_of(m.capture_.primitives, o.parts);
  return m;
}

std::optional<TrueMotion::Moved> TrueMotion::pixel_in_frame(int x, int y, int frame) const {
  if (x < 0 || y < 0 || x >= k_.width || y >= k_.height || frame < 0 || frame >= static_cast<int>(frames_.size()))
    return std::nullopt;
  const Hit hit = cast_pixel(capture_, k_, x, y, occluders_);
  if (hit.id >= capture_.primitives.size()) return std::nullopt;  // booth or nothing
  const Primitive& here = capture_.primitives[hit.id];
  const Vec3 p = pixel_ray(k_, x, y) * hit.z_m;
  const Vec3 local = here.tex_axes.transposed() * (p - here.tex_origin);
  // build_body is deterministic: primitive i is the same part in every frame.
  const Primitive& there = frames_[static_cast<std::size_t>(frame)][hit.id];
  const Vec3 q = there.tex_origin + there.tex_axes * local;
  if (!(q.z > 1e-6)) return std::nullopt;
  return Moved{{k_.fx * q.x / q.z + k_.cx, k_.fy * q.y / q.z + k_.cy}, q.z, here.part};
}

}  // namespace boothscan::synth
