// The robot side's exchange rules (docs/robot_udp.md "Exchange rules") with synthetic times:
// every expected count below is worked out by hand from the rules, tick by tick.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>

#include "telemand/robot_udp/exchange.hpp"

namespace {

using namespace telemand::robot_udp;
constexpr std::uint64_t kMs = 1'000'000;

Command cmd(std::uint64_t seq, double tau0) {
  Command c;
  c.seq = seq;
  c.presence = kHasArm;
  c.n_joints = 7;
  c.tau_Nm[0] = tau0;
  return c;
}

TEST(RobotExchange, TickKSendsStateKAndATimelyCommandIsTaken) {
  Exchange ex;
  TickResult r = ex.tick(0);  // tick 0 at t = 0 ms
  EXPECT_EQ(r.seq, 0u);
  EXPECT_FALSE(r.evaluated);
  EXPECT_EQ(r.apply->tau_Nm[0], 0.0);  // nothing taken yet: zero torque
  EXPECT_EQ(ex.on_command(cmd(0, 1.5), 400'000), CommandVerdict::kPending);  // at 0.4 ms
  r = ex.tick(1 * kMs);
  EXPECT_EQ(r.seq, 1u);
  EXPECT_TRUE(r.taken);
  EXPECT_EQ(r.apply->tau_Nm[0], 1.5);
  EXPECT_EQ(ex.counters().ticks, 2u);
  EXPECT_EQ(ex.counters().taken, 1u);
  EXPECT_EQ(ex.counters().missed, 0u);
}

TEST(RobotExchange, ACommandArrivingAtTheNextTickIsLateAndTheLastTorqueIsReused) {
  Exchange ex;
  ex.tick(0);
  ex.on_command(cmd(0, 2.0), 500'000);
  ex.tick(1 * kMs);  // takes 2.0
  // The answer to state 1 arrives at exactly t_2 = 2 ms: not before the tick, so late.
  EXPECT_EQ(ex.on_command(cmd(1, 3.0), 2 * kMs), CommandVerdict::kPending);
  const TickResult r = ex.tick(2 * kMs);
  EXPECT_TRUE(r.missed);
  EXPECT_EQ(r.apply->tau_Nm[0], 2.0);  // reused
  // The same answer arriving after tick 2 was processed: it answers state 1 < 2, late.
  Exchange ex2;
  ex2.tick(0);
  ex2.on_command(cmd(0, 2.0), 100);
  ex2.tick(kMs);
  ex2.tick(2 * kMs);  // miss
  EXPECT_EQ(ex2.on_command(cmd(1, 3.0), 2 * kMs + 10), CommandVerdict::kLate);
  EXPECT_EQ(ex.counters().late, 1u);
  EXPECT_EQ(ex2.counters().late, 1u);
  EXPECT_EQ(ex.counters().missed, 1u);
  EXPECT_EQ(ex2.counters().missed, 1u);
}

TEST(RobotExchange, StaleDuplicateAndFutureCommandsAreDropped) {
  Exchange ex;
  EXPECT_EQ(ex.on_command(cmd(0, 1.0), 0), CommandVerdict::kFuture);  // no state sent yet
  ex.tick(0);
  ex.tick(kMs);
  ex.tick(2 * kMs);  // state 2 is current
  EXPECT_EQ(ex.on_command(cmd(3, 1.0), 2 * kMs + 1), CommandVerdict::kFuture);
  EXPECT_EQ(ex.on_command(cmd(2, 1.0), 2 * kMs + 2), CommandVerdict::kPending);
  EXPECT_EQ(ex.on_command(cmd(2, 9.0), 2 * kMs + 3), CommandVerdict::kStale);  // duplicate
  EXPECT_EQ(ex.on_command(cmd(1, 9.0), 2 * kMs + 4), CommandVerdict::kStale);  // older than answered
  const TickResult r = ex.tick(3 * kMs);
  EXPECT_TRUE(r.taken);
  EXPECT_EQ(r.apply->tau_Nm[0], 1.0);  // the first, not the duplicate
  EXPECT_EQ(ex.counters().stale, 2u);
  EXPECT_EQ(ex.counters().future, 2u);
}

// The host answers ticks 0..9, stops answering for 20 ticks (the threshold), the robot stops;
// commands while stopped are dropped; recover clears it and counting starts with the next command.
TEST(RobotExchange, TwentyConsecutiveMissesStopUntilRecover) {
  Exchange ex(20);
  std::uint64_t t = 0;
  TickResult r;
  // Ticks 0..10, a command answering states 0..9 each 0.3 ms after its tick.
  for (std::uint64_t k = 0; k <= 10; ++k, t += kMs) {
    r = ex.tick(t);
    ASSERT_EQ(r.seq, k);
    if (k < 10) ex.on_command(cmd(k, 1.0 + static_cast<double>(k)), t + 300'000);
  }
  // Tick 0: not counted (no command yet); ticks 1..10 took commands 0..9: taken 10.
  EXPECT_EQ(ex.counters().taken, 10u);
  EXPECT_EQ(ex.counters().missed, 0u);
  // Ticks 11..29: misses 1..19 (states 10..28 unanswered): still running, torque 10.0 reused.
  for (std::uint64_t k = 11; k <= 29; ++k, t += kMs) {
    r = ex.tick(t);
    EXPECT_TRUE(r.missed);
    EXPECT_FALSE(ex.stopped()) << "tick " << k;
    EXPECT_EQ(r.apply->tau_Nm[0], 10.0);
  }
  // Tick 30: the 20th consecutive miss stops the arm: zero torque.
  r = ex.tick(t);
  t += kMs;
  EXPECT_TRUE(r.stopped_now);
  EXPECT_TRUE(ex.stopped());
  EXPECT_EQ(r.apply->tau_Nm[0], 0.0);
  EXPECT_EQ(std::string(ex.reason()), "communication_constraints_violation: 20 consecutive commands missed");
  EXPECT_EQ(ex.counters().missed, 20u);
  EXPECT_EQ(ex.counters().longest_miss_run, 20u);
  EXPECT_EQ(ex.counters().stops, 1u);
  // success rate 10 / 30; recent: the last 30 counted ticks (window not full) -> same.
  EXPECT_DOUBLE_EQ(ex.success_rate(), 10.0 / 30.0);
  EXPECT_DOUBLE_EQ(ex.recent_success_rate(), 10.0 / 30.0);
  // Ticks 31..34 while stopped: a command answering state 31 is dropped; nothing counted.
  for (std::uint64_t k = 31; k <= 34; ++k, t += kMs) {
    r = ex.tick(t);
    EXPECT_EQ(r.seq, k);
    EXPECT_EQ(r.apply->tau_Nm[0], 0.0);
    if (k == 31) {
      EXPECT_EQ(ex.on_command(cmd(31, 5.0), t + 1000), CommandVerdict::kStopped);
    }
  }
  EXPECT_EQ(ex.counters().stopped_ticks, 4u);
  EXPECT_EQ(ex.counters().taken + ex.counters().missed, 30u);
  // RECOVER, then the host answers state 34 and on: counting restarts with the first taken one.
  EXPECT_TRUE(ex.recover());
  EXPECT_FALSE(ex.stopped());
  EXPECT_STREQ(ex.reason(), "");
  EXPECT_FALSE(ex.recover());  // not stopped: nothing to clear
  ex.on_command(cmd(34, 7.0), t - kMs + 500'000);
  r = ex.tick(t);  // tick 35 takes it
  t += kMs;
  EXPECT_TRUE(r.taken);
  EXPECT_EQ(r.apply->tau_Nm[0], 7.0);
  EXPECT_EQ(ex.counters().taken, 11u);
  EXPECT_EQ(ex.counters().recovers, 1u);
  EXPECT_EQ(ex.counters().ticks, 36u);
  // Ticks 1..35 counted from the first command (tick 1): taken 11 + missed 20 + stopped 4 = 35.
  EXPECT_EQ(ex.counters().first_command_tick, 1);
  EXPECT_EQ(ex.counters().idle_ticks_after_recover, 0u);
  // After a second recover, two ticks without a command are idle, not missed.
  ex.recover();
  ex.tick(t);
  ex.tick(t + kMs);
  EXPECT_EQ(ex.counters().idle_ticks_after_recover, 2u);
  EXPECT_EQ(ex.counters().missed, 20u);
}

TEST(RobotExchange, RecoverBeforeAnyCommandDoesNotCountMisses) {
  Exchange ex(3);
  for (std::uint64_t k = 0; k < 50; ++k) ex.tick(k * kMs);  // the host never answers
  EXPECT_EQ(ex.counters().missed, 0u);
  EXPECT_FALSE(ex.stopped());
  EXPECT_EQ(ex.counters().ticks, 50u);
  EXPECT_EQ(ex.counters().first_command_tick, -1);
}

// Recent success rate over the last 100 counted ticks: 150 counted ticks, the first 50 missed
// in runs of 2 (never 3 in a row with max 3), the last 100 all taken -> recent 1.0, overall 125/150.
TEST(RobotExchange, RecentSuccessRateIsOverTheLast100CountedTicks) {
  Exchange ex(3);
  std::uint64_t t = 0;
  ex.tick(t);
  ex.on_command(cmd(0, 1.0), t + 1);  // answered: tick 1 takes it
  // Ticks 1..150: tick k settles state k-1. Pattern over ticks 1..75: answer state k-1 only when
  // (k % 3) == 1, so ticks with k % 3 == 2 or 0 miss: 2 misses then 1 taken.
  std::uint64_t taken = 0, missed = 0;
  for (std::uint64_t k = 1; k <= 150; ++k) {
    t += kMs;
    const TickResult r = ex.tick(t);
    taken += r.taken;
    missed += r.missed;
    const std::uint64_t next = k + 1;  // the tick that settles state k
    const bool answer = next > 75 || next % 3 == 1;
    if (answer) ex.on_command(cmd(k, 1.0), t + 200'000);
  }
  // Ticks 1..75: k % 3 == 1 taken (k = 1, 4, ..., 73: 25), the other 50 missed;
  // ticks 76..150 all taken (75): taken 100, missed 50.
  EXPECT_EQ(taken, 100u);
  EXPECT_EQ(missed, 50u);
  EXPECT_EQ(ex.counters().taken, 100u);
  EXPECT_EQ(ex.counters().missed, 50u);
  EXPECT_EQ(ex.counters().longest_miss_run, 2u);
  EXPECT_EQ(ex.counters().stops, 0u);
  EXPECT_DOUBLE_EQ(ex.success_rate(), 100.0 / 150.0);
  // The last 100 counted ticks are 51..150: ticks 51..75 (25 ticks: k%3==1 at 52,55,...,73 -> 8
  // taken, 17 missed) and 76..150 (75 taken): 83 / 100.
  EXPECT_DOUBLE_EQ(ex.recent_success_rate(), 0.83);
  const RobotCounters w = ex.wire_counters();
  EXPECT_EQ(w.ticks, 151u);
  EXPECT_DOUBLE_EQ(w.recent_success_rate, 0.83);
}

}  // namespace
