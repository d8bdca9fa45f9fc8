#include "hal/debouncer.h"

#include <gtest/gtest.h>

namespace boothscan::hal {
namespace {

constexpr std::int64_t ms(std::int64_t v) { return v * 1000; }

// Feeds a bounce burst: `toggles` alternating edges starting with pressed=first, every step_us.
DebounceResult burst(Debouncer& d, std::int64_t t0, int toggles, std::int64_t step_us, bool first, std::int64_t* end) {
  DebounceResult total;
  bool level = first;
  std::int64_t t = t0;
  for (int i = 0; i < toggles; ++i, t += step_us, level = !level) {
    const DebounceResult r = d.feed(t, level);
    total.presses += r.presses;
    total.releases += r.releases;
  }
  if (end) *end = t;
  return total;
}

TEST(Debouncer, ABurstOfTenTogglesWithinFiveMillisecondsIsOnePress) {
  Debouncer d({.debounce_ms = 30});
  d.reset(false, 0);
  // 10 edges, 0.5 ms apart, starting with a press: ends released (even count) — a bouncy tap.
  const DebounceResult r = burst(d, ms(100), 10, 500, true, nullptr);
  EXPECT_EQ(r.presses, 1) << "expected one press from a 10-toggle bounce, got " << r.presses;
  EXPECT_EQ(r.releases, 0) << "bounces inside the window must not release";
  EXPECT_TRUE(d.pressed());
  // The release the bounce ended on is taken when its window has passed.
  EXPECT_EQ(d.pending_until_us(), ms(130));
  const DebounceResult later = d.settle(ms(131));
  EXPECT_EQ(later.releases, 1);
  EXPECT_EQ(later.presses, 0);
  EXPECT_FALSE(d.pressed());
}

TEST(Debouncer, TwoPressesAHundredMillisecondsApartAreTwo) {
  Debouncer d({.debounce_ms = 30});
  d.reset(false, 0);
  int presses = 0;
  for (std::int64_t start : {ms(1000), ms(1100)}) {
    std::int64_t t = 0;
    presses += burst(d, start, 7, 400, true, &t).presses;  // odd count: ends pressed
    presses += d.feed(start + ms(50), false).presses;      // release 50 ms later, with its own bounce
    presses += burst(d, start + ms(51), 4, 300, true, nullptr).presses;
  }
  EXPECT_EQ(presses, 2) << "expected 2 presses 100 ms apart";
}

TEST(Debouncer, ATapShorterThanTheWindowStillLetsTheNextPressThrough) {
  Debouncer d({.debounce_ms = 30});
  d.reset(false, 0);
  EXPECT_EQ(d.feed(ms(10), true).presses, 1);
  EXPECT_EQ(d.feed(ms(15), false).releases, 0);  // inside the window: remembered, not taken
  // No settle() call: the next press, much later, first takes the pending release.
  const DebounceResult r = d.feed(ms(500), true);
  EXPECT_EQ(r.releases, 1);
  EXPECT_EQ(r.presses, 1) << "the second physical press was lost";
  EXPECT_EQ(r.press_t_us, ms(500));
}

TEST(Debouncer, HeldButtonIsOnePressUntilReleased) {
  Debouncer d({.debounce_ms = 30});
  d.reset(false, 0);
  int presses = 0, releases = 0;
  for (std::int64_t t = ms(0); t < ms(2000); t += ms(100)) {  // level samples while held
    const DebounceResult r = d.feed(t + 1, true);
    presses += r.presses;
    releases += r.releases;
  }
  EXPECT_EQ(presses, 1);
  EXPECT_EQ(releases, 0);
  EXPECT_EQ(d.feed(ms(2100), false).releases, 1);
}

TEST(Debouncer, StartsFromTheResetLevelWithoutReporting) {
  Debouncer d;
  d.reset(true, ms(5));  // button held while the daemon starts
  EXPECT_EQ(d.feed(ms(6), true).presses, 0) << "a held button at start is not a press";
  EXPECT_EQ(d.feed(ms(100), false).releases, 1);
  EXPECT_EQ(d.feed(ms(200), true).presses, 1);
}

TEST(Debouncer, TimeGoingBackwardsDoesNotBreakTheWindow) {
  Debouncer d({.debounce_ms = 30});
  d.reset(false, ms(100));
  EXPECT_EQ(d.feed(ms(100), true).presses, 1);
  EXPECT_EQ(d.feed(ms(50), false).releases, 0) << "an earlier timestamp counts as 'now', inside the window";
  EXPECT_EQ(d.pending_until_us(), ms(130)) << "the window runs from the press at 100 ms, not from 50 ms";
}

}  // namespace
}  // namespace boothscan::hal
