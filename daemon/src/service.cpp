#include "telemand/daemon/service.hpp"

#include <systemd/sd-daemon.h>

#include <cstdio>
#include <cstdlib>

namespace telemand::daemon {

namespace {
constexpr std::uint64_t kStatusMinPeriodNs = 1'000'000'000ull;  // STATUS= at most once a second
}

ServiceNotifier::ServiceNotifier(LogFn log) : log_(log) {
  const char* socket = std::getenv("NOTIFY_SOCKET");
  active_ = socket != nullptr && socket[0] != '\0';
  std::uint64_t usec = 0;
  // > 0: the watchdog is on for this process ($WATCHDOG_PID unset or ours).
  if (active_ && sd_watchdog_enabled(0, &usec) > 0) watchdog_usec_ = usec;
}

bool ServiceNotifier::send(const std::string& message) {
  if (!active_) return false;
  const int r = sd_notify(0, message.c_str());
  return r > 0;
}

std::string ServiceNotifier::status_line(const Supervision& s, std::uint32_t stalled_mask) {
  char head[96];
  const double rtf = s.wall_time_s > 0.0 ? s.sim_time_s / s.wall_time_s : 0.0;
  int n = 0;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) n += static_cast<int>((s.arm_mask >> i) & 1u);
  std::snprintf(head, sizeof head, "%s, t %.1f s, rtf %.2f, %d arm%s", clock_name(s.clock), s.sim_time_s, rtf, n,
                n == 1 ? "" : "s");
  std::string line = head;
  const char* sep = ": ";
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (((s.arm_mask >> i) & 1u) == 0) continue;
    line += sep;
    line += shm::arm_name(static_cast<shm::ArmId>(i));
    line += ' ';
    line += shm::arm_state_name(s.state[i]);
    if (((stalled_mask >> i) & 1u) != 0) line += " STALLED";
    sep = ", ";
  }
  return line;
}

void ServiceNotifier::supervise(const Supervision& s) {
  if (!active_) return;
  std::lock_guard<std::mutex> lock(mutex_);
  if (stopping_) return;
  std::string messages;
  if (!ready_) {
    bool all_ran = s.arm_mask != 0;
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      if (((s.arm_mask >> i) & 1u) != 0 && s.cycles[i] == 0) all_ran = false;
    }
    if (all_ran) {
      ready_ = true;
      messages += "READY=1\n";
      // The first ping goes with READY; the reference counts are the ones that proved the start.
      if (watchdog_usec_ != 0) {
        messages += "WATCHDOG=1\n";
        ++pings_;
        last_ping_ns_ = s.now_ns;
        cycles_at_ping_ = s.cycles;
      }
    }
  } else if (watchdog_usec_ != 0 && s.now_ns - last_ping_ns_ >= ping_interval_ns()) {
    // One ping per interval, and only when every arm thread made progress during it: a thread
    // blocked in its cycle (a backend call that hangs, a deadlock) must not be covered by a
    // healthy supervision loop.
    std::uint32_t stalled = 0;
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      if (((s.arm_mask >> i) & 1u) != 0 && s.cycles[i] <= cycles_at_ping_[i]) stalled |= 1u << i;
    }
    if (stalled == 0) {
      messages += "WATCHDOG=1\n";
      ++pings_;
      last_ping_ns_ = s.now_ns;
      cycles_at_ping_ = s.cycles;
      if (stalled_mask_ != 0 && log_ != nullptr) log_("info", "every arm thread runs again; watchdog pings resumed");
      stalled_mask_ = 0;
    } else if ((stalled & ~stalled_mask_) != 0) {
      std::string names;
      for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
        if (((stalled >> i) & 1u) == 0) continue;
        names += names.empty() ? "" : ", ";
        names +=
            shm::arm_name(static_cast<shm::ArmId>(i)) + std::string(" (cycle ") + std::to_string(s.cycles[i]) + ")";
      }
      stalled_mask_ |= stalled;
      if (log_ != nullptr) {
        log_("error", "arm thread stalled: " + names + " made no cycle for " +
                          std::to_string((s.now_ns - last_ping_ns_) / 1'000'000ull) +
                          " ms; withholding the systemd watchdog ping (WatchdogSec " +
                          std::to_string(watchdog_usec_ / 1000) + " ms)");
      }
    }
  }
  // The status line carries the run time, so it changes every call; the rate limit keeps the
  // notifications at about 1 Hz.
  const std::string status = status_line(s, stalled_mask_);
  if (status != last_status_ && (last_status_ns_ == 0 || s.now_ns - last_status_ns_ >= kStatusMinPeriodNs)) {
    messages += "STATUS=" + status + "\n";
    last_status_ = status;
    last_status_ns_ = s.now_ns;
  }
  if (!messages.empty()) {
    messages.pop_back();  // sd_notify: assignments separated by newlines
    send(messages);
  }
}

void ServiceNotifier::stopping(const std::string& status) {
  if (!active_) return;
  std::lock_guard<std::mutex> lock(mutex_);
  std::string message = "STATUS=" + status;
  if (!stopping_) message = "STOPPING=1\n" + message;
  stopping_ = true;
  send(message);
}

bool ServiceNotifier::ready_sent() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return ready_;
}

std::uint64_t ServiceNotifier::pings_sent() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return pings_;
}

}  // namespace telemand::daemon
