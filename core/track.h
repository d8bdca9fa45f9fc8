// core/track.h — stage 11 "track": which earlier colour frame shows the
// surface each occluder hides in the capture frame (paper §6.1), and how the
// body moved between that frame and the capture frame.
//
// Reading of the paper. §6.1 tracks one hand-picked feature on the moving
// part with pyramidal Lucas-Kanade and follows a scouting point
// s = f + t·d (eq. 4: f the feature, d its image velocity, t larger than the
// part's width) through the frames; the occlusion frame is the first whose
// depth at s (or next to it) is non-zero, i.e. the part reaches the body, and
// the frame before it textures the hidden region. Here:
//  - the part is the one in front of hole k: its footprint in the capture
//    frame is the projection of hole k's faces (the hidden surface lies
//    exactly behind the occluding pixels). Features are picked automatically
//    (Shi-Tomasi corners inside that footprint, eroded) and tracked
//    BACKWARDS from the capture frame, frame by frame (the features are known
//    in the capture frame only);
//  - f = median of the tracked features, d = their motion toward the capture
//    frame over the next two frames (one frame's velocity is noise when the
//    arm eases in), t = the footprint's extent ahead of f along d + a margin;
//  - our depth has a booth behind the person, not zeros: "non-zero" reads as
//    "on the person": depth within a band around the hidden surface's depth
//    (the wall 1 m behind the body and "no data" are outside), judged on the
//    3x3 pixels around s;
//  - scanning backwards, the onset is the frame after the latest frame whose
//    scouting point is off the person; that latest off-person frame is the
//    source frame (the paper's "frame previous to the occlusion frame").
//    Scanning forward from frame 0 would stop at once when the resting hand
//    is already next to the hip.
// SourceRule::Visibility (the default) where every frame has depth: a hidden
// face is seen in frame k when frame k's depth around the projection of its
// corners and centroid (moved by the body's motion, below) is nowhere nearer
// than the face by visible_near_m nor farther by visible_far_m (or, where the
// filled patch lies too deep, shows a surface between it and the part: see
// depth_in_front()); each face takes the latest frame that saw it, or a frame
// up to phase_window_frames older that saw it too and whose pixel grid lies
// nearer the mapped point. The same test runs per pixel over the hole's
// region (its footprint and the surface behind its occluding part):
// recovered_pixel() gives it. The onset (paper: the frame the part reaches
// the body) is the first frame in which onset_min_px pixels around the
// part's tracked features are nearer, by part_margin_m, than the body the
// capture frame has there (the surface the part hides, or visible body at
// the hole's depth), after a frame with fewer; the oldest frame the part was
// tracked over the body when every feature was lost there; without tracked
// features, the earliest frame hiding onset_min_px region pixels that only
// older frames show. Where two parts share one hole (two crossed forearms,
// one occluder to the curtain stage), their features' motions tell them
// apart (core/part_split) and each part counts its own onset, over the
// hole's footprint and the visible body (HoleTrack::parts, face_part()).
// SourceRule::Displacement needs no depth: the latest frame in
// which the tracked part has moved off its own capture footprint.
//
// Sway: between a source frame and the capture frame the body drifts. For each
// (hole, source frame) features on the visible body around the hole (a ring
// outside the footprint, at the hidden surface's depth) are tracked directly
// capture -> source and an affine map (or a similarity, SwayModel) is fitted
// by least squares with two rounds of outlier rejection around the median
// translation (calib3d's RANSAC fits are not among our OpenCV modules); the
// median translation alone when few features survive. AffineDepth (the
// default) then fits, over the features kept, the affine map plus a term
// linear in each feature's capture depth: the parallax of a turn, which put
// the recovered colour of a turning belly a pixel off. Texture maps
// capture-frame projections of recovered vertices, at their depth, through it.
//
// Features and LK: core/lk_flow (corner selection and pyramidal LK of our
// own, bit-identical on arm64 and x86-64), pyramids built only around each
// hole's features: the points' bounding box grown by kLkSearchMarginPx,
// each on the pyramid levels its points are searched on.
//
// Fixed memory: built once from Limits (max_frames, max_width/height,
// max_triangles, max_holes); run() allocates nothing in this code. OpenCV
// allocates inside its morphology; the amount is constant per capture.
// (Measured: 24 allocations per warm run are still counted as ours, constant,
// down from 48 with OpenCV's LK; not traced yet.)
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <span>
#include <vector>

#include "core/disk_dilation.h"
#include "core/error.h"
#include "core/frame.h"
#include "core/limits.h"
#include "core/lk_flow.h"
#include "core/mesh.h"
#include "core/part_split.h"
#include "core/source_rule.h"
#include "core/sway_map.h"

namespace boothscan::core {

// The colour frames of one capture and how they relate to the mesh (a subset
// of CaptureView). Views must stay valid during run().
struct FrameSequence {
  Intrinsics depth_intrinsics;
  Intrinsics color_intrinsics;           // ignored when registration.registered
  Registration registration;
  std::span<const ColorView> colors;     // oldest first; empty views = missing frames
  std::span<const DepthView> depths;     // per colour frame where known (may be shorter, empty views allowed)
  int capture_index = 0;                 // the colour frame taken with the modelled depth
  // Optional: occluder id per hole (index k-1 for hole k), e.g. from the
  // bridge stage's loops. Empty: inferred from occluder vertices in front.
  std::span<const std::uint8_t> hole_occluder;
};

// Projects depth-camera points (metres) into the colour image and back.
// Registered: the depth intrinsics serve both images.
class CameraModel {
 public:
  CameraModel() = default;
  explicit CameraModel(const FrameSequence& frames);
  bool to_color(const OpenMesh::Vec3d& x_m, float& u, float& v) const noexcept;
  bool to_depth(const OpenMesh::Vec3d& x_m, float& u, float& v) const noexcept;
  // The depth pixel of colour pixel (u, v) on a surface z_m away (metres).
  void color_to_depth(float u, float v, double z_m, float& du, float& dv) const noexcept;
  int color_width() const noexcept { return color_.width; }
  int color_height() const noexcept { return color_.height; }

 private:
  Intrinsics depth_, color_;
  bool registered_ = true;
  double r_[9]{1, 0, 0, 0, 1, 0, 0, 0, 1}, t_[3]{};
};

inline constexpr int kMaxHoleFeatures = 64, kMaxBorderFeatures = 128;
// The 8 pixel steps (dx, dy) searched for the nearest body pixel around a hidden one.
inline constexpr int kEightDirections[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {-1, 1}, {1, -1}, {-1, -1}};

// Similarity and Affine: image-plane maps; AffineDepth: affine plus parallax
// (SwayMap::dz), fitted where the body ring spans some depth.
enum class SwayModel : std::uint8_t { Similarity, Affine, AffineDepth };

struct TrackParams {
  // Default measured on the synth scenarios (tests/quality/texture_quality_test.cpp
  // prints the comparison).
  SourceRule rule = SourceRule::Visibility;  // config: core.track.source_rule
  // Per hole, on the occluding part (at most kMaxHoleFeatures). Measured on
  // the 36 recordings of tools/texture_seeds.sh: 24 gives the same figures
  // as 40 (the onsets and every colour row) in 10-20 % less tracking time on
  // one and two occluders; 16 loses 6 of both-arms' 24 onsets.
  int max_features = 24;
  int max_border_features = 80;         // per hole, on the body around it (at most kMaxBorderFeatures)
  double feature_quality = 0.01;        // corner score relative to the best (goodFeaturesToTrack's qualityLevel)
  double feature_min_distance_px = 4;
  int window_px = 21;                   // LK window of the part's features (odd; an even value takes the next odd)
  // LK window of the border features (sway). Their ring starts ring_inner_px
  // from the footprint, so a wide window reaches over the occluding part,
  // which moves otherwise. Measured on the 36 recordings of
  // tools/texture_seeds.sh (occluder-like mean, all / both-arms with sway /
  // arm-across with sway): 21 px 1.22 / 2.65 / 1.21 %, 19 px 1.17 / 2.00 /
  // 1.24 %, 17 px 1.21 / 2.06 / 1.63 %, 15 px 1.26 / 2.31 / 1.45 %.
  int sway_window_px = 19;
  int pyramid_levels = 2;               // LK max level (2 reaches 21 / 2 x 4 = 40 px, past the 16-px search margin)
  float max_track_error = 30.f;         // LK error (mean abs difference) above this = lost
  int footprint_erode_px = 3;           // features at least this far inside the footprint
  int ring_inner_px = 6, ring_outer_px = 24;  // body ring around the footprint for sway
  double scout_margin_px = 2;           // t = footprint extent ahead of f + this
  double body_band_near_m = 0.5;        // "on the person": depth within [z_min - near, z_max + far]
  double body_band_far_m = 0.3;         // of the hidden surface
  // Visibility: frame k sees a face when its depth around the face's
  // projection is nowhere nearer than the face by visible_near_m (nothing in
  // front: the occluder is several cm in front of the body) nor farther by
  // visible_far_m. Asymmetric because a filled patch is smoother than the
  // body (belly and chest bulge toward the camera under an arm).
  double visible_near_m = 0.04;
  double visible_far_m = 0.08;
  // Where frame k's depth there is nearer than the face by more than
  // same_colour_near_m (but within visible_near_m), frame k must also show
  // a colour other than the capture frame's (the occluder's) at that pixel:
  // an L1 difference (sum of three 8-bit channels) above same_colour_l1.
  // 12 per channel: about four times the difference two frames' colour
  // noise alone gives.
  double same_colour_near_m = 0.01;
  int same_colour_l1 = 36;
  // The occluding part in the capture frame: capture depth nearer than the
  // hidden surface by part_margin_m, connected to the part's curtain vertices
  // or to the hole, within part_search_px of the hole.
  double part_margin_m = 0.04;
  int part_search_px = 100;
  // Visibility: faces no depth saw take the scout's source frame instead of
  // the colour around them. Off: measured worse on synth (the scout's onset
  // comes late when the arm eases in, and its frame still shows the arm).
  bool unseen_from_scout = false;
  // Visibility: the onset is the first frame with this many part pixels over
  // the hidden surface (or, untracked, hiding this many region pixels only
  // older frames show); a region is done when its unseen count stays put for
  // stable_frames frames after the part has uncovered some of it.
  int onset_min_px = 20;
  int overlap_radius_px = 6;            // the part around each tracked feature, for the onset
  int stable_frames = 4;
  // Visibility: a frame mapped half a pixel off its grid gives texels that
  // blend neighbouring pixels (the viewer samples bilinearly), which on a
  // fine check turns a stripe's edge into the colour of neither side. Of the
  // frames that saw a pixel (or face) up to phase_window_frames older than
  // the latest, the one whose grid lies nearest the mapped point is taken,
  // where nearer by phase_min_gain_px (|dx| + |dy|); 0 frames: the latest.
  int phase_window_frames = 4;
  double phase_min_gain_px = 0.1;
  bool compensate_sway = true;          // map recovered UVs through the body's motion
  SwayModel sway_model = SwayModel::AffineDepth;  // measured best (same test)
  int min_sway_features = 6;            // below: median translation; below 3: identity
  // Border features are searched for from where the next later frame showed
  // them, from this pyramid level down; -1: from their capture position over
  // every level (the answers agree within LK's convergence where both find
  // the feature; about three times the Newton steps).
  int sway_search_level = 0;
  // Features on the occluding part are searched for where their motion over
  // the two tracked frames before puts them, from this level down; -1: from
  // where the frame before showed them, over every level.
  int part_search_level = 1;
  // The part's LK windows count only pixels within this depth of the
  // feature's own (registered colour); 0: every pixel.
  double part_support_band_m = 0.05;
  double sway_min_depth_span_m = 0.02;  // AffineDepth: features spanning less depth (10th-90th %) fit no parallax
  // Visibility: the part's features split into two parts when their motions
  // (each from the capture frame back to the oldest frame it was tracked
  // into) say so (PartSplitParams); each part then counts its own onset.
  bool split_parts = true;
  PartSplitParams part_split;
};

// Warnings: the input was poor but a valid result was still produced.
enum TrackWarning : std::uint32_t {
  kTrackSingleFrame = 1u << 0,      // no colour frame but the capture frame: nothing recovered
  kTrackMissingFrames = 1u << 1,    // empty colour views were skipped
  kTrackFrameSize = 1u << 2,        // colour frames of another size were skipped
  kTrackNoFrameDepth = 1u << 3,     // rule needs per-frame depth, none given: Displacement used
  kTrackFeaturesLost = 1u << 4,     // a hole's features were all lost before a source frame was found
  kTrackNoFeatures = 1u << 5,       // no trackable feature on a hole's occluding part
  kTrackNoSource = 1u << 6,         // a hole has no source frame (its faces are unseen)
  kTrackUnseenFaces = 1u << 7,      // some recovered faces were seen by no frame
  kTrackNoCaptureColor = 1u << 8,   // the capture frame's colour is missing (or capture_index out of range)
  kTrackFewerFrames = 1u << 9,      // fewer colour frames than depth frames
};
// One line per warning bit set, e.g. "only the capture frame: hidden surface not recovered".
const char* track_warning_text(TrackWarning bit) noexcept;

struct HoleTrack {
  int hole = 0;               // 1..
  int occluder = 0;           // occluder id in front of it (0 = unknown)
  int faces = 0;              // faces of the hole
  int footprint_px = 0;       // pixels of the footprint in the capture colour frame
  int features = 0;           // picked on the occluding part
  int features_alive = 0;     // still tracked at the last frame tracked
  int border_features = 0;    // picked on the body around it
  int onset_frame = -1;       // scouting point reaches the body (-1 = not found)
  int source_frame = -1;      // Scout/Displacement: the frame used (-1 = none)
  int scout_frame = -1;       // the frame before the onset (the scouting point's source frame)
  int faces_unseen = 0;       // faces no frame saw
  float sway_px = 0;          // displacement the sway map gives at the footprint's centre (source frame)
  // Visibility: occluding parts told apart within the hole by their motion
  // (core/part_split: two crossed forearms), each with the onset of its own
  // features and the hole's faces behind it (Tracker::face_part()). The
  // arrays are set only when parts > 1; part_onset() and part_face_count()
  // answer for either.
  int parts = 1;
  int part_onset_frame[kMaxHoleParts]{-1, -1};
  int part_faces[kMaxHoleParts]{0, 0};
  int part_onset(int p) const noexcept { return parts > 1 ? part_onset_frame[p] : onset_frame; }
  int part_face_count(int p) const noexcept { return parts > 1 ? part_faces[p] : faces; }
};

struct TrackStats {
  int frames = 0;             // usable colour frames
  int frames_tracked = 0;     // frames the features were followed through
  int holes = 0;
  int recovered_faces = 0;    // hidden faces given a source frame
  int unseen_faces = 0;
  SourceRule rule_used = SourceRule::Scout;
  std::uint32_t warnings = 0; // TrackWarning bits
};

class Tracker {
 public:
  explicit Tracker(const Limits& limits);

  // Chooses the source frame of every hidden face (hole >= 1) of `mesh`.
  // Poor input (one frame, missing or odd-sized frames, no per-frame depth,
  // lost features) gives warnings and unseen faces, never an error.
  // Errors: LimitExceeded (mesh or images beyond the Limits, naming the key),
  // InvalidInput (invalid depth intrinsics), Internal (OpenCV threw).
  Result<TrackStats> run(const Mesh& mesh, const FrameSequence& frames, const TrackParams& params);

  // Results of the last run(), valid until the next.
  // Per face idx(): -1 = seen in the capture frame (hole 0), -2 = hidden and
  // unseen, k >= 0 = the colour frame that shows it.
  std::span<const std::int16_t> face_frame() const noexcept { return {face_frame_.data(), n_faces_}; }
  std::span<const HoleTrack> holes() const noexcept { return {holes_.data(), n_holes_}; }
  // Per face idx(): the part of its hole in front of it (HoleTrack::parts;
  // 0 for every face of a hole of one part, and for visible faces).
  std::span<const std::uint8_t> face_part() const noexcept { return {face_part_.data(), n_faces_}; }
  // Capture-frame colour pixels -> frame `frame` colour pixels around hole `hole`.
  const SwayMap& motion(int hole, int frame) const noexcept;
  const CameraModel& camera() const noexcept { return camera_; }
  // True when capture-frame colour pixel (x, y) shows visible body near hole
  // `hole`'s depth, away from every occluding part (after a run() that found
  // holes and had the capture colour).
  bool body_texel(int hole, int x, int y) const noexcept;
  // The recovery rule at one capture-frame colour pixel (x, y) of a hidden
  // region (a hole's footprint or the surface behind its occluding part):
  // true with the source frame and the pixel there that shows its surface;
  // where no frame saw it, the capture frame and the nearest visible body
  // texel (as core/texture colours unseen faces); false outside every region
  // (frame = -1) or where not even that was found (-2).
  // What core/texture_metrics measures at ground-truth hidden pixels, so the
  // figure does not depend on how much of the hole the geometry filled.
  bool recovered_pixel(int x, int y, int& frame, float& fx, float& fy) const noexcept;
  // The depth (metres) that frame `frame`'s `depth` measures where capture-
  // frame colour pixel (cu, cv_) of hole `hole`, at z_m, lies in that frame
  // (through motion()): the median of the 3x3 measured depths there when all
  // lie within the last run's visibility band around z_m (TrackParams::
  // visible_near_m, visible_far_m), else z_m. The sway map's parallax term
  // needs the surface's depth; a filled patch can lie centimetres off it.
  float observed_depth(int hole, int frame, DepthView depth, float cu, float cv_, float z_m) const noexcept;
  // Colour-frame projection of every vertex (capture geometry), by idx().
  std::span<const OpenMesh::Vec2f> vertex_color_px() const noexcept { return {vpx_.data(), n_vertices_}; }

 private:
  Result<TrackStats> run_impl(const Mesh& mesh, const FrameSequence& frames, const TrackParams& params);
  Result<void> build_footprints(const Mesh& mesh, const FrameSequence& frames, const TrackParams& params,
                                TrackStats& stats);
  Result<void> pick_features(const Mesh& mesh, const TrackParams& params);
  int build_part(const Mesh& mesh, std::size_t k, const cv::Rect& roi, const TrackParams& params);
  // Frame `frame`'s grey levels and pyramid into slot `slot`, around the
  // points tracked into it (the capture frame: around every feature), each
  // area on the levels its points are searched on; n_processed frames are
  // tracked before it.
  bool build_pyramid(const ColorView& color, int slot, int frame, int n_processed, const TrackParams& params);
  // The occluding parts' LK inputs for the next frame (feat_in_, feat_guess_,
  // feat_ref_mm_), given the n_processed frames tracked so far: lost
  // features and those of finished holes are not tracked (a non-finite point
  // is skipped); the others start where their motion over the two tracked
  // frames before puts them (TrackParams::part_search_level) and count only
  // the window pixels near their own depth (part_support_band_m). Returns
  // the support for lk_track (empty: every pixel counts).
  LkSupport prepare_part_search(const FrameSequence& frames, int n_processed, const TrackParams& params);
  // Whether hole k's border features are searched for in `frame` from where
  // the frame after it found them (on sway_search_level only), not from
  // their capture position over every level. fit_motion() searches so, and
  // build_pyramid() builds the levels for it.
  bool border_guessed(std::size_t k, int frame, const TrackParams& params) const noexcept {
    return params.sway_search_level >= 0 && guess_frame_[k] == frame + 1;
  }
  bool fit_motion(int hole, int frame, int pyramid_slot, const TrackParams& params);
  bool on_body(DepthView depth, float u, float v, int hole) const noexcept;
  // Whether the capture pixel at the face's centroid maps nearer a pixel
  // centre (|dx| + |dy|) in frame `frame` than in frame `taken`, by
  // phase_min_gain_px; false where the face does not project.
  bool nearer_grid(const Mesh& mesh, Mesh::FaceHandle fh, int hole, int frame, int taken,
                   const TrackParams& params) const noexcept;
  // Where capture-frame colour pixel (cu, cv_) at z_m (metres) lies in a frame
  // mapped by `a`: that frame's colour pixel (mu, mv) and depth pixel (px, py).
  void frame_pixel(float cu, float cv_, double z_m, const SwayMap& a, float& mu, float& mv, int& px,
                   int& py) const noexcept;
  // The measured depths (mm, into out_mm) of the 3x3 depth pixels around
  // where capture-frame colour pixel (cu, cv_) at z_m (metres) lies in a frame
  // mapped by `a` ((mu, mv): that frame's colour pixel); their count, or -1
  // when one of them is nearer than z_m - near_m or farther than z_m + far_m.
  int depth_window(float cu, float cv_, double z_m, const SwayMap& a, DepthView depth, double near_m, double far_m,
                   std::uint16_t (&out_mm)[9], float& mu, float& mv) const noexcept;
  // The visibility test (TrackParams::visible_*, same_colour_*); when it
  // passes and seen_z_m is given, the median measured depth there (metres).
  bool point_seen(float cu, float cv_, double z_m, const SwayMap& a, DepthView depth, ColorView color,
                  const TrackParams& params, float* seen_z_m = nullptr) const noexcept;
  // Where capture-frame pixel (cu, cv_) of a hidden region without a filled
  // face, taken at z_m, meets frame `depth` (mapped by a): that depth
  // (metres) when it is farther than z_m by visible_far_m up to
  // body_band_far_m, else 0.
  float depth_behind(float cu, float cv_, float z_m, const SwayMap& a, DepthView depth,
                     const TrackParams& params) const noexcept;
  // The depth (metres) frame `a`'s `depth` measures where capture-frame
  // colour pixel (cu, cv_) at z_m lies, when it is nearer than z_m by more
  // than visible_near_m yet farther than what the capture frame has in front
  // of it there (the part) by more than part_margin_m; else 0.
  float depth_in_front(float cu, float cv_, float z_m, const SwayMap& a, DepthView depth,
                       const TrackParams& params) const noexcept;
  int update_region(int hole, int frame, DepthView depth, ColorView color, const TrackParams& params);
  // Pixels around the tracked features of hole `hole` (of part `part`; -1:
  // every part) in frame `frame` nearer than the body the capture frame has
  // there, by part_margin_m: the onset's count.
  int part_overlap(int hole, int frame, DepthView depth, const TrackParams& params, int part = -1);
  // The onset from per-frame overlap counts (index: frame; -1 = not looked
  // at): the first frame with onset_min_px after one with fewer, or where
  // every feature was lost over the body the frame it was last seen; -1.
  int overlap_onset(std::size_t h, const int* overlap, int n_processed, const TrackParams& params) const noexcept;
  // Splits hole h's features into parts (HoleTrack::parts) and gives each
  // part its onset and faces.
  void split_hole_parts(const Mesh& mesh, std::size_t h, const FrameSequence& frames, int n_processed,
                        const TrackParams& params);
  bool face_seen(const Mesh& mesh, Mesh::FaceHandle fh, int hole, int frame, DepthView depth, ColorView color,
                 const TrackParams& params) const noexcept;
  float footprint_extent(int hole, float fx, float fy, float dx, float dy) const noexcept;
  float surrounding_depth(const cv::Mat& part_mask, const cv::Rect& roi, int x, int y, std::size_t k) const noexcept;
  // Depth z_m (metres) in the band of hole k's visible body: 5 cm nearer
  // than its filled patch to 10 cm farther (not the arm, not the wall).
  bool at_body_depth(std::size_t k, float z_m) const noexcept;

  Limits limits_;
  std::size_t max_faces_, max_vertices_, max_holes_, max_frames_;
  CameraModel camera_;
  int width_ = 0, height_ = 0;  // colour frame size of this run
  float band_near_ = 0.5f, band_far_ = 0.3f;
  double visible_near_m_ = 0.04, visible_far_m_ = 0.08;  // TrackParams of the last run

  // Images (full size at construction; headers of the run's size view them).
  cv::Mat grey_buf_[3];
  cv::Mat hole_map_buf_, mask_buf_, ring_buf_, tmp_buf_, inner_buf_, zvis_buf_;
  std::vector<cv::Rect> hole_roi_;             // footprint bounding box per hole
  std::vector<LkPyramid> pyramid_;   // 0 = capture, 1/2 ping-pong
  CornerSelector corner_selector_;
  DiskDilation dilation_;
  LkTemplates border_templates_;     // the capture frame's windows of the border features
  std::vector<cv::Rect> lk_rois_, grey_rois_;  // up to three per hole: where the points are (+ margin), and its grey area
  std::vector<int> lk_tops_;                   // per lk_rois_: the highest pyramid level it is built on
  std::vector<cv::Rect> border_box_;           // per hole: border features' last tracked bounding box
  cv::Mat erode_kernel_, ring_inner_kernel_, ring_outer_kernel_;
  int kernel_sizes_[3]{-1, -1, -1};

  // Mesh data.
  std::size_t n_faces_ = 0, n_vertices_ = 0, n_holes_ = 0;
  std::vector<std::int16_t> face_frame_;
  std::vector<std::int16_t> face_first_;        // Visibility: the latest frame that saw each face
  std::vector<OpenMesh::Vec2f> vpx_;
  std::vector<std::uint8_t> vok_;            // projection valid
  std::vector<std::uint16_t> vhole_;         // hole of the first hidden face using the vertex
  std::vector<int> hole_vertex_start_;       // counting sort of vertices by hole (size max_holes+2)
  std::vector<int> hole_vertices_;
  std::vector<int> hole_face_start_;         // hidden faces of hole k: hole_faces_[start[k-1], start[k]) (size max_holes+1)
  std::vector<int> hole_face_cursor_;        // scratch of that counting sort (size max_holes)
  std::vector<int> hole_faces_;              // face indices, by hole, in mesh order (size max_faces)

  // Per hole.
  std::vector<HoleTrack> holes_;
  std::vector<float> hole_zmin_, hole_zmax_, hole_zmed_;
  std::vector<int> feat_start_, border_start_;  // ranges into the point arrays (size max_holes+1)
  std::vector<std::uint8_t> hole_done_;
  std::vector<int> guess_frame_;  // per hole: the frame border_guess_ holds (NaN: lost there)
  std::vector<cv::Point2f> hole_f_;             // median feature per (hole, frame): max_holes x max_frames
  std::vector<int> votes_;                      // occluder votes per hole: max_holes x 256
  std::vector<int> processed_;                  // frames tracked, newest first
  std::vector<SwayMap> motion_;                 // max_holes x max_frames
  std::vector<std::uint8_t> motion_valid_;

  // Points.
  std::vector<cv::Point2f> feat_capture_, feat_prev_, feat_next_;
  std::vector<std::uint8_t> feat_alive_, lk_status_;
  std::vector<float> lk_err_;
  std::vector<cv::Point2f> feat_in_, feat_guess_;  // lk_track's input and guesses, per feature
  std::vector<float> feat_ref_mm_;                 // each feature's depth in the frame tracked from
  std::vector<cv::Point2f> feat_before_;        // positions in the tracked frame before feat_prev_'s
  std::vector<cv::Point2f> feat_track_;         // per (feature, frame): where it was tracked (NaN: not)
  std::vector<std::uint8_t> feat_part_;         // per feature: its part (split_hole_parts)
  std::vector<int> part_overlap_at_;            // per (hole, part, frame), as overlap_at_
  std::vector<std::uint8_t> face_part_;
  std::vector<cv::Point2f> border_capture_, border_frame_, border_guess_, fit_src_, fit_dst_;
  std::vector<float> border_z_, fit_z_;  // capture depth (m) of each border feature, of each pair fitted
  std::vector<cv::Point2f> corners_;
  std::vector<float> scratch_x_, scratch_y_;
  // The occluding part per hole: mask (ROI of the run), flood queue, and up to
  // kPartSamples of its pixels (for its extent along a direction).
  static constexpr int kPartSamples = 256;
  cv::Mat part_buf_;
  // Hidden regions per capture pixel: hole id (0 = none), source frame (-1 /
  // -2 as face_frame()), hidden depth (metres).
  cv::Mat region_buf_, src_map_buf_, zhid_buf_;
  cv::Mat seen_first_buf_;  // Visibility: the latest frame that saw each region pixel (CV_16S)
  cv::Mat stamp_buf_;                      // part_overlap(): pixel already counted for (frame, hole)
  std::vector<cv::Rect> region_roi_;
  bool regions_ready_ = false;
  int capture_index_ = -1;
  std::vector<int> overlap_at_;            // part pixels over the body per (hole, frame), -1 = not looked at
  std::vector<int> left_at_;               // unseen region pixels per (hole, frame), -1 = not looked at
  std::vector<int> stable_, prev_left_, oldest_, first_left_;
  static constexpr int kUnseenSearchPx = 80;  // as TextureParams::unseen_search_px
  static constexpr int kSurroundSearchPx = 40;  // surrounding_depth(): how far to look for the visible body
  std::vector<int> queue_;
  std::vector<cv::Point2f> part_pts_;
  std::vector<int> part_n_;
  DepthView capture_depth_;
  ColorView capture_color_;
};

}  // namespace boothscan::core
