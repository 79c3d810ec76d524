// systemd service protocol (sd_notify(3)): READY, STATUS, WATCHDOG and STOPPING notifications
// from the daemon's supervision loop (docs/service.md). Without $NOTIFY_SOCKET (not started by
// systemd as Type=notify) every call does nothing. Non-realtime: never called by an arm thread.
#pragma once

#include <array>
#include <cstdint>
#include <mutex>
#include <string>

#include "telemand/daemon/runtime.hpp"

namespace telemand::daemon {

class ServiceNotifier {
 public:
  /// Reads $NOTIFY_SOCKET and the watchdog settings ($WATCHDOG_USEC, $WATCHDOG_PID through
  /// sd_watchdog_enabled()); the environment is left as it is. `log` reports withheld pings.
  explicit ServiceNotifier(LogFn log = nullptr);

  /// $NOTIFY_SOCKET is set: notifications are sent.
  bool active() const noexcept { return active_; }
  /// The watchdog timeout systemd asked for (WatchdogSec), 0 when there is none.
  std::uint64_t watchdog_usec() const noexcept { return watchdog_usec_; }
  /// Pings are due every half timeout (sd_watchdog_enabled(3) recommends half), 0 without watchdog.
  std::uint64_t ping_interval_ns() const noexcept { return watchdog_usec_ * 500; }

  /// The supervision step, called by the runtime's supervision loop (realtime: every 10 ms;
  /// lockstep: every 100 simulated ms). Sends READY=1 once every running arm has completed a
  /// cycle; then WATCHDOG=1 whenever a ping is due and every running arm's cycle counter has
  /// advanced since the previous ping (a stalled arm thread withholds the ping, so systemd's
  /// watchdog restarts the service); STATUS= when the status line changed, at most once a second.
  void supervise(const Supervision& s);

  /// STOPPING=1 (the first call) with STATUS=`status`; later calls only update the status.
  void stopping(const std::string& status);

  bool ready_sent() const;
  std::uint64_t pings_sent() const;

  /// The STATUS= line for a snapshot: "realtime, t 2.0 s, rtf 1.00, 4 arms: operator_left
  /// tracking, ..."; arms in `stalled_mask` are marked "STALLED".
  static std::string status_line(const Supervision& s, std::uint32_t stalled_mask = 0);

 private:
  bool send(const std::string& message);

  LogFn log_ = nullptr;
  bool active_ = false;
  std::uint64_t watchdog_usec_ = 0;
  mutable std::mutex mutex_;  // supervise() (runtime thread) vs stopping() (signal watcher)
  bool ready_ = false;
  bool stopping_ = false;
  std::uint64_t pings_ = 0;
  std::uint64_t last_ping_ns_ = 0;
  std::array<std::uint64_t, shm::kNumArms> cycles_at_ping_{};
  std::uint32_t stalled_mask_ = 0;  // arms reported as stalled (logged once per stall)
  std::string last_status_;
  std::uint64_t last_status_ns_ = 0;
};

}  // namespace telemand::daemon
