#include "hal/frame_pairing.h"

#include <algorithm>
#include <cstdlib>

namespace boothscan::hal {

FramePairer::FramePairer(PairingParams params) : params_(params) {
  const auto cap = static_cast<std::size_t>(std::max(params_.capacity, 1));
  depth_.items.resize(cap);
  color_.items.resize(cap);
  evicted_depth_.items.resize(cap);
  evicted_color_.items.resize(cap);
}

void FramePairer::add_depth(int slot, std::int64_t t_us) noexcept {
  flushing_ = false;
  seen_depth_ = true;
  last_depth_t_us_ = t_us;
  if (depth_.full()) {
    // The evicted queue has the same capacity and is drained before any other
    // event; if the caller never drains, the oldest eviction report is lost
    // rather than growing memory.
    if (evicted_depth_.full()) evicted_depth_.pop();
    evicted_depth_.push(depth_.pop());
  }
  depth_.push({slot, t_us});
}

void FramePairer::add_color(int slot, std::int64_t t_us) noexcept {
  flushing_ = false;
  seen_color_ = true;
  last_color_t_us_ = t_us;
  if (color_.full()) {
    if (evicted_color_.full()) evicted_color_.pop();
    evicted_color_.push(color_.pop());
  }
  color_.push({slot, t_us});
}

void FramePairer::flush() noexcept { flushing_ = true; }

void FramePairer::clear() noexcept {
  depth_.head = depth_.size = 0;
  color_.head = color_.size = 0;
  evicted_depth_.head = evicted_depth_.size = 0;
  evicted_color_.head = evicted_color_.size = 0;
  flushing_ = false;
  seen_depth_ = seen_color_ = false;
}

PairEvent FramePairer::unmatched_depth() noexcept {
  const Entry e = depth_.pop();
  ++stats_.unmatched_depth;
  return {PairEvent::Kind::UnmatchedDepth, e.slot, -1, e.t_us, 0};
}

PairEvent FramePairer::unmatched_color() noexcept {
  const Entry e = color_.pop();
  ++stats_.unmatched_color;
  return {PairEvent::Kind::UnmatchedColor, -1, e.slot, 0, e.t_us};
}

PairEvent FramePairer::next() noexcept {
  if (evicted_depth_.size > 0) {
    const Entry e = evicted_depth_.pop();
    ++stats_.unmatched_depth;
    return {PairEvent::Kind::UnmatchedDepth, e.slot, -1, e.t_us, 0};
  }
  if (evicted_color_.size > 0) {
    const Entry e = evicted_color_.pop();
    ++stats_.unmatched_color;
    return {PairEvent::Kind::UnmatchedColor, -1, e.slot, 0, e.t_us};
  }
  PairEvent out;
  decide(out);
  return out;
}

// Looks only at the oldest pending frame of each stream, D and C. Each stream
// is in time order, so a frame nearer to D than C can only be a later colour,
// and one nearer to C than D only a later depth. Whichever of D and C is
// earlier is compared with its stream's next frame; the later one needs no
// check, as every later frame of the other stream is further from it.
bool FramePairer::decide(PairEvent& out) noexcept {
  const std::int64_t tol = params_.tolerance_us;
  if (depth_.size == 0 && color_.size == 0) return false;
  if (depth_.size == 0 || color_.size == 0) {
    // A lone frame waits for the other stream, unless that stream has already
    // delivered (and used up) a frame at or after it: every later one is further.
    const bool lone_depth = depth_.size > 0;
    const std::int64_t t = lone_depth ? depth_.at(0).t_us : color_.at(0).t_us;
    const bool other_passed = lone_depth ? (seen_color_ && last_color_t_us_ >= t) : (seen_depth_ && last_depth_t_us_ >= t);
    if (!flushing_ && !other_passed) return false;
    out = lone_depth ? unmatched_depth() : unmatched_color();
    return true;
  }
  const Entry d = depth_.at(0);
  const Entry c = color_.at(0);
  if (c.t_us < d.t_us - tol) {  // every later depth is even further away
    out = unmatched_color();
    return true;
  }
  if (d.t_us < c.t_us - tol) {
    out = unmatched_depth();
    return true;
  }
  const std::int64_t gap = std::llabs(d.t_us - c.t_us);
  if (c.t_us <= d.t_us) {
    // A later colour might be nearer to D.
    if (color_.size > 1) {
      const Entry c2 = color_.at(1);
      if (std::llabs(c2.t_us - d.t_us) < gap) {
        out = unmatched_color();
        return true;
      }
    } else if (!flushing_ && d.t_us - c.t_us > 0) {
      return false;  // wait for the next colour
    }
  } else {
    // A later depth might be nearer to C.
    if (depth_.size > 1) {
      const Entry d2 = depth_.at(1);
      if (std::llabs(d2.t_us - c.t_us) < gap) {
        out = unmatched_depth();
        return true;
      }
    } else if (!flushing_) {
      return false;  // wait for the next depth
    }
  }
  depth_.pop();
  color_.pop();
  ++stats_.pairs;
  out = {PairEvent::Kind::Pair, d.slot, c.slot, d.t_us, c.t_us};
  return true;
}

}  // namespace boothscan::hal
