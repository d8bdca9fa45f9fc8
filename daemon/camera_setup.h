// daemon/camera_setup.h — the configuration mapped onto hal/'s parameter
// structs: the one adapter between config/ and hal/.
//
// hal/ knows nothing of the configuration file and config/ nothing of the
// devices, so the mapping lives above both. It is a leaf of daemon/ (it uses
// config/ and hal/ only, none of the daemon's own modules), which lets the
// CLI (boothscan hal-probe) open exactly the devices boothscand would open
// from the same file without depending on the daemon's loop.
//
// Pure functions of the configuration: nothing is opened or allocated
// beyond the returned structs.
#pragma once

#include <optional>

#include "config/config.h"
#include "hal/camera_factory.h"
#include "hal/frame_pairing.h"
#include "hal/gpio_button.h"
#include "hal/gpio_led.h"

namespace boothscan::daemon {

// camera.depth/.color and [replay] (with [replay.fault]) -> the backends and their parameters.
hal::CameraSetup camera_setup(const config::Config& config);

// [replay.fault] (and the stream's camera.*.timeout_ms as its stall time) -> the fault layer.
hal::FaultParams fault_params(const config::Config& config);

// [trigger] gpio_chip/gpio_line/debounce_ms -> the button, or nullopt when
// no gpio_chip is configured. A line given by offset becomes its decimal text.
std::optional<hal::GpioButtonParams> button_params(const config::Config& config);

// [trigger] led_chip/led_line -> the LED, or nullopt when no led_chip is configured.
std::optional<hal::GpioLedParams> led_params(const config::Config& config);

// registration.pair_tolerance_ms -> the pairer (capacity 8 pending frames a stream).
hal::PairingParams pairing_params(const config::Config& config);

}  // namespace boothscan::daemon
