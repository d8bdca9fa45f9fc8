// tools/synth/truth.h — ground truth of a synth recording, as core/metrics
// wants it: from a SynthOutput in memory or read back from DIR/truth/.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "core/error.h"
#include "core/frame.h"
#include "core/metrics.h"
#include "core/texture_metrics.h"
#include "tools/synth/synth.h"

namespace boothscan::synth {

// Bit i set when label i is a part of some occluder.
std::uint64_t occluder_label_mask(const SynthTruth& truth) noexcept;

// Views into `output` (valid while it lives). `parts` receives the part mask
// per occluder and `onsets` their onset frames (the TextureTruth spans view them).
core::GroundTruth ground_truth(const SynthOutput& output);
core::TextureTruth texture_truth(const SynthOutput& output, std::vector<std::uint64_t>& parts,
                                 std::vector<int>& onsets);

struct LoadedTruth {
  core::Intrinsics intrinsics;
  int capture_frame = 0;
  core::GreyImage labels, hidden_labels;
  core::DepthImage visible_depth_mm, hidden_depth_mm;
  core::ColorImage visible_color, hidden_color;
  std::uint64_t occluder_labels = 0;
  std::vector<int> onset_frames;  // per occluder, -1 = never
  std::vector<std::uint64_t> occluder_parts;  // per occluder: bit i = label i is one of its parts

  core::GroundTruth view() const;
  core::TextureTruth texture_view() const;
};

// Reads truth.json and the images `boothscan synth` writes into a truth/
// directory. Errors: Io (missing files), InvalidInput (malformed truth.json,
// images of the wrong size), each naming the file.
core::Result<LoadedTruth> load_truth(const std::filesystem::path& truth_dir);

}  // namespace boothscan::synth
