#include "hal/led_pattern.h"

#include <gtest/gtest.h>

namespace boothscan::hal {
namespace {

constexpr std::int64_t ms(std::int64_t v) { return v * 1000; }

// Counts lit->dark and dark->lit changes of `clock` over [t0, t1) sampled every ms.
int changes(const LedPatternClock& clock, std::int64_t t0, std::int64_t t1) {
  int n = 0;
  bool prev = clock.level(t0);
  for (std::int64_t t = t0 + ms(1); t < t1; t += ms(1)) {
    const bool cur = clock.level(t);
    n += cur != prev;
    prev = cur;
  }
  return n;
}

TEST(LedPattern, ReadyIsSteadyOnAndOffIsDark) {
  LedPatternClock clock;
  clock.set(LedPattern::Ready, ms(7));
  EXPECT_TRUE(clock.level(ms(7)));
  EXPECT_TRUE(clock.level(ms(100000)));
  EXPECT_EQ(clock.next_change_us(ms(10)), -1);
  clock.set(LedPattern::Off, ms(20));
  EXPECT_FALSE(clock.level(ms(30)));
  EXPECT_EQ(changes(clock, ms(20), ms(3000)), 0);
}

TEST(LedPattern, BusyBlinksAtOneHertzStartingLit) {
  LedPatternClock clock;
  clock.set(LedPattern::Busy, ms(1000));
  EXPECT_TRUE(clock.level(ms(1000)));
  EXPECT_TRUE(clock.level(ms(1499)));
  EXPECT_FALSE(clock.level(ms(1500)));
  EXPECT_TRUE(clock.level(ms(2000)));
  EXPECT_EQ(changes(clock, ms(1000), ms(4000)), 5) << "3 s of 1 Hz blinking has 5 edges inside (0.5 s each)";
}

TEST(LedPattern, ErrorFlashesTwicePerSecond) {
  LedPatternClock clock;
  clock.set(LedPattern::Error, 0);
  int rising = 0;
  bool prev = clock.level(0);
  for (std::int64_t t = ms(1); t < ms(1000); t += ms(1)) {
    const bool cur = clock.level(t);
    rising += cur && !prev;
    prev = cur;
  }
  EXPECT_EQ(rising + 1, 2) << "two flashes in the first second (the first starts lit)";
  EXPECT_FALSE(clock.level(ms(500)));
}

TEST(LedPattern, NextChangeIsExactlyWhereTheLevelFlips) {
  for (LedPattern p : {LedPattern::Busy, LedPattern::Error}) {
    LedPatternClock clock;
    clock.set(p, ms(3));
    std::int64_t t = ms(3);
    for (int i = 0; i < 12; ++i) {
      const std::int64_t next = clock.next_change_us(t);
      ASSERT_GT(next, t) << led_pattern_name(p);
      EXPECT_EQ(clock.level(next - 1), clock.level(t)) << led_pattern_name(p) << " changed before " << next;
      EXPECT_NE(clock.level(next), clock.level(t)) << led_pattern_name(p) << " did not change at " << next;
      t = next;
    }
  }
}

TEST(LedPattern, SettingTheSamePatternKeepsItsPhase) {
  LedPatternClock clock;
  clock.set(LedPattern::Busy, 0);
  clock.set(LedPattern::Busy, ms(600));  // would restart lit if it reset
  EXPECT_FALSE(clock.level(ms(700)));
  clock.set(LedPattern::Error, ms(700));
  EXPECT_TRUE(clock.level(ms(700))) << "a new pattern starts lit";
}

}  // namespace
}  // namespace boothscan::hal
