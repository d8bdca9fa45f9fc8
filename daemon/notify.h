// daemon/notify.h — what boothscand tells systemd (Type=notify), through
// libsystemd's sd_notify: READY=1 once cameras are open and memory is
// allocated, STATUS=<state and detail> on every change, WATCHDOG=1 from the
// loop's timer, STOPPING=1 on the way out. Without NOTIFY_SOCKET every call
// is a no-op (sd_notify returns 0), so the daemon runs the same by hand.
//
// Loop thread only. status() sends only when the text changed.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace boothscan::daemon {

class Notifier {
 public:
  // Reads WATCHDOG_USEC/WATCHDOG_PID (sd_watchdog_enabled). `use_watchdog`
  // false (config: daemon.watchdog) ignores them.
  explicit Notifier(bool use_watchdog);

  // The interval at which watchdog() must run: half of WATCHDOG_USEC, or 0
  // when systemd did not ask for a watchdog (or it is disabled).
  std::int64_t watchdog_interval_us() const noexcept { return watchdog_interval_us_; }

  void ready();
  void status(std::string_view text);
  void watchdog();
  void stopping();
  // "RELOADING=1" around a SIGHUP reload, then READY=1 again.
  void reloading();

 private:
  void send(const std::string& message);
  std::int64_t watchdog_interval_us_ = 0;
  std::string last_status_;
  std::string buffer_;
};

}  // namespace boothscan::daemon
