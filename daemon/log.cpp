#include "daemon/log.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdarg>
#include <cstdio>
#include <cstring>

namespace boothscan::daemon {
namespace {

std::atomic<int> g_max_priority{static_cast<int>(Priority::Info)};

int priority_of(config::LogLevel level) noexcept {
  switch (level) {
    case config::LogLevel::Debug: return 7;
    case config::LogLevel::Info: return 6;
    case config::LogLevel::Notice: return 5;
    case config::LogLevel::Warning: return 4;
    case config::LogLevel::Err: return 3;
  }
  return 6;
}

constexpr std::size_t kLineBytes = 2048;

void write_all(const char* data, std::size_t size) noexcept {
  while (size > 0) {
    const ssize_t n = ::write(STDERR_FILENO, data, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // stderr gone: nothing better to do with a log line
    data += n;
    size -= static_cast<std::size_t>(n);
  }
}

void vlog(Priority priority, std::string_view module, const char* format, va_list args) noexcept {
  if (!log_enabled(priority)) return;
  char line[kLineBytes];
  int used = std::snprintf(line, sizeof line, "<%d>%.*s: ", static_cast<int>(priority),
                           static_cast<int>(module.size()), module.data());
  if (used < 0) return;
  std::size_t at = std::min<std::size_t>(static_cast<std::size_t>(used), sizeof line - 2);
  const int body = std::vsnprintf(line + at, sizeof line - 1 - at, format, args);
  if (body > 0) at = std::min(at + static_cast<std::size_t>(body), sizeof line - 2);
  // A message must stay one journal entry: newlines inside become spaces.
  for (std::size_t i = 0; i < at; ++i)
    if (line[i] == '\n') line[i] = ' ';
  line[at++] = '\n';
  write_all(line, at);
}

}  // namespace

void set_log_level(config::LogLevel level) noexcept { g_max_priority.store(priority_of(level)); }

bool log_enabled(Priority priority) noexcept {
  return static_cast<int>(priority) <= g_max_priority.load(std::memory_order_relaxed);
}

void log_line(Priority priority, std::string_view module, std::string_view message) noexcept {
  log_printf(priority, module, "%.*s", static_cast<int>(message.size()), message.data());
}

void log_printf(Priority priority, std::string_view module, const char* format, ...) noexcept {
  va_list args;
  va_start(args, format);
  vlog(priority, module, format, args);
  va_end(args);
}

#define BOOTHSCAN_LOG_METHOD(name, prio)                 \
  void Log::name(const char* format, ...) const noexcept { \
    va_list args;                                        \
    va_start(args, format);                              \
    vlog(prio, module_, format, args);                   \
    va_end(args);                                        \
  }
BOOTHSCAN_LOG_METHOD(err, Priority::Err)
BOOTHSCAN_LOG_METHOD(warning, Priority::Warning)
BOOTHSCAN_LOG_METHOD(notice, Priority::Notice)
BOOTHSCAN_LOG_METHOD(info, Priority::Info)
BOOTHSCAN_LOG_METHOD(debug, Priority::Debug)
#undef BOOTHSCAN_LOG_METHOD

bool OnceLog::first(std::string_view message) {
  if (message == last_) return false;
  last_.assign(message);
  return true;
}

}  // namespace boothscan::daemon
