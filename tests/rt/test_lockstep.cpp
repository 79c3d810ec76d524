// LockstepClock: steps run in registration order, all at the same simulated time, and time
// advances by exactly one period per step(); no wall clock touches simulated time.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "common/alloc_guard.hpp"
#include "telemand/rt/periodic.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

namespace {

using telemand::rt::CycleInfo;
using telemand::rt::LockstepClock;

struct Call {
  int step;
  CycleInfo info;
};

TEST(LockstepClock, RunsStepsInOrderAtTheSameTime) {
  constexpr std::uint64_t kPeriod = 1'000'000;
  constexpr std::uint64_t kStart = 5'000'000'000;
  constexpr int kCycles = 10;
  std::vector<Call> calls;
  calls.reserve(3 * kCycles);
  LockstepClock clock(kPeriod, kStart);
  for (int s = 0; s < 3; ++s) {
    clock.add("step" + std::to_string(s),
              [&calls, s](const CycleInfo& info) { calls.push_back({s, info}); });
  }
  ASSERT_EQ(clock.size(), 3u);
  for (int k = 0; k < kCycles; ++k) {
    clock.step();
  }
  ASSERT_EQ(calls.size(), 3u * kCycles);
  for (int k = 0; k < kCycles; ++k) {
    for (int s = 0; s < 3; ++s) {
      const Call& c = calls[static_cast<std::size_t>(3 * k + s)];
      EXPECT_EQ(c.step, s);
      EXPECT_EQ(c.info.cycle, static_cast<std::uint64_t>(k));
      EXPECT_EQ(c.info.deadline_ns, kStart + static_cast<std::uint64_t>(k) * kPeriod);
      EXPECT_EQ(c.info.now_ns, c.info.deadline_ns);
      EXPECT_EQ(c.info.wake_latency_ns, 0u);
      EXPECT_EQ(c.info.period_ns, kPeriod);
    }
  }
  EXPECT_EQ(clock.cycle(), static_cast<std::uint64_t>(kCycles));
  EXPECT_EQ(clock.now_ns(), kStart + kCycles * kPeriod);
  for (std::size_t s = 0; s < 3; ++s) {
    EXPECT_EQ(clock.stats(s).compute.count(), static_cast<std::uint64_t>(kCycles));
    EXPECT_EQ(clock.stats(s).cycles.load(), static_cast<std::uint64_t>(kCycles));
    EXPECT_EQ(clock.stats(s).overruns.load(), 0u);
    EXPECT_EQ(clock.stats(s).wake_latency.count(), 0u);
  }
}

TEST(LockstepClock, TimeIsExactOverLongRuns) {
  // 1 h of simulated 1 kHz in ns: a float accumulator would drift, an integer one cannot.
  constexpr std::uint64_t kPeriod = 1'000'000;
  LockstepClock clock(kPeriod);
  std::uint64_t last_now = 0;
  clock.add("probe", [&last_now](const CycleInfo& info) { last_now = info.now_ns; });
  clock.run(3'600'000);
  EXPECT_EQ(clock.cycle(), 3'600'000u);
  EXPECT_EQ(clock.now_ns(), 3'600'000'000'000u);
  EXPECT_EQ(last_now, 3'600'000'000'000u - kPeriod);
}

TEST(LockstepClock, StopFlagEndsTheRunBeforeTheNextPeriod) {
  std::atomic<bool> stop{false};
  LockstepClock clock(2'000'000);
  int second_step_calls = 0;
  clock.add("first", [&stop](const CycleInfo& info) {
    if (info.cycle == 5) {
      stop.store(true, std::memory_order_release);
    }
  });
  clock.add("second", [&second_step_calls](const CycleInfo&) { ++second_step_calls; });
  clock.run(100, 0.0, &stop);
  // The flag is read before each period: period 5 completes (all steps), 6 never starts.
  EXPECT_EQ(clock.cycle(), 6u);
  EXPECT_EQ(second_step_calls, 6);
  EXPECT_EQ(clock.now_ns(), 12'000'000u);
}

TEST(LockstepClock, PacedRunIsNeverFasterThanTheSpeedFactor) {
  // 40 periods of 1 ms at 8x real time: the sleeps are absolute, so at least 39 ms / 8 of
  // real time must pass. (A lower bound only; the VM may be arbitrarily slower.)
  LockstepClock clock(1'000'000);
  std::array<std::uint64_t, 40> sim_times{};
  clock.add("probe", [&sim_times](const CycleInfo& info) {
    sim_times[info.cycle] = info.now_ns;
  });
  const std::uint64_t t0 = telemand::rt::monotonic_ns();
  clock.run(40, 8.0);
  const std::uint64_t elapsed = telemand::rt::monotonic_ns() - t0;
  EXPECT_GE(elapsed, 39u * 1'000'000u / 8u);
  for (std::size_t k = 0; k < sim_times.size(); ++k) {
    EXPECT_EQ(sim_times[k], k * 1'000'000u);  // simulated time is unaffected by pacing
  }
}

TEST(LockstepClock, StepDoesNotAllocate) {
  if (!telemand::test::AllocGuard::kActive) {
    GTEST_SKIP() << "sanitizer build: the allocation guard counts nothing";
  }
  LockstepClock clock(1'000'000);
  std::uint64_t sum = 0;
  clock.add("a", [&sum](const CycleInfo& info) { sum += info.cycle; });
  clock.add("b", [&sum](const CycleInfo& info) { sum += info.now_ns; });
  clock.step();
  telemand::test::AllocGuard guard;
  for (int i = 0; i < 1000; ++i) {
    clock.step();
  }
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_GT(sum, 0u);
}

TEST(LockstepClock, RejectsBadSetup) {
  EXPECT_THROW(LockstepClock(0), std::invalid_argument);
  LockstepClock clock;
  EXPECT_THROW(clock.add("empty", telemand::rt::CycleFn{}), std::invalid_argument);
}

}  // namespace
