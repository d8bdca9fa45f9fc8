// core/texture_metrics.h — colour quality of a textured mesh against ground
// truth (synth): the recovered region against the true hidden colour, the
// visible region against the true visible colour. An evaluation tool, not part
// of a capture: it allocates freely.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "core/error.h"
#include "core/frame.h"
#include "core/mesh.h"
#include "core/metrics.h"
#include "core/obj_writer.h"
#include "core/track.h"

namespace boothscan::core {

// Ground truth of the capture frame on the depth camera's pixel grid
// (colour registered to it, as synth renders).
struct TextureTruth {
  Intrinsics intrinsics;
  ColorView visible_color;   // noise-free colour as captured (the occluder where it is in front)
  ColorView hidden_color;    // colour with the occluding parts left out
  GreyView labels;           // part per pixel, 0 = not the person
  GreyView hidden_labels;    // labels of the render without the occluders
  std::uint64_t occluder_labels = 0;  // bit i: label i is an occluding part
  // Optional, per occluder o: its parts (bit i = label i) and the first frame
  // it hides the body (-1 = never). For the onset check.
  std::span<const std::uint64_t> occluder_parts;
  std::span<const int> onset_frames;
};

struct TextureQuality {
  // Recovered region: ground-truth hidden pixels (the truth has an occluder
  // in front of body there, at least edge_margin_px from a label change) that
  // a recovered (hole >= 1) face covers; the texel its UVs give is compared to
  // the true hidden colour. Mean absolute error per channel (B, G, R) and
  // their mean, 8-bit levels. Pixels of the hidden truth no recovered face
  // covers are counted in hidden_truth_px, not in the error: the figure
  // measures the texture, not how much of the hole the geometry filled.
  double recovered_mae[3]{}, recovered_mae_mean = 0;
  int recovered_px = 0;
  int hidden_truth_px = 0;      // all ground-truth hidden pixels (the coverage denominator)
  // Share of recovered texels closer (L1) to the occluder's colour than to the
  // true hidden colour, over pixels where those two differ by more than
  // distinct_l1 (elsewhere "closer" means nothing).
  double occluder_like_fraction = 0;
  int distinct_px = 0;
  // Visible region: pixels whose nearest face is hole 0 and the truth is the person.
  double visible_mae[3]{}, visible_mae_mean = 0;
  int visible_px = 0;
};

struct TextureMetricsParams {
  int distinct_l1 = 45;
  int edge_margin_px = 1;  // pixels this near a label change are skipped (antialiasing of the truth)
};

// The recovered region measured independently of the geometry: at every
// ground-truth hidden pixel (as in evaluate_texture) the colour the recovery
// rule of the last `track.run()` gives there (Tracker::recovered_pixel: the
// source frame's colour, bilinear, at the sway-mapped pixel) against the true
// hidden colour. Fills recovered_*, occluder_like_fraction, distinct_px,
// recovered_px (pixels the rule gave a colour) and hidden_truth_px of the
// result; the visible fields stay 0. The colour frames are registered to the
// truth's grid. Errors: InvalidInput (missing truth images).
//
// `where`, when given, sees each pixel the rule gave a colour (its frame and
// point in that frame's colour pixels) before it is sampled: it may move the
// point, or return false to leave the pixel out of recovered_* and the
// occluder-like share (it stays in hidden_truth_px). So another registration
// is measured on the same pixels by the same rules
// (tests/quality/sway_registration_test.cpp: synth's true motion).
using RecoveryPoint = std::function<bool(int x, int y, int frame, float& fx, float& fy)>;
Result<TextureQuality> evaluate_recovery(const Tracker& track, std::span<const ColorView> colors,
                                         const TextureTruth& truth, const TextureMetricsParams& params = {},
                                         const RecoveryPoint& where = {});

// The truth occluder (index into truth.occluder_parts) in front of hidden
// region `hole` of `mesh` (part >= 0: its faces with face_part[idx] == part,
// as Tracker::face_part()): the one whose parts the truth labels show at
// most of the region's face centroids; -1 when none.
int truth_occluder_of_region(const Mesh& mesh, int hole, const TextureTruth& truth,
                             std::span<const std::uint8_t> face_part = {}, int part = -1);

// Per truth occluder (as truth.onset_frames): the onset of the region, or
// part of one, with the most faces in front of which it stands
// (truth_occluder_of_region); -2 where no region is.
std::vector<int> onsets_per_truth_occluder(const Mesh& mesh, const Tracker& track, const TextureTruth& truth);

// Everything --evaluate prints: the visible colour error of the model
// (evaluate_texture), the recovered region by the recovery rule
// (evaluate_recovery), and per truth occluder the onset of its largest region
// or part of one (track.holes(), matched by truth_occluder_of_region) against
// the truth's.
Result<TextureReport> evaluate_scan_texture(const Mesh& mesh, const MeshTexturing& texturing, const Tracker& track,
                                            std::span<const ColorView> colors, const TextureTruth& truth);

// Rasterises `mesh` (camera frame, metres) into the truth's grid and samples
// every face's texture (bilinear) at its interpolated UV. Errors: InvalidInput
// (missing truth images, sizes disagreeing with the intrinsics, texturing spans
// shorter than the faces).
Result<TextureQuality> evaluate_texture(const Mesh& mesh, const MeshTexturing& texturing, const TextureTruth& truth,
                                        const TextureMetricsParams& params = {});

}  // namespace boothscan::core
