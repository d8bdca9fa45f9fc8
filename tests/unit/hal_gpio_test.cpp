// GPIO error paths that need no chip. Edges and levels are tested in the VM with gpio-sim.
#include "hal/gpio_button.h"
#include "hal/gpio_led.h"

#include <gtest/gtest.h>

namespace boothscan::hal {
namespace {

TEST(GpioButton, AnUnknownChipLabelIsADeviceErrorNamingIt) {
  GpioButton button({.chip = "boothscan-no-such-chip", .line = "17"});
  const auto r = button.open();
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, core::Errc::Device);
  EXPECT_NE(r.error().message.find("no GPIO chip matches 'boothscan-no-such-chip' (chips: "), std::string::npos)
      << r.error().message;
  EXPECT_EQ(button.fd(), -1);
  EXPECT_EQ(button.read().status, FrameStatus::Unsupported);
}

TEST(GpioButton, AMissingChipPathIsAnIoErrorNamingThePath) {
  GpioButton button({.chip = "/dev/boothscan-no-such-gpiochip", .line = "0"});
  const auto r = button.open();
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, core::Errc::Io);
  EXPECT_NE(r.error().message.find("/dev/boothscan-no-such-gpiochip: cannot open GPIO chip"), std::string::npos)
      << r.error().message;
}

TEST(GpioButton, AnUnconfiguredLineIsRefused) {
  GpioButton button({.chip = "gpiochip0"});
  const auto r = button.open();
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, core::Errc::InvalidInput);
  EXPECT_FALSE(button.start().has_value()) << "start() before a successful open() must fail";
}

TEST(GpioLed, AnUnknownChipIsRefusedAndTheFramePathStaysSafe) {
  GpioLed led({.chip = "boothscan-no-such-chip", .line = "4"});
  EXPECT_FALSE(led.open().has_value());
  led.set(LedPattern::Busy, 0);
  EXPECT_EQ(led.update(1000), FrameStatus::Unsupported);
  EXPECT_EQ(led.next_change_us(0), 500'000) << "the pattern clock runs even without a line";
  EXPECT_EQ(led.fd(), -1);
  led.stop();
  led.close();
}

}  // namespace
}  // namespace boothscan::hal
