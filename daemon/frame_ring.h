// daemon/frame_ring.h — the fixed ring of the last N depth+colour frame pairs
// and the capture slots a trigger freezes them into (DESIGN.md §4, §5).
//
// Memory: every frame lives in one of two pools (depth, colour) allocated in
// the constructor; nothing allocates afterwards. A frame is referred to by its
// pool index. The pools hold
//   ring_frames pairs in the ring + capture_frames pairs frozen in the capture
//   + staging frames per stream (read from a camera, waiting for the pairer),
// so the ring can keep filling while the worker still holds a capture.
// Freezing moves the newest pairs' indices out of the ring into the capture
// (no pixel is copied); releasing the capture returns them to the free lists.
//
// Use (one thread, the daemon loop):
//   int d = ring.acquire_depth();            // a free slot, -1 if none
//   camera.read(ring.depth(d)) -> Ok         // else ring.release_depth(d)
//   pairer.add_depth(d, t); for each event: ring.push_pair(d, c) / release_*()
//   Capture* c = ring.freeze(k, post);       // nullptr when fewer than k pairs or a capture is out
//   worker reads c->depth(i), c->color(i) while the loop keeps pushing pairs
//   ring.release_capture();                  // after the worker is done
// The frames of a frozen capture are not touched by the ring until
// release_capture(): the worker thread may read them without locking (the
// hand-over itself must be synchronised by the caller, see worker.h).
#pragma once

#include <cstdint>
#include <vector>

#include "core/frame.h"

namespace boothscan::daemon {

struct FrameRingParams {
  int ring_frames = 60;      // config: ring.frames, >= 1
  int capture_frames = 30;   // config: ring.capture_frames, 1..ring_frames
  int staging_frames = 17;   // per stream: pairer capacity * 2 + 1 covers pending + evicted + reading
  int depth_width = 640, depth_height = 480;  // slot capacity, pixels (the camera's size)
  int color_width = 640, color_height = 480;
};

class FrameRing;

// A frozen run of pairs, oldest first; index capture_index is the frame the
// trigger chose (the newest pair at trigger time).
class Capture {
 public:
  int size() const noexcept { return size_; }
  int capture_index() const noexcept { return capture_index_; }
  const core::DepthFrame& depth(int i) const noexcept;
  const core::ColorFrame& color(int i) const noexcept;

 private:
  friend class FrameRing;
  const FrameRing* ring_ = nullptr;
  std::vector<int> depth_slots_, color_slots_;  // reserved to capture_frames
  int size_ = 0;
  int capture_index_ = 0;
};

class FrameRing {
 public:
  explicit FrameRing(const FrameRingParams& params);
  FrameRing(const FrameRing&) = delete;
  FrameRing& operator=(const FrameRing&) = delete;

  const FrameRingParams& params() const noexcept { return params_; }
  // Bytes of pixel memory held by the pools (for the start-up log).
  std::size_t pixel_bytes() const noexcept;

  // A free slot for a camera to read into, or -1 when every slot is in use
  // (cannot happen while staging_frames covers the pairer; the caller then
  // drops the frame).
  int acquire_depth() noexcept;
  int acquire_color() noexcept;
  void release_depth(int slot) noexcept;
  void release_color(int slot) noexcept;
  core::DepthFrame& depth(int slot) noexcept { return depth_pool_[static_cast<std::size_t>(slot)]; }
  core::ColorFrame& color(int slot) noexcept { return color_pool_[static_cast<std::size_t>(slot)]; }
  const core::DepthFrame& depth(int slot) const noexcept { return depth_pool_[static_cast<std::size_t>(slot)]; }
  const core::ColorFrame& color(int slot) const noexcept { return color_pool_[static_cast<std::size_t>(slot)]; }

  // Appends a pair (the slots now belong to the ring); a full ring first
  // releases its oldest pair.
  void push_pair(int depth_slot, int color_slot) noexcept;
  int pairs() const noexcept { return count_; }
  std::uint64_t pairs_total() const noexcept { return pairs_total_; }
  // The i-th pair from the oldest (0 <= i < pairs()).
  const core::DepthFrame& ring_depth(int i) const noexcept;
  const core::ColorFrame& ring_color(int i) const noexcept;
  // Drops every pair of the ring (after a camera restart: time runs anew).
  void clear() noexcept;

  // Moves the newest min(frames, pairs()) pairs into the capture; the pair
  // `post_frames` from the newest is the capture frame. nullptr when a capture
  // is already out, or when the ring has fewer than post_frames + 1 pairs.
  // frames is clamped to capture_frames.
  const Capture* freeze(int frames, int post_frames) noexcept;
  bool capture_out() const noexcept { return capture_out_; }
  // Returns the capture's slots to the free lists. No-op when none is out.
  void release_capture() noexcept;

 private:
  friend class Capture;
  FrameRingParams params_;
  std::vector<core::DepthFrame> depth_pool_;
  std::vector<core::ColorFrame> color_pool_;
  std::vector<int> free_depth_, free_color_;      // stacks, reserved to the pool size
  std::vector<int> ring_depth_, ring_color_;      // circular, ring_frames long
  int head_ = 0;   // index of the oldest pair
  int count_ = 0;
  std::uint64_t pairs_total_ = 0;
  Capture capture_;
  bool capture_out_ = false;
};

}  // namespace boothscan::daemon
