// PeriodicThread and apply_rt_settings. Deadlines are computed, so they are checked exactly;
// nothing here asserts how late a wake-up was (the VM is noisy), only the bookkeeping that
// must hold whatever the timing: deadline arithmetic, overrun counts against cycle indices,
// status flags against what the kernel reports.
#include <gtest/gtest.h>

#include <linux/capability.h>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "common/alloc_guard.hpp"
#include "telemand/rt/periodic.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

namespace {

using telemand::rt::apply_rt_settings;
using telemand::rt::CycleInfo;
using telemand::rt::monotonic_ns;
using telemand::rt::PeriodicThread;
using telemand::rt::RtConfig;
using telemand::rt::RtSetupStatus;

constexpr std::uint64_t kPeriod = 1'000'000;  // 1 ms

RtConfig test_config() {
  RtConfig config;
  config.priority = 20;
  config.period_ns = kPeriod;
  config.lock_memory = false;  // keep the test process unlocked; locking is tested in a child
  return config;
}

// Waits until `counter` reaches n; the timeout only guards against a hang.
bool wait_for(const std::atomic<int>& counter, int n) {
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (counter.load(std::memory_order_acquire) < n) {
    if (std::chrono::steady_clock::now() > give_up) {
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

struct Record {
  CycleInfo info{};
  std::uint64_t overruns_before = 0;  // stats().overruns as seen when this callback started
  std::uint64_t end_ns = 0;           // monotonic time just before the callback returned
};

TEST(PeriodicThread, DeadlinesAreTheEpochPlusWholePeriods) {
  constexpr int kN = 60;
  constexpr std::uint64_t kPhase = 250'000;
  std::array<Record, kN> rec{};
  std::atomic<int> n{0};
  PeriodicThread thread;
  RtConfig config = test_config();
  config.phase_ns = kPhase;
  const std::uint64_t epoch = monotonic_ns() + 5 * kPeriod;
  thread.start("test_cycles", config, epoch, [&](const CycleInfo& info) {
    const int i = n.load(std::memory_order_relaxed);
    if (i < kN) {
      rec[static_cast<std::size_t>(i)] = {info, thread.stats().overruns.load(), 0};
      n.store(i + 1, std::memory_order_release);
    }
  });
  ASSERT_TRUE(wait_for(n, kN));
  thread.request_stop();
  thread.join();
  EXPECT_FALSE(thread.running());

  for (int i = 0; i < kN; ++i) {
    const Record& r = rec[static_cast<std::size_t>(i)];
    EXPECT_EQ(r.info.deadline_ns, epoch + kPhase + r.info.cycle * kPeriod) << i;
    EXPECT_EQ(r.info.period_ns, kPeriod);
    EXPECT_GE(r.info.now_ns, r.info.deadline_ns);  // absolute sleep never wakes early
    EXPECT_EQ(r.info.wake_latency_ns, r.info.now_ns - r.info.deadline_ns);
    // Every deadline index is either run or counted as skipped: index advance = 1 + skips.
    EXPECT_EQ(r.info.cycle - rec[0].info.cycle, static_cast<std::uint64_t>(i) +
                                                    (r.overruns_before - rec[0].overruns_before))
        << i;
    if (i > 0) {
      EXPECT_GT(r.info.cycle, rec[static_cast<std::size_t>(i - 1)].info.cycle);
    }
  }
  const auto& stats = thread.stats();
  EXPECT_GE(stats.cycles.load(), static_cast<std::uint64_t>(kN));
  EXPECT_EQ(stats.wake_latency.count(), stats.cycles.load());
  EXPECT_EQ(stats.compute.count(), stats.cycles.load());
}

TEST(PeriodicThread, OverrunSkipsTheMissedDeadlinesWithoutCatchUp) {
  constexpr int kN = 20;
  constexpr int kSlow = 5;  // the 6th callback sleeps 3.5 periods
  std::array<Record, kN> rec{};
  std::atomic<int> n{0};
  PeriodicThread thread;
  const std::uint64_t epoch = monotonic_ns() + 5 * kPeriod;
  thread.start("test_overrun", test_config(), epoch, [&](const CycleInfo& info) {
    const int i = n.load(std::memory_order_relaxed);
    if (i >= kN) {
      return;
    }
    const std::uint64_t overruns = thread.stats().overruns.load();
    if (i == kSlow) {
      std::this_thread::sleep_for(std::chrono::microseconds(3500));
    }
    rec[static_cast<std::size_t>(i)] = {info, overruns, monotonic_ns()};
    n.store(i + 1, std::memory_order_release);
  });
  ASSERT_TRUE(wait_for(n, kN));
  thread.request_stop();
  thread.join();

  const Record& slow = rec[kSlow];
  const Record& after = rec[kSlow + 1];
  const std::uint64_t skipped = after.info.cycle - slow.info.cycle - 1;
  // The slow callback ended at least 3.5 periods after its deadline, so deadlines k+1..k+3
  // had passed: at least 3 skipped. Exactly 3 when wake-up plus callback overhead stay under
  // half a period, which is usual but timing, so not asserted.
  EXPECT_GE(skipped, 3u);
  // The skip is what the deadline arithmetic gives for the callback's own end time: the loop
  // resumes at the first deadline after the (slightly later) real end.
  const std::uint64_t base = epoch;
  EXPECT_GE(after.info.cycle, (slow.end_ns - base) / kPeriod + 1);
  // No catch-up burst: the next cycle's deadline lies after the slow callback's end.
  EXPECT_GT(after.info.deadline_ns, slow.end_ns);
  // The skipped deadlines are counted as overruns, by the time the next cycle starts.
  EXPECT_EQ(after.overruns_before - slow.overruns_before, skipped);
  EXPECT_GE(thread.stats().overruns.load(), 3u);
  // Cycle indices stay consistent with the overrun count everywhere.
  for (int i = 1; i < kN; ++i) {
    const Record& a = rec[static_cast<std::size_t>(i - 1)];
    const Record& b = rec[static_cast<std::size_t>(i)];
    EXPECT_EQ(b.info.cycle - a.info.cycle - 1, b.overruns_before - a.overruns_before) << i;
    EXPECT_EQ(b.info.deadline_ns, base + b.info.cycle * kPeriod);
  }
}

TEST(PeriodicThread, PastEpochStartsAtTheFirstDeadlineNotYetPast) {
  std::atomic<int> n{0};
  Record first{};
  PeriodicThread thread;
  const std::uint64_t t_before = monotonic_ns();
  const std::uint64_t epoch = t_before - 10 * kPeriod - 300'000;  // 10.3 periods ago
  thread.start("test_late", test_config(), epoch, [&](const CycleInfo& info) {
    if (n.load(std::memory_order_relaxed) == 0) {
      first = {info, thread.stats().overruns.load(), 0};
      n.store(1, std::memory_order_release);
    }
  });
  ASSERT_TRUE(wait_for(n, 1));
  thread.request_stop();
  thread.join();
  EXPECT_GE(first.info.cycle, 11u);  // ceil(10.3)
  EXPECT_GE(first.info.deadline_ns, t_before);
  EXPECT_EQ(first.info.deadline_ns, epoch + first.info.cycle * kPeriod);
  EXPECT_EQ(first.overruns_before, 0u);  // a late start is not an overrun
}

TEST(PeriodicThread, NamesTheThreadWithinTheKernelLimit) {
  std::atomic<int> n{0};
  std::array<char, 32> name{};
  PeriodicThread thread;
  thread.start("operator_left_arm_thread", test_config(), monotonic_ns(),
               [&](const CycleInfo&) {
                 if (n.load(std::memory_order_relaxed) == 0) {
                   pthread_getname_np(pthread_self(), name.data(), name.size());
                   n.store(1, std::memory_order_release);
                 }
               });
  ASSERT_TRUE(wait_for(n, 1));
  thread.request_stop();
  thread.join();
  EXPECT_STREQ(name.data(), "operator_left_a");  // 15 characters
}

TEST(PeriodicThread, RejectsBadStartsAndJoinsOnDestruction) {
  PeriodicThread thread;
  RtConfig zero_period = test_config();
  zero_period.period_ns = 0;
  auto noop = [](const CycleInfo&) {};
  EXPECT_THROW(thread.start("x", zero_period, 0, noop), std::invalid_argument);
  EXPECT_THROW(thread.start("x", test_config(), 0, telemand::rt::CycleFn{}),
               std::invalid_argument);
  EXPECT_FALSE(thread.running());
  thread.start("x", test_config(), monotonic_ns(), noop);
  EXPECT_TRUE(thread.running());
  EXPECT_THROW(thread.start("x", test_config(), 0, noop), std::logic_error);
  thread.request_stop();
  thread.join();
  EXPECT_FALSE(thread.running());
  thread.join();  // idempotent

  std::atomic<int> n{0};
  {
    PeriodicThread scoped;
    scoped.start("scoped", test_config(), monotonic_ns(),
                 [&n](const CycleInfo&) { n.fetch_add(1, std::memory_order_release); });
    ASSERT_TRUE(wait_for(n, 3));
  }  // destructor stops and joins; nothing runs afterwards
  const int after = n.load();
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(n.load(), after);
}

TEST(PeriodicThread, CycleLoopDoesNotAllocate) {
  if (!telemand::test::AllocGuard::kActive) {
    GTEST_SKIP() << "sanitizer build: the allocation guard counts nothing";
  }
  // The guard lives on the RT thread from the 3rd to the 50th callback, so it sees the
  // loop's own bookkeeping (stats, sleep, overrun arithmetic) between the callbacks too.
  std::atomic<int> n{0};
  std::optional<telemand::test::AllocGuard> guard;
  std::uint64_t allocations = 1;
  PeriodicThread thread;
  thread.start("test_noalloc", test_config(), monotonic_ns(), [&](const CycleInfo&) {
    const int i = n.load(std::memory_order_relaxed);
    if (i == 2) {
      guard.emplace();
    } else if (i == 50) {
      allocations = guard->allocations();
    }
    n.store(i + 1, std::memory_order_release);
  });
  ASSERT_TRUE(wait_for(n, 51));
  thread.request_stop();
  thread.join();
  EXPECT_EQ(allocations, 0u);
}

// ---- RT settings ---------------------------------------------------------------------------

bool has_effective_capability(int cap) {
  __user_cap_header_struct header{_LINUX_CAPABILITY_VERSION_3, 0};
  __user_cap_data_struct data[2]{};
  if (syscall(SYS_capget, &header, data) != 0) {
    return false;
  }
  return (data[cap / 32].effective & (1u << (cap % 32))) != 0;
}

// What the credentials allow, from the kernel's rules (sched(7)): CAP_SYS_NICE, or an
// RLIMIT_RTPRIO soft limit at or above the priority. A container may still refuse (RT
// bandwidth of its cgroup), so this is necessary, not sufficient.
bool credentials_allow_fifo(int priority) {
  if (has_effective_capability(CAP_SYS_NICE)) {
    return true;
  }
  rlimit limit{};
  return getrlimit(RLIMIT_RTPRIO, &limit) == 0 &&
         (limit.rlim_cur == RLIM_INFINITY || limit.rlim_cur >= static_cast<rlim_t>(priority));
}

// Asks the kernel directly, on a throw-away thread, whether SCHED_FIFO at `priority` is granted.
bool probe_fifo(int priority) {
  bool granted = false;
  std::thread([&granted, priority] {
    sched_param param{};
    param.sched_priority = priority;
    granted = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param) == 0;
  }).join();
  return granted;
}

TEST(RtSettings, FifoStatusAgreesWithTheKernel) {
  RtConfig config = test_config();
  config.priority = 80;
  std::atomic<int> n{0};
  int policy_seen = -1;
  int priority_seen = -1;
  PeriodicThread thread;
  const RtSetupStatus status =
      thread.start("test_fifo", config, monotonic_ns(), [&](const CycleInfo&) {
        if (n.load(std::memory_order_relaxed) == 0) {
          sched_param param{};
          pthread_getschedparam(pthread_self(), &policy_seen, &param);
          priority_seen = param.sched_priority;
          n.store(1, std::memory_order_release);
        }
      });
  ASSERT_TRUE(wait_for(n, 1));
  thread.request_stop();
  thread.join();

  EXPECT_EQ(status.fifo, probe_fifo(80));
  if (!credentials_allow_fifo(80)) {
    EXPECT_FALSE(status.fifo);
  }
  if (status.fifo) {
    EXPECT_EQ(policy_seen, SCHED_FIFO);
    EXPECT_EQ(priority_seen, 80);
    EXPECT_EQ(status.message, "");
  } else {
    EXPECT_EQ(policy_seen, SCHED_OTHER);
    EXPECT_NE(status.message.find("SCHED_FIFO priority 80 refused"), std::string::npos)
        << status.message;
  }
  EXPECT_FALSE(status.affinity);  // not requested
}

TEST(RtSettings, AffinityPinsOrSaysWhy) {
  RtConfig config = test_config();
  config.cpu = 0;
  std::atomic<int> n{0};
  std::array<int, 20> cpus{};
  PeriodicThread thread;
  const RtSetupStatus status =
      thread.start("test_affinity", config, monotonic_ns(), [&](const CycleInfo&) {
        const int i = n.load(std::memory_order_relaxed);
        if (i < 20) {
          cpus[static_cast<std::size_t>(i)] = sched_getcpu();
          n.store(i + 1, std::memory_order_release);
        }
      });
  ASSERT_TRUE(wait_for(n, 20));
  thread.request_stop();
  thread.join();
  if (status.affinity) {
    for (int cpu : cpus) {
      EXPECT_EQ(cpu, 0);
    }
  } else {
    EXPECT_NE(status.message.find("CPU 0"), std::string::npos) << status.message;
  }

  RtConfig absurd = test_config();
  absurd.cpu = 1 << 20;
  absurd.priority = 0;  // not a FIFO priority: refused with EINVAL, no process-wide warning
  absurd.require_rt = true;
  std::optional<RtSetupStatus> from_thread;
  std::thread([&] { from_thread = apply_rt_settings(absurd); }).join();
  ASSERT_TRUE(from_thread.has_value());
  EXPECT_FALSE(from_thread->affinity);
  EXPECT_FALSE(from_thread->fifo);
  EXPECT_NE(from_thread->message.find("out of range"), std::string::npos) << from_thread->message;
  EXPECT_NE(from_thread->message.find("Invalid argument"), std::string::npos)
      << from_thread->message;
}

// ---- in a fresh process: refused RT, the once-per-process warning, memory locking -----------
//
// Once-per-process state (the warning flag, mlockall) must start unused, so these run as gtest
// death tests in "threadsafe" style: the child re-executes this binary from scratch and runs
// only the statement, which exits with the code of its own checks.

// Runs fn in a forked child (no exec) and returns its exit code.
int exit_code_in_child(const std::function<int()>& fn) {
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    _exit(fn());
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Removes every way to SCHED_FIFO this process has: RLIMIT_RTPRIO 0, CAP_SYS_NICE dropped.
void drop_rt_privileges() {
  const rlimit zero{0, 0};
  setrlimit(RLIMIT_RTPRIO, &zero);
  __user_cap_header_struct header{_LINUX_CAPABILITY_VERSION_3, 0};
  __user_cap_data_struct data[2]{};
  if (syscall(SYS_capget, &header, data) == 0) {
    const unsigned bit = 1u << (CAP_SYS_NICE % 32);
    data[CAP_SYS_NICE / 32].effective &= ~bit;
    data[CAP_SYS_NICE / 32].permitted &= ~bit;
    data[CAP_SYS_NICE / 32].inheritable &= ~bit;
    syscall(SYS_capset, &header, data);
  }
}

// Redirects this process's stderr into a pipe until finish(); enough for a few lines.
class StderrCapture {
 public:
  StderrCapture() {
    std::fflush(stderr);
    saved_ = dup(STDERR_FILENO);
    if (pipe(fds_) == 0) {
      dup2(fds_[1], STDERR_FILENO);
    }
  }
  std::string finish() {
    std::fflush(stderr);
    dup2(saved_, STDERR_FILENO);
    close(saved_);
    close(fds_[1]);
    std::string text;
    char buf[4096];
    ssize_t got = 0;
    while ((got = read(fds_[0], buf, sizeof(buf))) > 0) {
      text.append(buf, static_cast<std::size_t>(got));
    }
    close(fds_[0]);
    return text;
  }

 private:
  int saved_ = -1;
  int fds_[2] = {-1, -1};
};

#define CHILD_CHECK(cond)                                                  \
  do {                                                                     \
    if (!(cond)) {                                                         \
      std::fprintf(stderr, "CHILD-FAIL line %d: %s\n", __LINE__, #cond);   \
      return 1;                                                            \
    }                                                                      \
  } while (false)

constexpr const char* kExpectedWarning =
    "telemand: WARNING: SCHED_FIFO priority 80 refused (Operation not permitted): running arm "
    "threads as SCHED_OTHER \u2014 timing will jitter. Grant CAP_SYS_NICE or set LimitRTPRIO=99 "
    "(systemd) / rtprio in /etc/security/limits.conf.\n";

int refused_fifo_checks() {
  drop_rt_privileges();
  CHILD_CHECK(!probe_fifo(80));
  RtConfig config = test_config();
  config.priority = 80;
  StderrCapture capture;

  // require_rt: the caller will fail, so no "running as SCHED_OTHER" warning, but the status
  // carries the actionable message.
  RtConfig strict = config;
  strict.require_rt = true;
  RtSetupStatus strict_status;
  {
    PeriodicThread t;
    strict_status = t.start("strict", strict, monotonic_ns(), [](const CycleInfo&) {});
  }
  const std::string after_strict = capture.finish();
  CHILD_CHECK(after_strict.empty());
  CHILD_CHECK(!strict_status.fifo);
  CHILD_CHECK(strict_status.message.find(
                  "SCHED_FIFO priority 80 refused (Operation not permitted)") != std::string::npos);
  CHILD_CHECK(strict_status.message.find("CAP_SYS_NICE") != std::string::npos);

  // Four tolerant threads: each falls back and says so in its status; stderr gets one line.
  StderrCapture capture2;
  std::array<PeriodicThread, 4> threads;
  std::array<std::atomic<int>, 4> policies{};
  std::array<RtSetupStatus, 4> statuses;
  for (std::size_t i = 0; i < threads.size(); ++i) {
    policies[i].store(-1);
    statuses[i] = threads[i].start(
        "tolerant" + std::to_string(i), config, monotonic_ns(),
        [&policies, i](const CycleInfo&) { policies[i].store(sched_getscheduler(0)); });
  }
  for (std::size_t i = 0; i < threads.size(); ++i) {
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (policies[i].load() == -1 && std::chrono::steady_clock::now() < give_up) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    threads[i].request_stop();
    threads[i].join();
  }
  const std::string warnings = capture2.finish();
  for (std::size_t i = 0; i < threads.size(); ++i) {
    CHILD_CHECK(!statuses[i].fifo);
    CHILD_CHECK(statuses[i].message.find("SCHED_FIFO priority 80 refused") != std::string::npos);
    CHILD_CHECK(policies[i].load() == SCHED_OTHER);
  }
  if (warnings != kExpectedWarning) {
    std::fprintf(stderr, "CHILD-FAIL: stderr was:\n%s", warnings.c_str());
    return 1;
  }
  return 0;
}

TEST(RtSettingsDeathTest, RefusedFifoFallsBackAndWarnsOncePerProcess) {
  if (exit_code_in_child([] {
        drop_rt_privileges();
        return probe_fifo(80) ? 1 : 0;
      }) != 0) {
    GTEST_SKIP() << "SCHED_FIFO still granted after dropping CAP_SYS_NICE and RLIMIT_RTPRIO";
  }
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(_exit(refused_fifo_checks()), testing::ExitedWithCode(0), "");
}

std::uint64_t locked_kib() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmLck:", 0) == 0) {
      return std::stoull(line.substr(6));
    }
  }
  return 0;
}

int memory_lock_checks() {
  CHILD_CHECK(locked_kib() == 0);
  RtConfig config = test_config();
  config.lock_memory = true;
  config.prefault_stack_bytes = std::size_t{1} << 30;  // far beyond the stack: clamped
  config.require_rt = true;                            // no FIFO warning on stderr
  RtSetupStatus s;
  std::thread([&] { s = apply_rt_settings(config); }).join();
  CHILD_CHECK(s.memory_locked == (locked_kib() > 0));
  if (!s.memory_locked) {
    CHILD_CHECK(s.message.find("mlockall") != std::string::npos);
  }
  // Once per process: a second thread reports the same outcome.
  RtSetupStatus again;
  std::thread([&] { again = apply_rt_settings(config); }).join();
  CHILD_CHECK(again.memory_locked == s.memory_locked);
  return 0;
}

TEST(RtSettingsDeathTest, MemoryLockIsReportedTruthfully) {
  if (!telemand::test::AllocGuard::kActive) {
    // sanitizer_common intercepts mlockall as a successful no-op (shadow memory must not lock).
    GTEST_SKIP() << "sanitizer build: mlockall is a no-op";
  }
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(_exit(memory_lock_checks()), testing::ExitedWithCode(0), "");
}

}  // namespace

// ---- device-clocked cycles (backend ABI 2.1 wait_arm; periodic.hpp start_device_clocked) ----

namespace device_clocked {

using telemand::rt::DeviceWait;

void sleep_until(std::uint64_t t_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t_ns / 1'000'000'000ull);
  ts.tv_nsec = static_cast<long>(t_ns % 1'000'000'000ull);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

// What the scripted device answers at its i-th wait.
DeviceWait script(int i) {
  if (i < 10) return DeviceWait::kReady;     // streaming
  if (i < 16) return DeviceWait::kTimeout;   // silent: the watchdog fires at 10, timer cycles after
  if (i == 16) return DeviceWait::kFault;    // stopped: answers at once
  return DeviceWait::kReady;                 // streaming again
}

}  // namespace device_clocked

TEST(PeriodicThread, DeviceClockedCyclesRunOnStatesAndTheWatchdogTakesOver) {
  using device_clocked::script;
  using telemand::rt::DeviceWait;
  constexpr int kN = 24;
  constexpr std::uint64_t kWatchdog = 5 * kPeriod;
  std::array<std::uint64_t, kN + 8> wait_deadline{};
  std::array<std::uint64_t, kN + 8> ready{};
  std::array<Record, kN> rec{};
  std::atomic<int> waits{0}, n{0};
  PeriodicThread thread;
  const std::uint64_t epoch = monotonic_ns() + 5 * kPeriod;
  std::uint64_t last_ready = epoch;
  thread.start_device_clocked(
      "test_device", test_config(), epoch, kWatchdog,
      [&](std::uint64_t deadline_ns, std::uint64_t& ready_ns) {
        const int i = waits.load(std::memory_order_relaxed);
        const auto k = static_cast<std::size_t>(std::min(i, kN + 7));
        wait_deadline[k] = deadline_ns;
        waits.store(i + 1, std::memory_order_release);
        const DeviceWait r = script(i);
        if (r == DeviceWait::kReady) {  // a state every period of the device's own clock
          last_ready += kPeriod;
          device_clocked::sleep_until(last_ready);
          ready_ns = ready[k] = last_ready;
        } else if (r == DeviceWait::kTimeout) {
          device_clocked::sleep_until(deadline_ns);
        }
        return r;
      },
      [&](const CycleInfo& info) {
        const int i = n.load(std::memory_order_relaxed);
        if (i < kN) {
          rec[static_cast<std::size_t>(i)] = {info, thread.stats().overruns.load(), monotonic_ns()};
          n.store(i + 1, std::memory_order_release);
        }
      });
  ASSERT_TRUE(wait_for(n, kN));
  thread.request_stop();
  thread.join();

  // The first wait's deadline: the start plus the watchdog.
  EXPECT_EQ(wait_deadline[0], epoch + kWatchdog);
  for (int i = 0; i < kN; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const CycleInfo& c = rec[k].info;
    EXPECT_EQ(c.cycle, static_cast<std::uint64_t>(i));
    EXPECT_EQ(c.period_ns, kPeriod);
    EXPECT_GE(c.now_ns, c.deadline_ns) << i;
    EXPECT_EQ(c.wake_latency_ns, c.now_ns - c.deadline_ns) << i;
    const DeviceWait r = script(i);
    EXPECT_EQ(c.device_clocked, r == DeviceWait::kReady) << i;
    // Only the first pass without a state after states is the watchdog firing.
    EXPECT_EQ(c.device_timeout, i == 10) << i;
    if (r == DeviceWait::kReady) {
      EXPECT_EQ(c.deadline_ns, ready[k]) << i;  // the state's ready time is the cycle's reference
      // While states arrive, each wait may last until the last state + the watchdog.
      if (i > 0 && script(i - 1) == DeviceWait::kReady) {
        EXPECT_EQ(wait_deadline[k], ready[k - 1] + kWatchdog) << i;
      }
    } else {
      EXPECT_EQ(c.deadline_ns, wait_deadline[k]) << i;
    }
  }
  // The watchdog: the silent device's first wait ends at the last state + the watchdog; then the
  // timer clocks: deadlines advance by whole periods (more than one only when a late cycle was
  // counted as an overrun).
  EXPECT_EQ(wait_deadline[10], ready[9] + kWatchdog);
  for (int i = 11; i <= 17; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const std::uint64_t step = wait_deadline[k] - wait_deadline[k - 1];
    EXPECT_GT(step, 0u) << i;
    EXPECT_EQ(step % kPeriod, 0u) << i;
  }
  // A stopped device answers at once: the thread slept to the timer deadline instead of spinning.
  EXPECT_GE(rec[16].info.now_ns, wait_deadline[16]);
  EXPECT_EQ(thread.stats().cycles.load() >= static_cast<std::uint64_t>(kN), true);
}

TEST(PeriodicThread, DeviceClockedRejectsAWatchdogNotAboveThePeriod) {
  PeriodicThread thread;
  const auto wait = [](std::uint64_t, std::uint64_t&) { return telemand::rt::DeviceWait::kTimeout; };
  EXPECT_THROW(thread.start_device_clocked("t", test_config(), monotonic_ns(), kPeriod, wait, [](const CycleInfo&) {}),
               std::invalid_argument);
  EXPECT_THROW(thread.start_device_clocked("t", test_config(), monotonic_ns(), 2 * kPeriod, nullptr,
                                           [](const CycleInfo&) {}),
               std::invalid_argument);
  EXPECT_FALSE(thread.running());
}
