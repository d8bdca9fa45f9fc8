// hal/gpio_chip.h — finding a GPIO chip and line with libgpiod v1.6.
//
// A chip is named in the config by path ("/dev/gpiochip4"), by name
// ("gpiochip4"), by number ("4") or by label ("pinctrl-rp1"). Labels are
// the stable choice: on a Raspberry Pi 5 the header's chip number depends
// on probe order. A line is named by offset ("17") or by its line name
// ("GPIO17").
#pragma once

#include <memory>
#include <string>

#include "core/error.h"

struct gpiod_chip;
struct gpiod_line;

namespace boothscan::hal {

struct GpioChipCloser {
  void operator()(gpiod_chip* chip) const noexcept;
};
using GpioChipHandle = std::unique_ptr<gpiod_chip, GpioChipCloser>;

// Errors: Io (a path that cannot be opened), Device (no chip matches; the
// message lists the chips found with their labels:
// "no GPIO chip matches 'pinctrl-rp1' (chips: gpiochip0 [gpio-sim.0-node0])").
core::Result<GpioChipHandle> open_gpio_chip(const std::string& chip);

// The line (owned by the chip). Errors: Device naming chip and line.
core::Result<gpiod_line*> find_gpio_line(gpiod_chip* chip, const std::string& chip_name, const std::string& line);

}  // namespace boothscan::hal
