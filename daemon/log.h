// daemon/log.h — boothscand's log: one line per message on stderr, prefixed
// with the sd-daemon priority ("<6>" = SD_INFO, read by journald) and the
// module ("camera: ", "store: ", ...). No colour, no timestamps (journald adds
// them).
//
// Thread-safety: every call may come from any thread; each line is one
// write(2) to fd 2, so lines of two threads never interleave. A line longer
// than 2 KiB is cut. Nothing allocates.
#pragma once

#include <atomic>
#include <string>
#include <string_view>

#include "config/config.h"

namespace boothscan::daemon {

// syslog priorities as sd-daemon.h numbers them.
enum class Priority : int { Err = 3, Warning = 4, Notice = 5, Info = 6, Debug = 7 };

// The lowest priority written (config: logging.level); default info.
void set_log_level(config::LogLevel level) noexcept;
bool log_enabled(Priority priority) noexcept;

// One line "<p>module: message\n".
void log_line(Priority priority, std::string_view module, std::string_view message) noexcept;
void log_printf(Priority priority, std::string_view module, const char* format, ...) noexcept
    __attribute__((format(printf, 3, 4)));

// A module's logger: Log camera_log{"camera"}; camera_log.info("opened %s", name);
class Log {
 public:
  constexpr explicit Log(std::string_view module) noexcept : module_(module) {}
  void err(const char* format, ...) const noexcept __attribute__((format(printf, 2, 3)));
  void warning(const char* format, ...) const noexcept __attribute__((format(printf, 2, 3)));
  void notice(const char* format, ...) const noexcept __attribute__((format(printf, 2, 3)));
  void info(const char* format, ...) const noexcept __attribute__((format(printf, 2, 3)));
  void debug(const char* format, ...) const noexcept __attribute__((format(printf, 2, 3)));
  std::string_view module() const noexcept { return module_; }

 private:
  std::string_view module_;
};

// "Log each distinct error once": remembers the last message logged through
// it; a repeat of the same text is suppressed until reset() (e.g. when the
// device works again). Loop thread only. Allocates when the message changes.
class OnceLog {
 public:
  // True when `message` differs from the last one (and remembers it).
  bool first(std::string_view message);
  void reset() noexcept { last_.clear(); }

 private:
  std::string last_;
};

}  // namespace boothscan::daemon
