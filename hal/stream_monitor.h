// hal/stream_monitor.h — what the loop learns about one stream's health from
// the results of read() and check_stall(), as fault episodes with a start
// and an end, so a capture can be checked against the time its frames cover.
// Works for any backend (live or replayed, faults injected or real). Pure:
// times are given (CLOCK_MONOTONIC microseconds, the clock of frame t_us).
//
// Events: a late frame (arrived more than late_us after its t_us), an
// out-of-order frame (t_us not after the last accepted frame's; frame() says
// Reject and the caller must drop it: the pairer needs each stream in time
// order), a bad frame (BadFrame), a stall (Timeout) and a loss (NoDevice).
// The first event opens an episode; recover_frames accepted, timely frames in
// a row close it. take_new()/take_ended() report each new kind of fault and
// each end once (for the log). Frames stamped before started() (queued while
// nobody read the stream: start-up, a reopen) are never late.
//
// Memory: describe() builds a string; everything else is fixed.
#pragma once

#include <cstdint>
#include <string>
#include <utility>

namespace boothscan::hal {

// Bits of StreamMonitor::faults().
enum StreamFault : std::uint32_t {
  kFaultLate = 1,
  kFaultOutOfOrder = 2,
  kFaultBadFrame = 4,
  kFaultStall = 8,
  kFaultLost = 16,
};

struct StreamMonitorParams {
  std::int64_t late_us = 500'000;  // a frame arriving later than this after its t_us is late
  int recover_frames = 30;         // timely frames in a row that end an episode (>= 1)
};

class StreamMonitor {
 public:
  explicit StreamMonitor(StreamMonitorParams params = {}) noexcept : params_(params) {}

  enum class Verdict { Accept, Reject };
  // A frame read Ok. Reject: its t_us is not after the last accepted one.
  Verdict frame(std::int64_t t_us, std::int64_t now_us) noexcept;
  void bad_frame(std::int64_t now_us) noexcept { event(kFaultBadFrame, now_us); ++bad_; }
  void stall(std::int64_t now_us) noexcept { broke(kFaultStall, now_us); }
  void lost(std::int64_t now_us) noexcept { broke(kFaultLost, now_us); }
  // The stream is read from now on (the loop runs, the camera was reopened).
  void started(std::int64_t now_us) noexcept { started_us_ = now_us; }

  bool faulty() const noexcept { return open_; }
  // Bits of the open episode, or 0.
  std::uint32_t faults() const noexcept { return open_ ? bits_ : 0; }
  // Bits of every episode open at any time in [since_us, now]: the open one
  // and the last closed one if it ended at or after since_us.
  std::uint32_t faults_since(std::int64_t since_us) const noexcept;
  // The kinds of fault the open episode gained since the last call (once each).
  std::uint32_t take_new() noexcept { return std::exchange(new_bits_, 0u); }
  // True when a stall or loss happened at or after since_us.
  bool break_since(std::int64_t since_us) const noexcept { return have_break_ && last_break_us_ >= since_us; }
  // True once after an episode closed.
  bool take_ended() noexcept { return std::exchange(ended_, false); }

  // "3 bad frames (truncated or corrupt), 2 out-of-order timestamps, frames up
  // to 812 ms late, stalled, lost" for the given bits (counts of the episode
  // that has them: the open one, else the last).
  std::string describe(std::uint32_t bits) const;

 private:
  void event(std::uint32_t bit, std::int64_t now_us) noexcept;
  void broke(std::uint32_t bit, std::int64_t now_us) noexcept {
    event(bit, now_us);
    have_break_ = true;
    last_break_us_ = now_us;
  }
  StreamMonitorParams params_;
  bool have_t_ = false;
  std::int64_t last_t_us_ = 0;
  bool open_ = false, ended_ = false;
  std::uint32_t bits_ = 0, last_bits_ = 0, new_bits_ = 0;
  std::int64_t started_us_ = 0;
  bool have_break_ = false;
  std::int64_t last_break_us_ = 0;
  std::int64_t last_ended_us_ = 0;
  int good_run_ = 0;
  int bad_ = 0, out_of_order_ = 0;
  std::int64_t worst_late_us_ = 0;
};

}  // namespace boothscan::hal
