// hal/frame_pairing.h — depth and colour frames paired by nearest timestamp.
//
// The caller keeps frames in its own slots (e.g. the daemon's ring) and tells
// the pairer each frame's slot index and t_us as it arrives; each stream must
// arrive in non-decreasing t_us. The pairer answers with events, in time order:
//   Pair            depth slot d and colour slot c: |t_d - t_c| <= tolerance_us,
//                   c is the nearest colour to d and d the nearest depth to c
//                   among all frames that can still arrive;
//   UnmatchedDepth  depth slot d will never be paired (no colour within
//                   tolerance, or a nearer depth took it): recycle the slot;
//   UnmatchedColor  likewise for a colour slot.
// Every slot handed in comes back exactly once, in a Pair or Unmatched event.
// A pair is decided once the next frame of the other stream (or of the same
// stream) shows nothing nearer can come, so a pair is late by at most one frame
// period; flush() decides everything pending as if both streams had ended.
//
// Fixed capacity: at most `capacity` pending frames per stream. Adding to a
// full stream first evicts its oldest pending frame as Unmatched (queued as an
// event). Memory is allocated once, in the constructor. Not thread-safe.
#pragma once

#include <cstdint>
#include <vector>

namespace boothscan::hal {

struct PairingParams {
  std::int64_t tolerance_us = 20'000;  // config: cameras.pair_tolerance_ms * 1000
  int capacity = 8;                    // pending frames per stream (>= 1)
};

struct PairEvent {
  enum class Kind { None, Pair, UnmatchedDepth, UnmatchedColor };
  Kind kind = Kind::None;
  int depth_slot = -1;
  int color_slot = -1;
  std::int64_t depth_t_us = 0;
  std::int64_t color_t_us = 0;
};

struct PairingStats {
  std::uint64_t pairs = 0;
  std::uint64_t unmatched_depth = 0;
  std::uint64_t unmatched_color = 0;
};

class FramePairer {
 public:
  explicit FramePairer(PairingParams params = {});

  void add_depth(int slot, std::int64_t t_us) noexcept;
  void add_color(int slot, std::int64_t t_us) noexcept;
  // The next decided event, or Kind::None when nothing is decided yet.
  PairEvent next() noexcept;
  // Treats both streams as ended: after it, next() drains every pending frame.
  void flush() noexcept;
  // Forgets everything pending without events (after a camera restart the caller recycles all slots).
  void clear() noexcept;

  const PairingStats& stats() const noexcept { return stats_; }
  int pending_depth() const noexcept { return depth_.size; }
  int pending_color() const noexcept { return color_.size; }

 private:
  struct Entry {
    int slot;
    std::int64_t t_us;
  };
  struct Fifo {  // fixed ring
    std::vector<Entry> items;
    int head = 0, size = 0;
    const Entry& at(int i) const noexcept { return items[(head + i) % items.size()]; }
    void push(Entry e) noexcept { items[(head + size++) % items.size()] = e; }
    Entry pop() noexcept {
      Entry e = items[head];
      head = (head + 1) % static_cast<int>(items.size());
      --size;
      return e;
    }
    bool full() const noexcept { return size == static_cast<int>(items.size()); }
  };

  bool decide(PairEvent& out) noexcept;
  PairEvent unmatched_depth() noexcept;
  PairEvent unmatched_color() noexcept;

  PairingParams params_;
  Fifo depth_, color_;
  Fifo evicted_depth_, evicted_color_;  // frames evicted by a full stream, reported first
  bool flushing_ = false;
  bool seen_depth_ = false, seen_color_ = false;
  std::int64_t last_depth_t_us_ = 0, last_color_t_us_ = 0;
  PairingStats stats_;
};

}  // namespace boothscan::hal
