#include "hal/capture_health.h"

#include <gtest/gtest.h>

namespace boothscan::hal {
namespace {

TEST(CaptureHealth, CountsDroppedFramesFromSequenceGaps) {
  CaptureHealth h(1000);
  h.started(0);
  for (std::uint32_t seq : {0u, 1u, 2u, 5u, 6u, 10u}) h.frame_arrived(seq, 100);
  EXPECT_EQ(h.stats().dropped, 5u) << "gaps 2->5 (2 lost) and 6->10 (3 lost)";
}

TEST(CaptureHealth, ASequenceRestartCountsNothing) {
  CaptureHealth h(1000);
  h.started(0);
  h.frame_arrived(100, 1);
  h.frame_arrived(3, 2);  // the driver restarted its count
  h.frame_arrived(4, 3);
  EXPECT_EQ(h.stats().dropped, 0u);
  h.started(10);  // STREAMON again: the first sequence is not compared with the old one
  h.frame_arrived(50, 11);
  EXPECT_EQ(h.stats().dropped, 0u);
}

TEST(CaptureHealth, ReportsAStallOnceUntilTheNextFrame) {
  CaptureHealth h(2000);
  EXPECT_EQ(h.check_stall(10'000'000), FrameStatus::Ok) << "not streaming: no stall";
  h.started(1'000'000);
  EXPECT_EQ(h.check_stall(2'999'999), FrameStatus::Ok);
  EXPECT_EQ(h.check_stall(3'000'000), FrameStatus::Timeout);
  EXPECT_EQ(h.check_stall(3'500'000), FrameStatus::Ok) << "the same stall is reported once";
  h.frame_arrived(0, 4'000'000);
  EXPECT_EQ(h.check_stall(5'000'000), FrameStatus::Ok);
  EXPECT_EQ(h.check_stall(6'000'000), FrameStatus::Timeout) << "a new stall after a frame is reported again";
  EXPECT_EQ(h.stats().stalls, 2u);
  h.stopped();
  EXPECT_EQ(h.check_stall(60'000'000), FrameStatus::Ok);
}

}  // namespace
}  // namespace boothscan::hal
