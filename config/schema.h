// config/schema.h — the table of every configuration key, shared by the
// reader (load.cpp) and the printer (print.cpp) so the two cannot drift apart.
// Not part of the public interface: use load.h and print.h.
#pragma once

#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <string_view>

#include <toml++/toml.h>

#include "config/config.h"
#include "core/error.h"

namespace boothscan::config::schema {

struct ReadContext {
  std::string where;               // message prefix naming place and key: "f.toml:12:1: ring.frames"
  std::filesystem::path base_dir;  // relative paths are resolved against it; empty = keep as written
};

// How a command-line override's bare word (not a TOML value) is taken.
enum class BareWord { Rejected, String, StringIfNotToml };

struct Field {
  std::string_view key;  // full dotted key, e.g. "camera.depth.intrinsics.fx"
  // Reads one TOML value into `config`. Errors: InvalidInput "<where>: <what>,
  // allowed ..." for a wrong type, range, enum string or format.
  std::function<core::Result<void>(Config&, const toml::node&, const ReadContext&)> read;
  // Appends the value as TOML text (no key, no newline).
  std::function<void(const Config&, std::string&)> write;
  BareWord bare_word = BareWord::Rejected;
  // print_config omits the key when this returns false; nullptr = always printed.
  bool (*printed)(const Config&) = nullptr;
};

// Every key, in print order; keys of one table are contiguous.
std::span<const Field> fields();
const Field* find_field(std::string_view key);

// True when `key` is a table of the schema: "" (the root), "camera", "camera.depth", ...
bool is_table(std::string_view key);
// The names directly under `table` (keys and subtables) in schema order, comma-separated.
std::string children_of(std::string_view table);

// Restores the invariants of config.h (intrinsics size = camera size;
// registered => identity extrinsics; replay.fault.kind = none => the other
// fault keys at their defaults).
void normalise(Config& config);

// Checks that involve more than one key. `where(key)` gives the message prefix
// for a key ("f.toml:12:1: ring.capture_frames"). Errors: InvalidInput.
core::Result<void> check(const Config& config,
                         const std::function<std::string(std::string_view key)>& where);

// TOML text of a string (basic string, escaped) and of a double (shortest
// text that reads back to the same value, always a TOML float).
std::string toml_quote(std::string_view text);
std::string toml_double(double value);

}  // namespace boothscan::config::schema
