#include "hal/stream_monitor.h"

#include <algorithm>

namespace boothscan::hal {

void StreamMonitor::event(std::uint32_t bit, std::int64_t now_us) noexcept {
  (void)now_us;
  if (!open_) {
    open_ = true;
    ended_ = false;
    new_bits_ = 0;
    bits_ = 0;
    bad_ = out_of_order_ = 0;
    worst_late_us_ = 0;
  }
  if ((bits_ & bit) == 0) new_bits_ |= bit;
  bits_ |= bit;
  good_run_ = 0;
}

StreamMonitor::Verdict StreamMonitor::frame(std::int64_t t_us, std::int64_t now_us) noexcept {
  if (have_t_ && t_us <= last_t_us_) {
    event(kFaultOutOfOrder, now_us);
    ++out_of_order_;
    return Verdict::Reject;
  }
  have_t_ = true;
  last_t_us_ = t_us;
  const std::int64_t late = now_us - t_us;
  if (late > params_.late_us && t_us >= started_us_) {
    event(kFaultLate, now_us);
    worst_late_us_ = std::max(worst_late_us_, late);
    return Verdict::Accept;
  }
  if (open_ && ++good_run_ >= std::max(1, params_.recover_frames)) {
    open_ = false;
    ended_ = true;
    new_bits_ = 0;
    last_bits_ = bits_;
    last_ended_us_ = now_us;
  }
  return Verdict::Accept;
}

std::uint32_t StreamMonitor::faults_since(std::int64_t since_us) const noexcept {
  std::uint32_t bits = open_ ? bits_ : 0;
  if (last_bits_ != 0 && last_ended_us_ >= since_us) bits |= last_bits_;
  return bits;
}

std::string StreamMonitor::describe(std::uint32_t bits) const {
  std::string out;
  auto add = [&](const std::string& part) { out += (out.empty() ? "" : ", ") + part; };
  if (bits & kFaultBadFrame) add(std::to_string(bad_) + " bad frame(s) (truncated or corrupt)");
  if (bits & kFaultOutOfOrder) add(std::to_string(out_of_order_) + " out-of-order timestamp(s), frames dropped");
  if (bits & kFaultLate) add("frames up to " + std::to_string(worst_late_us_ / 1000) + " ms late");
  if (bits & kFaultStall) add("stalled (no frames)");
  if (bits & kFaultLost) add("lost");
  return out;
}

}  // namespace boothscan::hal
