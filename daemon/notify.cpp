#include "daemon/notify.h"

#include <systemd/sd-daemon.h>

namespace boothscan::daemon {

Notifier::Notifier(bool use_watchdog) {
  std::uint64_t usec = 0;
  // unset_environment = 0: a post-scan hook or test may still want to see them.
  if (use_watchdog && sd_watchdog_enabled(0, &usec) > 0 && usec > 0)
    watchdog_interval_us_ = static_cast<std::int64_t>(usec / 2);
  buffer_.reserve(256);
  last_status_.reserve(256);
}

void Notifier::send(const std::string& message) { (void)sd_notify(0, message.c_str()); }

void Notifier::ready() { send("READY=1"); }

void Notifier::status(std::string_view text) {
  if (text == last_status_) return;
  last_status_.assign(text);
  buffer_.assign("STATUS=");
  buffer_.append(text);
  send(buffer_);
}

void Notifier::watchdog() { send("WATCHDOG=1"); }
void Notifier::stopping() { send("STOPPING=1"); }
void Notifier::reloading() { send("RELOADING=1"); }

}  // namespace boothscan::daemon
