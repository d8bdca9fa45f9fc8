#include "daemon/frame_ring.h"

#include <gtest/gtest.h>

#include <set>

#include "tests/support/alloc_counter.h"

namespace boothscan::daemon {
namespace {

FrameRingParams small(int ring = 5, int capture = 3, int staging = 2) {
  FrameRingParams p;
  p.ring_frames = ring;
  p.capture_frames = capture;
  p.staging_frames = staging;
  p.depth_width = 8;
  p.depth_height = 6;
  p.color_width = 8;
  p.color_height = 6;
  return p;
}

// Pushes one pair whose depth pixel (0,0) and timestamp carry `tag`.
void push(FrameRing& ring, int tag) {
  const int d = ring.acquire_depth();
  const int c = ring.acquire_color();
  ASSERT_GE(d, 0) << "no free depth slot for pair " << tag;
  ASSERT_GE(c, 0) << "no free colour slot for pair " << tag;
  ring.depth(d).depth_mm.at(0, 0) = static_cast<std::uint16_t>(tag);
  ring.depth(d).t_us = tag;
  ring.color(c).t_us = tag;
  ring.push_pair(d, c);
}

TEST(FrameRing, KeepsOnlyTheNewestPairsOldestFirst) {
  FrameRing ring(small());
  for (int i = 0; i < 12; ++i) push(ring, i);
  ASSERT_EQ(ring.pairs(), 5);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(ring.ring_depth(i).t_us, 7 + i) << "pair " << i;
  EXPECT_EQ(ring.pairs_total(), 12u);
}

TEST(FrameRing, FreezeMovesTheNewestPairsAndMarksTheCaptureFrame) {
  FrameRing ring(small());
  for (int i = 0; i < 5; ++i) push(ring, i);
  const Capture* c = ring.freeze(3, 1);
  ASSERT_NE(c, nullptr);
  ASSERT_EQ(c->size(), 3);
  EXPECT_EQ(c->capture_index(), 1) << "the pair one before the newest is the capture frame with post_frames = 1";
  for (int i = 0; i < 3; ++i) EXPECT_EQ(c->depth(i).depth_mm.at(0, 0), 2 + i) << "capture pair " << i;
  EXPECT_EQ(ring.pairs(), 2) << "frozen pairs leave the ring";
  EXPECT_EQ(ring.freeze(3, 0), nullptr) << "a second capture while one is out must be refused";
}

TEST(FrameRing, FrozenFramesSurviveTheRingRefillingUntilReleased) {
  FrameRing ring(small());
  for (int i = 0; i < 5; ++i) push(ring, i);
  const Capture* c = ring.freeze(3, 0);
  ASSERT_NE(c, nullptr);
  // Refill the ring twice over: no frame of the capture may be reused.
  for (int i = 100; i < 110; ++i) push(ring, i);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(c->depth(i).depth_mm.at(0, 0), 2 + i) << "capture pair " << i << " was overwritten";
  ring.release_capture();
  EXPECT_FALSE(ring.capture_out());
  for (int i = 200; i < 220; ++i) push(ring, i);
  EXPECT_EQ(ring.pairs(), 5);
}

TEST(FrameRing, EverySlotComesBackAfterClearAndRelease) {
  const auto p = small();
  FrameRing ring(p);
  for (int i = 0; i < 7; ++i) push(ring, i);
  ASSERT_NE(ring.freeze(3, 0), nullptr);
  ring.release_capture();
  ring.clear();
  std::set<int> slots;
  for (int d = ring.acquire_depth(); d >= 0; d = ring.acquire_depth()) EXPECT_TRUE(slots.insert(d).second) << "slot " << d << " handed out twice";
  EXPECT_EQ(static_cast<int>(slots.size()), p.ring_frames + p.capture_frames + p.staging_frames);
}

TEST(FrameRing, RefusesAFreezeWithFewerPairsThanPostFrames) {
  FrameRing ring(small());
  push(ring, 1);
  EXPECT_EQ(ring.freeze(3, 1), nullptr) << "one pair cannot hold a capture frame plus a post frame";
  const Capture* c = ring.freeze(3, 0);
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->size(), 1);
}

TEST(FrameRing, PushFreezeAndReleaseAllocateNothing) {
  if (!test::kAllocationCounting) GTEST_SKIP() << "allocation counting is off under a sanitizer";
  FrameRing ring(small(6, 4, 3));
  for (int i = 0; i < 6; ++i) push(ring, i);  // warm
  test::AllocationScope scope;
  for (int round = 0; round < 20; ++round) {
    for (int i = 0; i < 6; ++i) push(ring, i);
    const Capture* c = ring.freeze(4, 1);
    ASSERT_NE(c, nullptr);
    for (int i = 0; i < 3; ++i) push(ring, i);
    ring.release_capture();
  }
  EXPECT_EQ(scope.counts().total(), 0) << "the ring allocated while running";
}

}  // namespace
}  // namespace boothscan::daemon
