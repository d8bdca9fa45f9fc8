#include "hal/frame_pairing.h"

#include <gtest/gtest.h>

#include <set>
#include <vector>

namespace boothscan::hal {
namespace {

std::vector<PairEvent> drain(FramePairer& p) {
  std::vector<PairEvent> out;
  for (PairEvent e = p.next(); e.kind != PairEvent::Kind::None; e = p.next()) out.push_back(e);
  return out;
}

std::vector<std::pair<int, int>> pairs_of(const std::vector<PairEvent>& events) {
  std::vector<std::pair<int, int>> out;
  for (const auto& e : events)
    if (e.kind == PairEvent::Kind::Pair) out.emplace_back(e.depth_slot, e.color_slot);
  return out;
}

TEST(FramePairing, PairsEachDepthWithItsNearestColour) {
  FramePairer p({.tolerance_us = 10'000});
  // Depth at 0, 33, 66 ms; colour at 5, 30, 70 ms: nearest pairs (0,5) (33,30) (66,70).
  std::vector<PairEvent> ev;
  auto add = [&](bool depth, int slot, std::int64_t t) {
    depth ? p.add_depth(slot, t) : p.add_color(slot, t);
    for (auto& e : drain(p)) ev.push_back(e);
  };
  add(true, 0, 0);
  add(false, 10, 5'000);
  add(false, 11, 30'000);
  add(true, 1, 33'000);
  add(true, 2, 66'000);
  add(false, 12, 70'000);
  p.flush();
  for (auto& e : drain(p)) ev.push_back(e);
  const auto pairs = pairs_of(ev);
  ASSERT_EQ(pairs.size(), 3u);
  EXPECT_EQ(pairs[0], std::make_pair(0, 10));
  EXPECT_EQ(pairs[1], std::make_pair(1, 11));
  EXPECT_EQ(pairs[2], std::make_pair(2, 12));
  EXPECT_EQ(p.stats().unmatched_depth + p.stats().unmatched_color, 0u);
}

TEST(FramePairing, AColourBetweenTwoDepthsGoesToTheNearerOne) {
  FramePairer p({.tolerance_us = 20'000});
  p.add_depth(0, 0);
  p.add_color(5, 12'000);  // within tolerance of depth 0 (12 ms) but nearer to depth 1 (3 ms)
  EXPECT_TRUE(drain(p).empty()) << "must wait: a nearer depth may follow";
  p.add_depth(1, 15'000);
  auto ev = drain(p);
  ASSERT_EQ(ev.size(), 1u) << "depth 0 loses its colour; depth 1 still waits for a possibly nearer colour";
  EXPECT_EQ(ev[0].kind, PairEvent::Kind::UnmatchedDepth);
  EXPECT_EQ(ev[0].depth_slot, 0);
  p.add_color(6, 45'000);  // further from depth 1 than colour 5
  ev = drain(p);
  ASSERT_GE(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, PairEvent::Kind::Pair);
  EXPECT_EQ(ev[0].depth_slot, 1);
  EXPECT_EQ(ev[0].color_slot, 5);
}

TEST(FramePairing, FramesBeyondToleranceAreCountedUnmatched) {
  FramePairer p({.tolerance_us = 5'000});
  p.add_depth(0, 0);
  p.add_color(1, 50'000);
  p.add_depth(2, 100'000);
  p.add_color(3, 101'000);
  p.flush();
  const auto ev = drain(p);
  const auto pairs = pairs_of(ev);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0], std::make_pair(2, 3));
  EXPECT_EQ(p.stats().unmatched_depth, 1u);
  EXPECT_EQ(p.stats().unmatched_color, 1u);
  EXPECT_EQ(p.stats().pairs, 1u);
}

TEST(FramePairing, EverySlotComesBackExactlyOnceUnderJitterAndDrops) {
  FramePairer p({.tolerance_us = 8'000, .capacity = 4});
  std::multiset<int> returned;
  int slot = 0;
  std::set<int> given;
  // 30 fps depth, 25 fps colour with jitter; every 7th colour missing.
  std::int64_t td = 0, tc = 3'000;
  for (int i = 0; i < 200; ++i) {
    if (td <= tc) {
      given.insert(slot);
      p.add_depth(slot++, td);
      td += 33'333;
    } else {
      if (i % 7 != 0) {
        given.insert(slot);
        p.add_color(slot++, tc + (i % 3) * 1'000);
      }
      tc += 40'000;
    }
    for (const auto& e : drain(p)) {
      if (e.depth_slot >= 0) returned.insert(e.depth_slot);
      if (e.color_slot >= 0) returned.insert(e.color_slot);
      if (e.kind == PairEvent::Kind::Pair) {
        EXPECT_LE(std::llabs(e.depth_t_us - e.color_t_us), 8'000) << "pair beyond tolerance";
      }
    }
  }
  p.flush();
  for (const auto& e : drain(p)) {
    if (e.depth_slot >= 0) returned.insert(e.depth_slot);
    if (e.color_slot >= 0) returned.insert(e.color_slot);
  }
  EXPECT_EQ(returned.size(), given.size());
  for (int s : given) EXPECT_EQ(returned.count(s), 1u) << "slot " << s;
  EXPECT_GT(p.stats().pairs, 0u);
  EXPECT_EQ(p.stats().pairs * 2 + p.stats().unmatched_depth + p.stats().unmatched_color, given.size());
}

TEST(FramePairing, AFullStreamEvictsItsOldestAsUnmatched) {
  FramePairer p({.tolerance_us = 1'000, .capacity = 2});
  p.add_depth(0, 0);
  p.add_depth(1, 10'000);
  p.add_depth(2, 20'000);  // colour camera silent: slot 0 is evicted
  const auto ev = drain(p);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, PairEvent::Kind::UnmatchedDepth);
  EXPECT_EQ(ev[0].depth_slot, 0);
  EXPECT_EQ(p.pending_depth(), 2);
}

TEST(FramePairing, ALoneFrameIsReleasedOnceTheOtherStreamHasPassedIt) {
  FramePairer p({.tolerance_us = 5'000});
  p.add_color(7, 0);
  p.add_depth(0, 1'000);
  auto ev = drain(p);  // colour 0 is before depth: waits for a later colour
  EXPECT_TRUE(pairs_of(ev).empty());
  p.add_color(8, 40'000);  // colour 7 is nearest: pair; colour 8 waits for a depth
  ev = drain(p);
  ASSERT_EQ(pairs_of(ev).size(), 1u);
  EXPECT_EQ(pairs_of(ev)[0], std::make_pair(0, 7));
  p.add_depth(1, 80'000);  // colour 8 is now > tolerance before the newest depth
  ev = drain(p);
  ASSERT_FALSE(ev.empty());
  EXPECT_EQ(ev[0].kind, PairEvent::Kind::UnmatchedColor);
  EXPECT_EQ(ev[0].color_slot, 8);
}

}  // namespace
}  // namespace boothscan::hal
