// tools/synth/writer.h — writes a rendered sequence as a recording directory
// (DESIGN.md §2, through core::RecordingWriter) with its ground truth beside it:
//
//   DIR/recording.json, depth/, color/ (+ depth/background.png for wall booths)
//   DIR/truth/labels.png          8-bit Part ids of the capture frame (0 = not the person)
//   DIR/truth/visible_depth.png   16-bit mm, noise-free depth of the capture frame
//   DIR/truth/visible_color.png   noise-free colour of the capture frame
//   DIR/truth/hidden_depth.png    16-bit mm, the capture frame without the occluders
//   DIR/truth/hidden_color.png    its colour (same exposure, no noise)
//   DIR/truth/hidden_labels.png   its labels
//   DIR/truth/depth8/NNNNNN.png   --depth-8bit only: the camera's 8-bit codes (near = bright)
//   DIR/truth/truth.json          every parameter, intrinsics, label names, occluders with
//                                 onset frames, per-frame poses, the depth encoding
//
// With depth_8bit the recording's depth PNGs hold v = mm / step (scale_mm = step),
// so value * scale_mm = mm as the format defines; truth.json states the mapping.
#pragma once

#include <filesystem>
#include <string>

#include "core/error.h"
#include "tools/synth/synth.h"

namespace boothscan::synth {

// truth.json's text for a rendered sequence.
std::string truth_json(const SynthParams& params, const SynthOutput& output);

// Writes `output` (rendered from `params`) into `dir` (created if needed; files
// of an earlier run are overwritten). Errors: Io / InvalidInput from the writers,
// naming the file; InvalidInput for a params.capture_frame_only render.
core::Result<void> write_synth_output(const SynthParams& params, const SynthOutput& output,
                                      const std::filesystem::path& dir);

// render_sequence + write_synth_output.
core::Result<void> write_synth_recording(const SynthParams& params, const std::filesystem::path& dir);

}  // namespace boothscan::synth
