// config/print.h — the effective configuration as TOML, and its digest.
#pragma once

#include <string>

#include "config/config.h"

namespace boothscan::config {

// Every key of `config` as TOML, one table per section in a fixed order
// (what `boothscand --check-config FILE` prints). Round trip:
// parse_config(print_config(c), ...) == c for any c that passed validation
// (paths are printed resolved, so no base directory is needed to read it back).
// registration.depth_to_color is printed only when registered = false.
std::string print_config(const Config& config);

// Stable digest of the effective configuration: FNV-1a 64 of print_config(),
// 16 lower-case hex digits (scan.json's "config_digest"). Equal configurations
// give equal digests on every platform; any changed value changes it.
std::string config_digest(const Config& config);

}  // namespace boothscan::config
