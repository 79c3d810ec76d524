// Allocation count of the two full controllers (docs/control.md): 10,000 cycles of the scripted
// workout of tests/common/controller_workout.hpp, every branch of the cycle code reached (the
// coverage counters prove it), zero heap allocations and frees counted on the cycle thread. The
// same workout runs under RealtimeSanitizer in rtsan_cycles (case controllers_workout).
#include <gtest/gtest.h>

#include <string>

#include "common/alloc_guard.hpp"
#include "common/controller_workout.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

using telemand::test::AllocGuard;
using telemand::test::ControllerWorkout;

TEST(ControllersAlloc, TenThousandCyclesOfEveryTermAllocateNothing) {
  if (!AllocGuard::kActive) GTEST_SKIP() << "allocation guard inactive under sanitizers";
  ControllerWorkout w(TELEMAND_SOURCE_DIR);
  std::uint64_t allocations = 0, frees = 0;
  {
    AllocGuard guard;
    for (int i = 0; i < ControllerWorkout::kCycles; ++i) w.step(i);
    allocations = guard.allocations();
    frees = guard.deallocations();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(frees, 0u);

  // The workout did what it claims: each counter is a number of cycles out of 10,000.
  const auto& c = w.coverage();
  std::printf("coverage (cycles of 10000): beta<0.5 %d, alpha<1 %d, tau_lo %d, ik %d, tau_la %d, tau_diff %d, "
              "stale %d | avatar tracking %d, initialising %d, holding %d, stopped %d\n",
              c.operator_beta_below_half, c.operator_alpha_below_one, c.operator_limit_torque, c.operator_ik_run,
              c.operator_model_torque, c.operator_diff_torque, c.operator_stale, c.avatar_tracking,
              c.avatar_initialising, c.avatar_holding, c.avatar_stopped);
  std::printf("avatar safety stop at cycle %d: %s\n", w.first_stop_cycle(), w.first_stop_reason());
  EXPECT_GT(c.operator_beta_below_half, 0);
  EXPECT_GT(c.operator_alpha_below_one, 0);
  EXPECT_GT(c.operator_limit_torque, 0);
  EXPECT_GT(c.operator_ik_run, 9000);  // every cycle with avatar joints received
  EXPECT_GT(c.operator_model_torque, 0);
  EXPECT_GT(c.operator_diff_torque, 0);
  // Feedback missing 5.0-5.5 s with a 100 ms timeout: stale for about 400 cycles.
  EXPECT_NEAR(c.operator_stale, 400, 5);
  // The avatar's timeline from the script: initialising 0-2.0 s (3 s fade, cut short by the stop),
  // stopped 2.0-2.6 s (150 N > 80 N at 2.0 s, acknowledged at 2.6 s), one holding cycle, the
  // fade 2.601-5.601 s, tracking until the commands stop at 7.0 s, holding from 7.1 s (100 ms
  // timeout) to 7.4 s, then the fade again until the end.
  EXPECT_EQ(w.first_stop_cycle(), 2000);
  EXPECT_NE(std::string(w.first_stop_reason()).find("hand force 150.00 N"), std::string::npos);
  EXPECT_NEAR(c.avatar_stopped, 600, 2);
  EXPECT_NEAR(c.avatar_holding, 301, 2);
  EXPECT_NEAR(c.avatar_tracking, 1499, 3);
  EXPECT_NEAR(c.avatar_initialising, 2000 + 3000 + 2600, 3);
  EXPECT_TRUE(w.operator_out().tau_Nm.allFinite());
  EXPECT_TRUE(w.avatar_out().tau_Nm.allFinite());
}
