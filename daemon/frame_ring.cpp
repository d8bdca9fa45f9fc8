#include "daemon/frame_ring.h"

#include <algorithm>

namespace boothscan::daemon {

const core::DepthFrame& Capture::depth(int i) const noexcept {
  return ring_->depth(depth_slots_[static_cast<std::size_t>(i)]);
}
const core::ColorFrame& Capture::color(int i) const noexcept {
  return ring_->color(color_slots_[static_cast<std::size_t>(i)]);
}

FrameRing::FrameRing(const FrameRingParams& params) : params_(params) {
  params_.ring_frames = std::max(params_.ring_frames, 1);
  params_.capture_frames = std::clamp(params_.capture_frames, 1, params_.ring_frames);
  params_.staging_frames = std::max(params_.staging_frames, 1);
  const auto pool = static_cast<std::size_t>(params_.ring_frames + params_.capture_frames + params_.staging_frames);
  depth_pool_.resize(pool);
  color_pool_.resize(pool);
  free_depth_.reserve(pool);
  free_color_.reserve(pool);
  for (std::size_t i = 0; i < pool; ++i) {
    depth_pool_[i].depth_mm.allocate(params_.depth_width, params_.depth_height);
    color_pool_[i].bgr.allocate(params_.color_width, params_.color_height);
    // Pushed in reverse so slot 0 is handed out first (easier to read in a debugger).
    free_depth_.push_back(static_cast<int>(pool - 1 - i));
    free_color_.push_back(static_cast<int>(pool - 1 - i));
  }
  ring_depth_.assign(static_cast<std::size_t>(params_.ring_frames), -1);
  ring_color_.assign(static_cast<std::size_t>(params_.ring_frames), -1);
  capture_.ring_ = this;
  capture_.depth_slots_.reserve(static_cast<std::size_t>(params_.capture_frames));
  capture_.color_slots_.reserve(static_cast<std::size_t>(params_.capture_frames));
}

std::size_t FrameRing::pixel_bytes() const noexcept {
  std::size_t bytes = 0;
  for (const auto& f : depth_pool_) bytes += f.depth_mm.capacity() * sizeof(std::uint16_t);
  for (const auto& f : color_pool_) bytes += f.bgr.capacity() * sizeof(core::Bgr8);
  return bytes;
}

int FrameRing::acquire_depth() noexcept {
  if (free_depth_.empty()) return -1;
  const int slot = free_depth_.back();
  free_depth_.pop_back();
  return slot;
}

int FrameRing::acquire_color() noexcept {
  if (free_color_.empty()) return -1;
  const int slot = free_color_.back();
  free_color_.pop_back();
  return slot;
}

// push_back never reallocates: every slot is either free, in the ring, in the
// capture or staged, so the free list never holds more than the pool size it
// was reserved for.
void FrameRing::release_depth(int slot) noexcept {
  if (slot >= 0) free_depth_.push_back(slot);
}
void FrameRing::release_color(int slot) noexcept {
  if (slot >= 0) free_color_.push_back(slot);
}

void FrameRing::push_pair(int depth_slot, int color_slot) noexcept {
  const int n = params_.ring_frames;
  if (count_ == n) {
    release_depth(ring_depth_[static_cast<std::size_t>(head_)]);
    release_color(ring_color_[static_cast<std::size_t>(head_)]);
    head_ = (head_ + 1) % n;
    --count_;
  }
  const auto at = static_cast<std::size_t>((head_ + count_) % n);
  ring_depth_[at] = depth_slot;
  ring_color_[at] = color_slot;
  ++count_;
  ++pairs_total_;
}

const core::DepthFrame& FrameRing::ring_depth(int i) const noexcept {
  return depth(ring_depth_[static_cast<std::size_t>((head_ + i) % params_.ring_frames)]);
}
const core::ColorFrame& FrameRing::ring_color(int i) const noexcept {
  return color(ring_color_[static_cast<std::size_t>((head_ + i) % params_.ring_frames)]);
}

void FrameRing::clear() noexcept {
  while (count_ > 0) {
    release_depth(ring_depth_[static_cast<std::size_t>(head_)]);
    release_color(ring_color_[static_cast<std::size_t>(head_)]);
    head_ = (head_ + 1) % params_.ring_frames;
    --count_;
  }
  head_ = 0;
}

const Capture* FrameRing::freeze(int frames, int post_frames) noexcept {
  if (capture_out_ || post_frames < 0 || count_ < post_frames + 1) return nullptr;
  const int k = std::min({std::max(frames, 1), params_.capture_frames, count_});
  if (post_frames >= k) return nullptr;
  capture_.depth_slots_.clear();
  capture_.color_slots_.clear();
  // Take the newest k pairs from the tail; the oldest pairs stay in the ring.
  const int n = params_.ring_frames;
  const int first = count_ - k;
  for (int i = first; i < count_; ++i) {
    const auto at = static_cast<std::size_t>((head_ + i) % n);
    capture_.depth_slots_.push_back(ring_depth_[at]);
    capture_.color_slots_.push_back(ring_color_[at]);
  }
  count_ = first;
  capture_.size_ = k;
  capture_.capture_index_ = k - 1 - post_frames;
  capture_out_ = true;
  return &capture_;
}

void FrameRing::release_capture() noexcept {
  if (!capture_out_) return;
  for (int slot : capture_.depth_slots_) release_depth(slot);
  for (int slot : capture_.color_slots_) release_color(slot);
  capture_.depth_slots_.clear();
  capture_.color_slots_.clear();
  capture_.size_ = 0;
  capture_out_ = false;
}

}  // namespace boothscan::daemon
