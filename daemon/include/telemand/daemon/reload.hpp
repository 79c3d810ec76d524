// Hot reload of the configuration (docs/config.md "Hot reload"): triggers (a change of the file,
// read once its writer closed or renamed it and it stayed quiet; SIGHUP; `telemandctl reload`),
// parse and validate away from the arm threads, diff against the set in use, classify every
// changed key as hot (applied, ramped) or needing a restart (reported, not applied), name the keys
// that vanished from the file, and hand the new set to the arms. A rejected file changes nothing.
//
// Threads: reload() runs on the caller's thread (never an arm thread); the watcher thread started
// by start() calls it for file changes, SIGHUP and queued requests. Calls are serialised.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "telemand/daemon/config.hpp"
#include "telemand/shm/records.hpp"

namespace telemand::daemon {

/// Whether a changed key takes effect on reload or only at the next start.
enum class KeyClass { kHot, kRestart };
/// Classification of a dotted key path (docs/config.md, column "reload").
KeyClass classify_key(const std::string& key_path);

/// Keys whose effective value differs between two loads (added and removed keys included), in
/// path order.
std::vector<std::string> changed_keys(const KeyTable& before, const KeyTable& after);

struct ReloadOutcome {
  enum class Result { kAccepted, kUnchanged, kRejected };
  Result result = Result::kUnchanged;
  std::string trigger;                     // "SIGHUP", "file change", "request from pid 12", ...
  std::uint64_t generation = 0;            // parameter sets applied since start (0: the start set)
  double ramp_s = 0.0;                     // accepted: time over which the gains move
  std::vector<std::string> applied;        // hot keys now ramping to their new values
  std::vector<std::string> needs_restart;  // changed keys not applied
  std::vector<std::string> vanished;       // keys the previous file gave and this one lacks (defaults now)
  std::string error;                       // rejected: the first error (file:line:col: key: ...)
};

class Reloader {
 public:
  struct Setup {
    DaemonConfig running;  // the set the daemon started with (its overrides apply to every reload)
    /// Models of the arms that run (nullptr for the others), to check per-joint arrays.
    std::array<const rt::ArmModel*, shm::kNumArms> models{};
    std::function<void(const char* level, const std::string& message)> log;
    /// Publishes to the event ring (any thread).
    std::function<void(std::uint32_t code, shm::EventSeverity severity, const std::string& text)> event;
    /// Hands the merged set (hot keys of the file, everything else as running) to every arm.
    std::function<void(const DaemonConfig& next, std::uint64_t generation)> apply;
  };

  explicit Reloader(Setup setup);
  ~Reloader();
  Reloader(const Reloader&) = delete;
  Reloader& operator=(const Reloader&) = delete;

  /// Reads, validates, diffs and applies the file now, on the calling thread (not realtime).
  /// Logs the outcome and publishes its events.
  ReloadOutcome reload(const std::string& trigger);

  /// Starts the watcher thread: inotify on the file's directory (when reload.watch), queued
  /// requests, and `signal_flag` (set by a SIGHUP handler; may be nullptr). A file change is read
  /// only after its writer closed it (IN_CLOSE_WRITE) or renamed it into place (IN_MOVED_TO) and
  /// it then stayed quiet for reload.debounce_ms; a writer that keeps it open is waited for.
  void start(std::atomic<bool>* signal_flag);
  /// Stops and joins the watcher thread (also done by the destructor).
  void stop();
  /// Queues a reload for the watcher thread (any non-realtime thread; returns at once). Without a
  /// watcher thread the reload happens on the caller's thread.
  void request(const std::string& trigger);

  /// The set in use (a copy; thread-safe).
  DaemonConfig running() const;
  std::uint64_t generation() const noexcept { return generation_.load(std::memory_order_relaxed); }
  /// Reloads done so far, each outcome (for tests and the report).
  std::uint64_t count(ReloadOutcome::Result r) const noexcept;

 private:
  ReloadOutcome reload_locked(const std::string& trigger);
  ReloadOutcome evaluate_locked(const std::string& trigger, std::set<std::string>& in_file);
  void validate_against_models(const DaemonConfig& next) const;
  DaemonConfig merge(const DaemonConfig& next, const std::vector<std::string>& restart_keys,
                     const std::string& text) const;
  void report(const ReloadOutcome& o);
  void watch_loop(std::atomic<bool>* signal_flag, int inotify_fd);

  Setup setup_;
  mutable std::mutex mutex_;  // serialises reloads, guards running_
  DaemonConfig running_;
  std::set<std::string> file_keys_;  // keys the last accepted or unchanged file gave (guarded by mutex_)
  std::atomic<std::uint64_t> generation_{0};
  std::atomic<double> debounce_ms_;  // reload.debounce_ms in use (read by the watcher)
  std::array<std::atomic<std::uint64_t>, 3> counts_{};

  std::mutex queue_mutex_;
  std::vector<std::string> queue_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  int wake_fd_ = -1;  // eventfd: request() and stop() wake the watcher
};

/// "file:line:col: key: ..." with the directory part of the file removed (event texts are short).
std::string short_error(const std::string& message, const std::string& file);

}  // namespace telemand::daemon
