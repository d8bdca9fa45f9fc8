// tests/vm_guest/gpio_sim_test.cpp — hal's GPIO button and LED against the
// kernel's gpio-sim (built out of tree by tests/vm/build_modules.sh).
//
// Each test makes a simulated chip through configfs: one bank of 8 lines
// labelled "boothscan-sim", line 0 named "button", line 1 named "led", so
// hal finds chip and lines by label and name as a deployment would. The
// "button" is pressed by pulling its line down through the chip's sysfs
// (sim_gpio0/pull), the LED's level is read back from sim_gpio1/value.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <iostream>
#include <string>
#include <utility>

#include "hal/clock.h"
#include "hal/gpio_button.h"
#include "hal/gpio_led.h"
#include "tests/vm_guest/guest_devices.h"

namespace {

using namespace boothscan;
using vm_guest::read_text;
using vm_guest::sleep_ms;
using vm_guest::write_text;

constexpr const char* kConfig = "/sys/kernel/config/gpio-sim/boothscan";
constexpr const char* kLabel = "boothscan-sim";

class GpioSim : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string c = kConfig;
    ASSERT_EQ(::access("/sys/kernel/config/gpio-sim", F_OK), 0)
        << "no /sys/kernel/config/gpio-sim: gpio-sim not loaded or configfs not mounted (run through tests/vm/run.sh)";
    for (const std::string& dir : {c, c + "/bank0", c + "/bank0/line0", c + "/bank0/line1"})
      ASSERT_EQ(::mkdir(dir.c_str(), 0755), 0) << dir << ": " << std::strerror(errno);
    made_ = true;
    for (const auto& [file, value] : {std::pair<std::string, std::string>{c + "/bank0/num_lines", "8"},
                                      {c + "/bank0/label", kLabel},
                                      {c + "/bank0/line0/name", "button"},
                                      {c + "/bank0/line1/name", "led"},
                                      {c + "/live", "1"}}) {
      const std::string err = write_text(file, value);
      ASSERT_EQ(err, "") << err;
    }
    const auto dev = read_text(c + "/dev_name");
    const auto chip = read_text(c + "/bank0/chip_name");
    ASSERT_TRUE(dev && chip) << "gpio-sim did not name its device and chip";
    sim_ = "/sys/devices/platform/" + *dev + "/" + *chip;
    ASSERT_EQ(::access((sim_ + "/sim_gpio0/pull").c_str(), W_OK), 0) << sim_ << "/sim_gpio0/pull: " << std::strerror(errno);
  }
  void TearDown() override {
    if (!made_) return;
    const std::string c = kConfig;
    write_text(c + "/live", "0");
    for (const std::string& dir : {c + "/bank0/line1", c + "/bank0/line0", c + "/bank0", c})
      ::rmdir(dir.c_str());
  }

  std::string pull(int line) const { return sim_ + "/sim_gpio" + std::to_string(line) + "/pull"; }
  std::string value(int line) const { return sim_ + "/sim_gpio" + std::to_string(line) + "/value"; }

  // Reads the button for `ms` milliseconds (poll + read as the daemon does); the presses seen.
  static int presses_within(hal::GpioButton& button, int ms) {
    int presses = 0;
    const std::int64_t end = hal::monotonic_now_us() + std::int64_t{ms} * 1000;
    while (hal::monotonic_now_us() < end) {
      if (!vm_guest::wait_readable(button.fd(), 20)) continue;
      const hal::ButtonRead r = button.read();
      EXPECT_TRUE(r.status == hal::FrameStatus::Ok || r.status == hal::FrameStatus::Again)
          << hal::frame_status_name(r.status) << ": " << button.last_error();
      presses += r.presses;
    }
    return presses;
  }

  hal::GpioButtonParams button_params() const {
    hal::GpioButtonParams p;
    p.chip = kLabel;
    p.line = "button";
    p.debounce.debounce_ms = 30;
    return p;
  }

  std::string sim_;
  bool made_ = false;
};

TEST_F(GpioSim, PullingTheButtonLineDownGivesOnePressAndReleasingNone) {
  hal::GpioButton button(button_params());
  auto opened = button.open();
  ASSERT_TRUE(opened) << opened.error().message;
  ASSERT_TRUE(button.start());
  // hal asked for the pull-up: the idle line reads high.
  EXPECT_EQ(read_text(value(0)), "1") << "the button line should idle high with hal's pull-up";
  EXPECT_EQ(presses_within(button, 100), 0) << "no press before the line moves";

  ASSERT_EQ(write_text(pull(0), "pull-down"), "");
  EXPECT_EQ(presses_within(button, 300), 1) << "one pull-down must be one press";
  ASSERT_EQ(write_text(pull(0), "pull-up"), "");
  EXPECT_EQ(presses_within(button, 300), 0) << "a release is not a press";
  // And the next press counts again.
  ASSERT_EQ(write_text(pull(0), "pull-down"), "");
  EXPECT_EQ(presses_within(button, 300), 1) << "a second press after the window must count";
  ASSERT_EQ(write_text(pull(0), "pull-up"), "");
  button.close();
}

// Writes `count` alternating levels to a line's pull, starting with
// `first_down` ? pull-down : pull-up, as fast as sysfs takes them; the
// microseconds it took.
std::int64_t toggle(const std::string& pull_file, int count, bool first_down) {
  const int fd = ::open(pull_file.c_str(), O_WRONLY | O_CLOEXEC);
  EXPECT_GE(fd, 0) << pull_file << ": " << std::strerror(errno);
  if (fd < 0) return -1;
  const std::int64_t t0 = hal::monotonic_now_us();
  for (int i = 0; i < count; ++i) {
    const bool down = (i % 2 == 0) == first_down;
    const std::string level = down ? "pull-down" : "pull-up";
    EXPECT_EQ(::pwrite(fd, level.data(), level.size(), 0), static_cast<ssize_t>(level.size())) << std::strerror(errno);
  }
  const std::int64_t took = hal::monotonic_now_us() - t0;
  ::close(fd);
  return took;
}

// Contact bounce: the press edge and ten bounces (eleven level changes,
// ending pressed), later the release with ten bounces (ending released).
// Real bounce lasts a few milliseconds; under software emulation one sysfs
// write that moves a gpio-sim line costs from 0.2 ms to 2 ms (the simulated
// interrupt runs through irq_work and the line-event thread; slower on a busy
// host), so each burst is checked against the debounce window it must fit in
// (half of 50 ms) and its measured length is printed.
TEST_F(GpioSim, APressAndAReleaseBouncingTenTimesEachGiveOnePress) {
  hal::GpioButtonParams params = button_params();
  params.debounce.debounce_ms = 50;
  hal::GpioButton button(params);
  auto opened = button.open();
  ASSERT_TRUE(opened) << opened.error().message;
  ASSERT_TRUE(button.start());
  EXPECT_EQ(presses_within(button, 100), 0);

  const std::int64_t press_us = toggle(pull(0), 11, true);
  std::cout << "[   INFO   ] press with 10 bounces took " << press_us << " us\n";
  ASSERT_LT(press_us, params.debounce.debounce_ms * 1000 / 2) << "the burst must fit well inside the debounce window";
  EXPECT_EQ(presses_within(button, 300), 1) << "a press bouncing ten times must be one press";
  EXPECT_EQ(read_text(value(0)), "0") << "the press burst ends pressed";

  const std::int64_t release_us = toggle(pull(0), 11, false);
  std::cout << "[   INFO   ] release with 10 bounces took " << release_us << " us\n";
  ASSERT_LT(release_us, params.debounce.debounce_ms * 1000 / 2);
  EXPECT_EQ(presses_within(button, 300), 0) << "a bouncing release must give no press";
  EXPECT_EQ(read_text(value(0)), "1") << "the release burst ends released";
  button.close();
}

// A glitch: ten level changes ending where they started (released). The
// kernel's v1 line events carry the level sampled when its event thread
// runs, not the edge's direction, so whether the glitch reads as a press at
// all depends on that thread's timing; what hal must never do is count more
// than one.
TEST_F(GpioSim, AGlitchOfTenTogglesGivesAtMostOnePress) {
  hal::GpioButtonParams params = button_params();
  params.debounce.debounce_ms = 50;
  hal::GpioButton button(params);
  auto opened = button.open();
  ASSERT_TRUE(opened) << opened.error().message;
  ASSERT_TRUE(button.start());
  const std::int64_t took = toggle(pull(0), 10, true);
  ASSERT_LT(took, params.debounce.debounce_ms * 1000 / 2);
  const int presses = presses_within(button, 300);
  std::cout << "[   INFO   ] glitch of 10 toggles in " << took << " us gave " << presses << " press(es)\n";
  EXPECT_LE(presses, 1) << "ten toggles within the debounce window must not be several presses";
  EXPECT_EQ(read_text(value(0)), "1") << "the glitch ends released";
  button.close();
}

TEST_F(GpioSim, TheLedLineFollowsThePatternLevel) {
  hal::GpioLed led({.chip = kLabel, .line = "led"});
  auto opened = led.open();
  ASSERT_TRUE(opened) << opened.error().message;
  EXPECT_EQ(read_text(value(1)), "0") << "the LED line starts dark";
  ASSERT_TRUE(led.start());

  const std::int64_t t = hal::monotonic_now_us();
  led.set(hal::LedPattern::Ready, t);
  ASSERT_EQ(led.update(t), hal::FrameStatus::Ok);
  EXPECT_EQ(read_text(value(1)), "1") << "Ready is steady on";

  led.set(hal::LedPattern::Off, t);
  ASSERT_EQ(led.update(t), hal::FrameStatus::Ok);
  EXPECT_EQ(read_text(value(1)), "0") << "Off is dark";

  // Busy: 500 ms on, 500 ms off from the set() time (times are given, not waited for).
  led.set(hal::LedPattern::Busy, t);
  ASSERT_EQ(led.update(t + 100'000), hal::FrameStatus::Ok);
  EXPECT_EQ(read_text(value(1)), "1") << "Busy at 100 ms is on";
  ASSERT_EQ(led.update(t + 600'000), hal::FrameStatus::Ok);
  EXPECT_EQ(read_text(value(1)), "0") << "Busy at 600 ms is off";
  ASSERT_EQ(led.update(t + 1'100'000), hal::FrameStatus::Ok);
  EXPECT_EQ(read_text(value(1)), "1") << "Busy at 1100 ms is on again";

  led.stop();
  EXPECT_EQ(read_text(value(1)), "0") << "stop() turns the LED dark";
  led.close();
}

TEST_F(GpioSim, AnActiveLowLedDrivesTheLineLowWhenLit) {
  hal::GpioLed led({.chip = kLabel, .line = "led", .active_low = true});
  auto opened = led.open();
  ASSERT_TRUE(opened) << opened.error().message;
  EXPECT_EQ(read_text(value(1)), "1") << "dark on an active-low line is high";
  ASSERT_TRUE(led.start());
  const std::int64_t t = hal::monotonic_now_us();
  led.set(hal::LedPattern::Ready, t);
  ASSERT_EQ(led.update(t), hal::FrameStatus::Ok);
  EXPECT_EQ(read_text(value(1)), "0") << "lit on an active-low line is low";
  led.close();
}

}  // namespace
