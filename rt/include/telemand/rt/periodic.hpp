// Periodic real-time threads, the lockstep clock, and cycle statistics.
// A cycle callback runs in realtime context: it must be noexcept and allocation-free.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <future>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "telemand/shm/clock.hpp"
#include "telemand/shm/realtime.hpp"

namespace telemand::rt {

/// The monotonic clock (shm/clock.hpp: the time base of every stamp).
using shm::monotonic_ns;

/// Fixed-size log-linear histogram of durations (ns), single writer, lock-free readers.
/// Buckets: 1 µs wide up to 1.024 ms, then 8 sub-buckets per power of two for 16 octaves, up to
/// 1.024 ms * 2^16 = 67.1 s; the last bucket also takes everything bigger.
class LatencyHistogram {
 public:
  static constexpr int kBuckets = 1024 + 8 * 16;
  void record(std::uint64_t ns) noexcept TELEMAND_NONBLOCKING;  // realtime context
  void reset() noexcept;
  std::uint64_t count() const noexcept;
  std::uint64_t max_ns() const noexcept;
  double mean_ns() const noexcept;
  /// Upper edge of the bucket holding the ceil(q*n)-th smallest sample (0 <= q <= 1; q = 0 is
  /// the smallest sample); max_ns() when that is the last (open) bucket; 0 when empty.
  /// Readers may run concurrently with the writer: they see a relaxed snapshot.
  std::uint64_t quantile_ns(double q) const noexcept;
  /// Bucket bounds, for printing histograms: bucket b holds [lower, upper). The last bucket
  /// also catches everything bigger; its upper bound is UINT64_MAX.
  static std::uint64_t bucket_lower_ns(int bucket) noexcept;
  static std::uint64_t bucket_upper_ns(int bucket) noexcept;
  static int bucket_index(std::uint64_t ns) noexcept { return bucket_of(ns); }
  std::uint64_t bucket_count(int bucket) const noexcept;

 private:
  static int bucket_of(std::uint64_t ns) noexcept;
  std::array<std::atomic<std::uint64_t>, kBuckets> counts_{};
  std::atomic<std::uint64_t> n_{0}, max_{0}, sum_{0};
};

struct CycleStats {
  LatencyHistogram wake_latency;  // actual wake - deadline
  LatencyHistogram compute;       // callback duration
  std::atomic<std::uint64_t> cycles{0};
  std::atomic<std::uint64_t> overruns{0};  // callback end past the next deadline (cycles skipped)
};

/// What one cycle callback is told.
struct CycleInfo {
  std::uint64_t cycle;            // deadline index k: 0, 1, 2, ...; skips the missed ones after an overrun
  std::uint64_t deadline_ns;      // the scheduled time of this cycle (clock of the run)
  std::uint64_t now_ns;           // when the callback started
  std::uint64_t wake_latency_ns;  // now - deadline (0 in lockstep)
  std::uint64_t period_ns;
  // Device-clocked cycles (backend ABI 2.1 wait_arm); a timer-clocked cycle leaves them at 0/false.
  std::uint64_t wait_ns = 0;    // time spent in the wait before this cycle (timer sleep or device wait)
  bool device_clocked = false;  // deadline_ns is the device state's ready time, not a timer deadline
  bool device_timeout = false;  // the watchdog fired: no device state by deadline_ns + watchdog
};

using CycleFn = std::function<void(const CycleInfo&)>;

/// Outcome of a device-clocked thread's wait for its device (backend ABI 2.1 wait_arm).
enum class DeviceWait {
  kReady,    // a new state is there; ready_ns set
  kTimeout,  // the deadline passed without one
  kFault,    // the device is stopped or faulted: the thread runs its cycles by its timer
};
/// Sends the reply the last cycle queued, then waits until the device's next state or deadline_ns
/// (CLOCK_MONOTONIC). The one blocking call of a device-clocked cycle; not realtime-annotated.
using DeviceWaitFn = std::function<DeviceWait(std::uint64_t deadline_ns, std::uint64_t& ready_ns)>;

struct RtConfig {
  int priority = 80;  // SCHED_FIFO priority 1..99
  int cpu = -1;       // CPU to pin to, -1: no affinity
  std::uint64_t period_ns = 1'000'000;
  std::uint64_t phase_ns = 0;  // offset of this thread's deadlines within the period
  bool lock_memory = true;     // mlockall(MCL_CURRENT | MCL_FUTURE)
  std::size_t prefault_stack_bytes = std::size_t{256} * 1024;
  bool require_rt = false;  // true: fail when SCHED_FIFO is refused; false: warn once
};

/// Outcome of the RT set-up of one thread; the policy (require_rt) decides enforce vs warn.
struct RtSetupStatus {
  bool fifo = false;  // SCHED_FIFO in effect
  bool affinity = false;
  bool memory_locked = false;
  std::string message;  // empty when all requested settings took effect
};

/// Outcome of locking the process's memory (process-wide, so separate from a thread's set-up).
struct MemoryLockStatus {
  bool locked = false;
  int error = 0;        // errno of the failed mlockall, 0 when locked
  std::string message;  // empty when locked; else what failed and what to do about it
};

/// mlockall(MCL_CURRENT | MCL_FUTURE), done once per process: every later call (and every
/// apply_rt_settings with lock_memory) returns the first call's outcome. Prints nothing: the
/// caller's policy (realtime.require_rt) decides whether a failure is fatal or a warning.
MemoryLockStatus lock_process_memory() noexcept;

/// Applies scheduling, affinity and stack pre-faulting to the calling thread. mlockall is
/// process-wide and done once (lock_process_memory). Prints one warning per process when
/// SCHED_FIFO is refused.
RtSetupStatus apply_rt_settings(const RtConfig& config) noexcept;

/// One periodic thread: absolute CLOCK_MONOTONIC deadlines (clock_nanosleep TIMER_ABSTIME).
/// An overrun skips the missed deadlines (no catch-up burst) and counts them.
class PeriodicThread {
 public:
  PeriodicThread() = default;
  ~PeriodicThread();  // stops and joins
  PeriodicThread(const PeriodicThread&) = delete;
  PeriodicThread& operator=(const PeriodicThread&) = delete;

  /// Starts the thread; start_ns is the common epoch (deadline k = start_ns + phase + k*period).
  /// If the epoch is already past, the thread begins at the first deadline not yet past (not
  /// counted as overrun), so threads sharing an epoch share cycle indices.
  /// Returns the RT status seen by the thread once it has applied its settings.
  /// Throws std::invalid_argument (period 0, no callback) or std::logic_error (already started).
  RtSetupStatus start(std::string name, const RtConfig& config, std::uint64_t start_ns, CycleFn fn);
  /// Starts a device-clocked thread (docs/realtime.md "Device-clocked cycles"): each cycle runs
  /// when wait() reports a new device state (CycleInfo.device_clocked, deadline_ns = ready_ns).
  /// The timer is the watchdog: no state within watchdog_ns of the last one (of start_ns for the
  /// first) runs one cycle with CycleInfo.device_timeout set, and from then on cycles run at the
  /// timer's period (each still waiting on the device until its deadline, so a returning device
  /// clocks the cycle again at once). kFault from wait() sleeps to the timer deadline instead.
  /// Overruns: a cycle ending after ready_ns + period. Throws like start().
  RtSetupStatus start_device_clocked(std::string name, const RtConfig& config, std::uint64_t start_ns,
                                     std::uint64_t watchdog_ns, DeviceWaitFn wait, CycleFn fn);
  void request_stop() noexcept;
  void join();
  /// Waits up to timeout_ns for the thread to end (after request_stop) and joins it. A thread
  /// still inside its callback then (a device call that never returns) is detached and false
  /// returned: the caller must end the process without destroying what the callback uses.
  bool join_for(std::uint64_t timeout_ns);
  bool running() const noexcept;
  const CycleStats& stats() const noexcept { return stats_; }

 private:
  void run(const std::string& name, RtConfig config, std::uint64_t start_ns, std::promise<RtSetupStatus> ready);
  RtSetupStatus launch(std::string name, const RtConfig& config, std::uint64_t start_ns, CycleFn fn);
  void run_device_clocked(std::uint64_t base_ns, std::uint64_t period_ns);
  CycleFn fn_;
  DeviceWaitFn wait_;
  std::uint64_t watchdog_ns_ = 0;
  CycleStats stats_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> running_{false};
  std::thread thread_;
};

/// Lockstep clock for simulation: one thread runs every registered step in registration order,
/// then advances simulated time by one period. Deterministic: no wall clock influences it.
class LockstepClock {
 public:
  explicit LockstepClock(std::uint64_t period_ns = 1'000'000, std::uint64_t start_ns = 0);
  /// Registers a step (e.g. "sim", then each arm). Setup only.
  void add(std::string name, CycleFn fn);
  /// Runs one period: every step in order with the same cycle time, then time += period.
  void step() noexcept;
  /// Runs n periods; speed_factor > 0 paces to that multiple of real time, 0 = as fast as possible.
  /// The stop flag is read before each period. When pacing falls behind by more than a period
  /// the pace is re-based (no catch-up burst); simulated time is unaffected either way.
  void run(std::uint64_t n_periods, double speed_factor = 0.0, const std::atomic<bool>* stop = nullptr);
  std::uint64_t now_ns() const noexcept { return now_ns_; }
  std::uint64_t cycle() const noexcept { return cycle_; }
  /// Compute time per registered step.
  const CycleStats& stats(std::size_t index) const noexcept { return *stats_[index]; }
  std::size_t size() const noexcept { return steps_.size(); }

 private:
  std::uint64_t period_ns_;
  std::uint64_t now_ns_;
  std::uint64_t cycle_ = 0;
  std::vector<std::pair<std::string, CycleFn>> steps_;
  std::vector<std::unique_ptr<CycleStats>> stats_;
};

}  // namespace telemand::rt
