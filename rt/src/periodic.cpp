// Periodic RT threads (absolute-deadline sleeping, overrun skipping), the lockstep clock, and
// the RT set-up helper whose status a policy enforces or warns about (SPEC "Threads and data
// flow": SCHED_FIFO, mlockall, pre-faulted stacks, affinity, per-thread statistics).
#include "telemand/rt/periodic.hpp"

#include <alloca.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <time.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <utility>

namespace telemand::rt {

namespace {

constexpr std::uint64_t kNsPerS = 1'000'000'000;

// Thread-safe (unlike strerror): glibc's static description table.
const char* error_text(int err) noexcept {
  const char* text = strerrordesc_np(err);
  return text != nullptr ? text : "unknown error";
}

timespec to_timespec(std::uint64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(ns % kNsPerS);
  return ts;
}

// Sleeps to an absolute CLOCK_MONOTONIC time. Absolute, so a signal or a late wake-up never
// shifts later deadlines (ros2_control sleeping_policies.cpp does the same).
void sleep_until_ns(std::uint64_t deadline_ns) noexcept {
  const timespec ts = to_timespec(deadline_ns);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

// Touches `bytes` of stack below the caller so the pages are resident (and, after mlockall,
// locked) before the first cycle: a page fault in the cycle costs tens of microseconds.
[[gnu::noinline]] void prefault_stack(std::size_t bytes) noexcept {
  if (bytes == 0) {
    return;
  }
  auto* stack = static_cast<volatile unsigned char*>(alloca(bytes));
  constexpr std::size_t kPage = 4096;
  for (std::size_t i = 0; i < bytes; i += kPage) {
    stack[i] = 0;
  }
  stack[bytes - 1] = 0;
}

// Keeps the pre-fault well inside the thread's stack (std::thread: 8 MiB by default).
std::size_t clamp_to_stack(std::size_t bytes) noexcept {
  pthread_attr_t attr;
  if (pthread_getattr_np(pthread_self(), &attr) != 0) {
    return bytes;
  }
  std::size_t stack_size = 0;
  if (pthread_attr_getstacksize(&attr, &stack_size) != 0) {
    stack_size = 0;
  }
  pthread_attr_destroy(&attr);
  if (stack_size != 0 && bytes > stack_size / 2) {
    return stack_size / 2;
  }
  return bytes;
}

// mlockall is process-wide: the first thread that asks does it; everyone sees its result.
// Returns 0 or the errno of the failed call.
int lock_process_memory_once() noexcept {
  static const int result = [] { return mlockall(MCL_CURRENT | MCL_FUTURE) == 0 ? 0 : errno; }();
  return result;
}

std::atomic<bool> g_memory_locked{false};
std::atomic<bool> g_fifo_warning_printed{false};

std::string fifo_advice(int err, int priority) {
  if (err == EINVAL) {
    const int lo = sched_get_priority_min(SCHED_FIFO);
    const int hi = sched_get_priority_max(SCHED_FIFO);
    return "Set a priority in [" + std::to_string(lo) + ", " + std::to_string(hi) +
           "] (config: priority = " + std::to_string(priority) + ").";
  }
  return "Grant CAP_SYS_NICE or set LimitRTPRIO=99 (systemd) / rtprio in "
         "/etc/security/limits.conf.";
}

void append(std::string& message, const std::string& part) {
  if (!message.empty()) {
    message += ' ';
  }
  message += part;
}

// First deadline index whose deadline is not before now_ns.
std::uint64_t first_index_not_before(std::uint64_t base_ns, std::uint64_t period_ns, std::uint64_t now_ns) noexcept {
  if (now_ns <= base_ns) {
    return 0;
  }
  return (now_ns - base_ns + period_ns - 1) / period_ns;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// LatencyHistogram
//
// Buckets 0..1023: [b, b+1) µs. Then octave o = 0..15 covers [1024 µs * 2^o, 2048 µs * 2^o) in
// 8 equal sub-buckets of 128 µs * 2^o. Every edge is a whole number of µs, so bucketing on
// floor(ns / 1000) is exact. The last bucket is open above (everything >= its lower edge).

namespace {
constexpr int kLinearBuckets = 1024;
constexpr int kSubBuckets = 8;
constexpr std::uint64_t kNsPerUs = 1000;
}  // namespace

int LatencyHistogram::bucket_of(std::uint64_t ns) noexcept {
  const std::uint64_t us = ns / kNsPerUs;
  if (us < static_cast<std::uint64_t>(kLinearBuckets)) {
    return static_cast<int>(us);
  }
  const int log2_us = 63 - __builtin_clzll(us);  // >= 10
  const int octave = log2_us - 10;
  const int sub = static_cast<int>(us >> (octave + 7)) - kSubBuckets;  // us / (128 µs * 2^o) - 8
  const int bucket = kLinearBuckets + kSubBuckets * octave + sub;
  return bucket < kBuckets ? bucket : kBuckets - 1;
}

std::uint64_t LatencyHistogram::bucket_lower_ns(int bucket) noexcept {
  if (bucket <= 0) {
    return 0;
  }
  if (bucket < kLinearBuckets) {
    return static_cast<std::uint64_t>(bucket) * kNsPerUs;
  }
  if (bucket >= kBuckets) {
    bucket = kBuckets - 1;
  }
  const int octave = (bucket - kLinearBuckets) / kSubBuckets;
  const int sub = (bucket - kLinearBuckets) % kSubBuckets;
  return (std::uint64_t{128} << octave) * static_cast<std::uint64_t>(kSubBuckets + sub) * kNsPerUs;
}

std::uint64_t LatencyHistogram::bucket_upper_ns(int bucket) noexcept {
  if (bucket >= kBuckets - 1) {
    return UINT64_MAX;
  }
  return bucket_lower_ns(bucket < 0 ? 1 : bucket + 1);
}

void LatencyHistogram::record(std::uint64_t ns) noexcept TELEMAND_NONBLOCKING {
  // Relaxed everywhere: counters are statistics, no reader infers anything about other memory
  // from them. fetch_add (not load+store) keeps a concurrent reset() from being torn apart.
  counts_[static_cast<std::size_t>(bucket_of(ns))].fetch_add(1, std::memory_order_relaxed);
  sum_.fetch_add(ns, std::memory_order_relaxed);
  std::uint64_t seen = max_.load(std::memory_order_relaxed);
  while (ns > seen && !max_.compare_exchange_weak(seen, ns, std::memory_order_relaxed)) {
  }
  n_.fetch_add(1, std::memory_order_relaxed);
}

void LatencyHistogram::reset() noexcept {
  for (auto& c : counts_) {
    c.store(0, std::memory_order_relaxed);
  }
  n_.store(0, std::memory_order_relaxed);
  max_.store(0, std::memory_order_relaxed);
  sum_.store(0, std::memory_order_relaxed);
}

std::uint64_t LatencyHistogram::count() const noexcept {
  return n_.load(std::memory_order_relaxed);
}

std::uint64_t LatencyHistogram::max_ns() const noexcept {
  return max_.load(std::memory_order_relaxed);
}

double LatencyHistogram::mean_ns() const noexcept {
  const std::uint64_t n = count();
  if (n == 0) {
    return 0.0;
  }
  return static_cast<double>(sum_.load(std::memory_order_relaxed)) / static_cast<double>(n);
}

std::uint64_t LatencyHistogram::bucket_count(int bucket) const noexcept {
  if (bucket < 0 || bucket >= kBuckets) {
    return 0;
  }
  return counts_[static_cast<std::size_t>(bucket)].load(std::memory_order_relaxed);
}

std::uint64_t LatencyHistogram::quantile_ns(double q) const noexcept {
  // Total from the buckets themselves, so the rank is consistent with what we walk even while
  // the writer keeps recording.
  std::uint64_t total = 0;
  for (const auto& c : counts_) {
    total += c.load(std::memory_order_relaxed);
  }
  if (total == 0) {
    return 0;
  }
  if (!(q > 0.0)) {  // also catches NaN
    q = 0.0;
  }
  if (q > 1.0) {
    q = 1.0;
  }
  std::uint64_t rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(total)));
  if (rank < 1) {
    rank = 1;
  }
  if (rank > total) {
    rank = total;
  }
  std::uint64_t cumulative = 0;
  for (int b = 0; b < kBuckets; ++b) {
    cumulative += counts_[static_cast<std::size_t>(b)].load(std::memory_order_relaxed);
    if (cumulative >= rank) {
      return b == kBuckets - 1 ? max_ns() : bucket_upper_ns(b);
    }
  }
  return max_ns();  // the writer raced the two passes; the largest sample is a safe answer
}

// ---------------------------------------------------------------------------------------------
// RT set-up

MemoryLockStatus lock_process_memory() noexcept {
  MemoryLockStatus status;
  status.error = lock_process_memory_once();
  status.locked = status.error == 0;
  if (status.locked) {
    g_memory_locked.store(true, std::memory_order_relaxed);
  } else {
    try {
      status.message = std::string("mlockall(MCL_CURRENT|MCL_FUTURE) failed (") + error_text(status.error) +
                       "): page faults may stall the cycle. Raise RLIMIT_MEMLOCK "
                       "(LimitMEMLOCK=infinity in systemd) or grant CAP_IPC_LOCK.";
    } catch (...) {  // NOLINT(bugprone-empty-catch): out of memory for the text; the flags still tell
    }
  }
  return status;
}

RtSetupStatus apply_rt_settings(const RtConfig& config) noexcept {
  RtSetupStatus status;

  if (config.lock_memory) {
    const MemoryLockStatus lock = lock_process_memory();
    if (!lock.locked) append(status.message, lock.message);
  }
  status.memory_locked = g_memory_locked.load(std::memory_order_relaxed);

  prefault_stack(clamp_to_stack(config.prefault_stack_bytes));

  if (config.cpu >= 0) {
    if (config.cpu >= CPU_SETSIZE) {
      append(status.message, "CPU " + std::to_string(config.cpu) + " out of range; not pinned.");
    } else {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(static_cast<std::size_t>(config.cpu), &set);
      const int err = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
      if (err == 0) {
        status.affinity = true;
      } else {
        append(status.message,
               "pinning to CPU " + std::to_string(config.cpu) + " failed (" + error_text(err) + "); running unpinned.");
      }
    }
  }

  sched_param param{};
  param.sched_priority = config.priority;
  int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  if (err == 0) {
    int policy = SCHED_OTHER;
    sched_param actual{};
    if (pthread_getschedparam(pthread_self(), &policy, &actual) == 0 && policy == SCHED_FIFO) {
      status.fifo = true;
    } else {
      err = EPERM;
    }
  }
  if (!status.fifo) {
    // Explicit SCHED_OTHER: a thread spawned by an RT thread would otherwise keep its policy.
    sched_param other{};
    other.sched_priority = 0;
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &other);
    const std::string text =
        "SCHED_FIFO priority " + std::to_string(config.priority) + " refused (" + error_text(err) + ")";
    append(status.message, text + ". " + fifo_advice(err, config.priority));
    // With require_rt the caller fails instead of running; a "running as SCHED_OTHER" warning
    // would then be false. Otherwise: once per process, loud, with what to do about it.
    if (!config.require_rt && !g_fifo_warning_printed.exchange(true, std::memory_order_relaxed)) {
      const std::string warning = "telemand: WARNING: " + text +
                                  ": running arm threads as SCHED_OTHER \u2014 timing will "
                                  "jitter. " +
                                  fifo_advice(err, config.priority) + "\n";
      std::fputs(warning.c_str(), stderr);
      std::fflush(stderr);
    }
  }
  return status;
}

// ---------------------------------------------------------------------------------------------
// PeriodicThread

PeriodicThread::~PeriodicThread() {
  request_stop();
  join();
}

RtSetupStatus PeriodicThread::start(std::string name, const RtConfig& config, std::uint64_t start_ns, CycleFn fn) {
  if (thread_.joinable()) {
    throw std::logic_error("PeriodicThread::start('" + name + "'): already started; join() first");
  }
  wait_ = nullptr;  // timer-clocked
  return launch(std::move(name), config, start_ns, std::move(fn));
}

// start() and start_device_clocked() have checked that no thread runs (before setting wait_).
RtSetupStatus PeriodicThread::launch(std::string name, const RtConfig& config, std::uint64_t start_ns, CycleFn fn) {
  if (config.period_ns == 0) {
    throw std::invalid_argument("PeriodicThread::start('" + name + "'): period_ns must be > 0, got 0");
  }
  if (!fn) {
    throw std::invalid_argument("PeriodicThread::start('" + name + "'): empty cycle callback");
  }
  fn_ = std::move(fn);
  stop_.store(false, std::memory_order_relaxed);
  running_.store(true, std::memory_order_relaxed);
  std::promise<RtSetupStatus> ready;
  std::future<RtSetupStatus> status = ready.get_future();
  try {
    thread_ = std::thread(&PeriodicThread::run, this, std::move(name), config, start_ns, std::move(ready));
  } catch (...) {
    running_.store(false, std::memory_order_relaxed);
    throw;
  }
  return status.get();
}

void PeriodicThread::request_stop() noexcept {
  // Release pairs with the acquire load in run(): nothing else rides on it, but it is cheap.
  stop_.store(true, std::memory_order_release);
}

void PeriodicThread::join() {
  if (thread_.joinable()) {
    thread_.join();
  }
}

bool PeriodicThread::join_for(std::uint64_t timeout_ns) {
  if (!thread_.joinable()) return true;
  const std::uint64_t deadline = monotonic_ns() + timeout_ns;
  while (running_.load(std::memory_order_acquire) && monotonic_ns() < deadline) {
    sleep_until_ns(monotonic_ns() + 5'000'000ull);
  }
  if (running_.load(std::memory_order_acquire)) {
    thread_.detach();
    return false;
  }
  thread_.join();
  return true;
}

bool PeriodicThread::running() const noexcept {
  return running_.load(std::memory_order_acquire);
}

void PeriodicThread::run(const std::string& name, RtConfig config, std::uint64_t start_ns,
                         std::promise<RtSetupStatus> ready) {
  // The kernel limits thread names to 15 characters plus NUL.
  pthread_setname_np(pthread_self(), name.substr(0, 15).c_str());
  ready.set_value(apply_rt_settings(config));

  const std::uint64_t period_ns = config.period_ns;
  const std::uint64_t base_ns = start_ns + config.phase_ns;
  if (wait_) {
    run_device_clocked(base_ns, period_ns);
    running_.store(false, std::memory_order_release);
    return;
  }
  std::uint64_t k = first_index_not_before(base_ns, period_ns, monotonic_ns());

  // Realtime context from here on: no allocation, no lock; the callback obeys the same rules.
  while (!stop_.load(std::memory_order_acquire)) {
    const std::uint64_t deadline_ns = base_ns + k * period_ns;
    const std::uint64_t sleep_from_ns = monotonic_ns();  // CycleInfo::wait_ns: the timer sleep
    sleep_until_ns(deadline_ns);
    if (stop_.load(std::memory_order_acquire)) {
      break;
    }
    const std::uint64_t now_ns = monotonic_ns();
    const std::uint64_t latency_ns = now_ns > deadline_ns ? now_ns - deadline_ns : 0;
    fn_(CycleInfo{k, deadline_ns, now_ns, latency_ns, period_ns, now_ns - sleep_from_ns});
    const std::uint64_t end_ns = monotonic_ns();

    stats_.wake_latency.record(latency_ns);
    stats_.compute.record(end_ns - now_ns);
    stats_.cycles.fetch_add(1, std::memory_order_relaxed);

    // Overrun: the cycle ended after the next deadline. Resume at the first deadline still in
    // the future and count the ones passed over; running them late in a burst would feed the
    // controllers stale, bunched-up time steps.
    std::uint64_t next = k + 1;
    if (end_ns > base_ns + next * period_ns) {
      const std::uint64_t first_future = (end_ns - base_ns) / period_ns + 1;
      stats_.overruns.fetch_add(first_future - next, std::memory_order_relaxed);
      next = first_future;
    }
    k = next;
  }
  running_.store(false, std::memory_order_release);
}

RtSetupStatus PeriodicThread::start_device_clocked(std::string name, const RtConfig& config, std::uint64_t start_ns,
                                                   std::uint64_t watchdog_ns, DeviceWaitFn wait, CycleFn fn) {
  if (!wait) {
    throw std::invalid_argument("PeriodicThread::start_device_clocked('" + name + "'): empty device wait");
  }
  if (watchdog_ns <= config.period_ns) {
    throw std::invalid_argument("PeriodicThread::start_device_clocked('" + name + "'): watchdog " +
                                std::to_string(watchdog_ns) + " ns must exceed the period " +
                                std::to_string(config.period_ns) + " ns");
  }
  if (thread_.joinable()) {
    throw std::logic_error("PeriodicThread::start_device_clocked('" + name + "'): already started; join() first");
  }
  wait_ = std::move(wait);
  watchdog_ns_ = watchdog_ns;
  return launch(std::move(name), config, start_ns, std::move(fn));
}

// A device-clocked loop (periodic.hpp start_device_clocked). Each pass waits for the device with
// one deadline: while states arrive, the last state's ready time + the watchdog; once the watchdog
// fired (or the device reports a fault), the timer's next deadline, so the fault cycles run at the
// period and a returning device clocks the cycle again at once.
void PeriodicThread::run_device_clocked(std::uint64_t base_ns, std::uint64_t period_ns) {
  std::uint64_t k = 0;
  std::uint64_t last_ready_ns = 0;  // ready time of the last device state, 0 before the first
  std::uint64_t timer_next_ns = 0;  // != 0: the timer clocks the cycles (no device state)
  while (!stop_.load(std::memory_order_acquire)) {
    const std::uint64_t deadline_ns = timer_next_ns != 0   ? timer_next_ns
                                      : last_ready_ns != 0 ? last_ready_ns + watchdog_ns_
                                                           : base_ns + watchdog_ns_;
    const std::uint64_t wait_start_ns = monotonic_ns();
    std::uint64_t ready_ns = 0;
    const DeviceWait r = wait_(deadline_ns, ready_ns);
    if (stop_.load(std::memory_order_acquire)) {
      break;
    }
    std::uint64_t now_ns = monotonic_ns();
    if (r == DeviceWait::kFault && now_ns < deadline_ns) {
      sleep_until_ns(deadline_ns);  // a stopped device answers at once: never spin on it
      now_ns = monotonic_ns();
    }
    CycleInfo info{k, deadline_ns, now_ns, 0, period_ns};
    info.wait_ns = now_ns - wait_start_ns;
    if (r == DeviceWait::kReady) {
      if (ready_ns == 0 || ready_ns > now_ns) ready_ns = now_ns;
      info.deadline_ns = ready_ns;
      info.device_clocked = true;
      last_ready_ns = ready_ns;
      timer_next_ns = 0;
    } else {
      // The first pass without a state after states (or since the start) is the watchdog firing.
      info.device_timeout = timer_next_ns == 0 && r == DeviceWait::kTimeout;
      timer_next_ns = deadline_ns + period_ns;
    }
    info.wake_latency_ns = now_ns > info.deadline_ns ? now_ns - info.deadline_ns : 0;
    fn_(info);
    const std::uint64_t end_ns = monotonic_ns();
    stats_.wake_latency.record(info.wake_latency_ns);
    stats_.compute.record(end_ns - now_ns);
    stats_.cycles.fetch_add(1, std::memory_order_relaxed);
    // Overrun: the reply left after the device's next tick (device-clocked), or the cycle ended
    // past the next timer deadline (then the timer resumes at the first deadline still ahead).
    if (info.device_clocked) {
      if (end_ns > info.deadline_ns + period_ns) stats_.overruns.fetch_add(1, std::memory_order_relaxed);
    } else if (end_ns > timer_next_ns) {
      const std::uint64_t skipped = (end_ns - timer_next_ns) / period_ns + 1;
      stats_.overruns.fetch_add(skipped, std::memory_order_relaxed);
      timer_next_ns += skipped * period_ns;
    }
    ++k;
  }
}

// ---------------------------------------------------------------------------------------------
// LockstepClock

LockstepClock::LockstepClock(std::uint64_t period_ns, std::uint64_t start_ns)
    : period_ns_(period_ns), now_ns_(start_ns) {
  if (period_ns == 0) {
    throw std::invalid_argument("LockstepClock: period_ns must be > 0, got 0");
  }
}

void LockstepClock::add(std::string name, CycleFn fn) {
  if (!fn) {
    throw std::invalid_argument("LockstepClock::add('" + name + "'): empty step callback");
  }
  steps_.emplace_back(std::move(name), std::move(fn));
  stats_.push_back(std::make_unique<CycleStats>());
}

void LockstepClock::step() noexcept {
  const CycleInfo info{cycle_, now_ns_, now_ns_, 0, period_ns_};
  for (std::size_t i = 0; i < steps_.size(); ++i) {
    const std::uint64_t t0_ns = monotonic_ns();
    steps_[i].second(info);
    const std::uint64_t t1_ns = monotonic_ns();
    stats_[i]->compute.record(t1_ns - t0_ns);
    stats_[i]->cycles.fetch_add(1, std::memory_order_relaxed);
  }
  now_ns_ += period_ns_;
  ++cycle_;
}

void LockstepClock::run(std::uint64_t n_periods, double speed_factor, const std::atomic<bool>* stop) {
  const bool paced = speed_factor > 0.0 && std::isfinite(speed_factor);
  const double real_period_ns = paced ? static_cast<double>(period_ns_) / speed_factor : 0.0;
  std::uint64_t pace_start_ns = monotonic_ns();
  std::uint64_t pace_index = 0;  // periods since pace_start_ns
  for (std::uint64_t i = 0; i < n_periods; ++i) {
    // Acquire pairs with the setter's release: whatever it prepared before stopping is visible.
    if (stop != nullptr && stop->load(std::memory_order_acquire)) {
      break;
    }
    if (paced) {
      // Deadlines from the pace origin, not accumulated, so rounding never drifts.
      std::uint64_t deadline_ns =
          pace_start_ns + static_cast<std::uint64_t>(std::llround(static_cast<double>(pace_index) * real_period_ns));
      const std::uint64_t now_ns = monotonic_ns();
      if (now_ns > deadline_ns + static_cast<std::uint64_t>(real_period_ns)) {
        pace_start_ns = now_ns;
        pace_index = 0;
        deadline_ns = now_ns;
      }
      sleep_until_ns(deadline_ns);
      ++pace_index;
    }
    step();
  }
}

}  // namespace telemand::rt
