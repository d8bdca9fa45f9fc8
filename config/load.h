// config/load.h — reading and validating the configuration file.
//
// Every error is Errc::InvalidInput (Io for a file that cannot be read) with a
// message naming where, the full key and what is allowed, e.g.
//   boothscan.toml:12:1: ring.frames: 0 is out of range (1..600)
//   boothscan.toml:3:1: camera.depth.fromat: unknown key (allowed: backend, device, ...)
//   boothscan.toml:5:1: camera.depth.format: "RGB3" is not one of Z16, Y16, Y16_BE, Y10BPACK, Y14, GREY
// Keys are rejected when unknown (at any depth), of the wrong TOML type, out of
// range or inconsistent with another key (e.g. ring.capture_frames > ring.frames).
// Keys not in the file keep the defaults of config.h. Nothing here throws.
#pragma once

#include <filesystem>
#include <span>
#include <string>
#include <string_view>

#include "config/config.h"
#include "core/error.h"

namespace boothscan::config {

// Reads and validates the file at `path`. Relative paths in the file
// (replay.recording, storage.*_dir, control.socket) are resolved against the
// file's directory, made absolute and normalised. Messages name `path` as given.
// Errors: Io (missing or unreadable: "<path>: cannot read: <reason>"), InvalidInput.
// Does not check the file's permissions: see check_config_permissions().
core::Result<Config> load_config(const std::filesystem::path& path);

// Parses configuration text. `source_name` prefixes messages. Relative paths
// are resolved against `base_dir` (lexically, not made absolute); an empty
// base_dir leaves them as written.
core::Result<Config> parse_config(std::string_view text, std::string_view source_name,
                                  const std::filesystem::path& base_dir = {});

// Applies one command-line override "section.key=value" (e.g. "ring.frames=120",
// "logging.level=debug", "camera.depth.device=/dev/video2",
// 'storage.on_scan=["/usr/bin/rsync", "{path}", "host:"]'). The value is a TOML
// value; a bare word is taken as a string where the key wants one. The same
// checks as for a file apply, and the whole configuration is re-checked;
// relative paths are resolved against the current directory. On error `config`
// is unchanged and the message starts "override 'ring.frames=0': ...".
core::Result<void> apply_override(Config& config, std::string_view assignment);

// Applies several overrides in order and checks the cross-key rules once at
// the end, so keys that depend on each other can be set together
// ("trigger.gpio_chip=gpiochip0", "trigger.gpio_line=17"). All or nothing.
core::Result<void> apply_overrides(Config& config, std::span<const std::string> assignments);

// Rejects a configuration file that group or others may write (the daemon
// runs trigger hooks from it): "<path>: mode 0664 lets group or others change
// the configuration; fix with: chmod go-w <path>". Errors: Io when the file
// cannot be examined, InvalidInput for the mode.
core::Result<void> check_config_permissions(const std::filesystem::path& path);

}  // namespace boothscan::config
