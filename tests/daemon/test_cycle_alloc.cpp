// The 1 kHz arm cycle allocates nothing: ArmCycle::cycle (backend reads/writes, wrench correction,
// controller, ring exchange, ArmSample) of all four arms under the allocation-counting guard, for
// 10,000 cycles of the reach/press scenario with the ODE backend. The simulation step runs outside
// the guard (it is the plant, not the controller).
#include <gtest/gtest.h>

#include <algorithm>

#include "common/alloc_guard.hpp"
#include "common/arm_tasks_fixture.hpp"
#include "common/fault_workout.hpp"
#include "telemand/daemon/avatar_arm.hpp"
#include "telemand/daemon/operator_arm.hpp"
#include "telemand/shm/events.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

using namespace telemand;

namespace {
// The warnings and errors still in the events ring, for a failure message.
std::string warnings(const test::ArmTasksFixture& f) {
  shm::RingReader<shm::Event> r(f.segment->ring("events"), true);
  std::string out;
  shm::Event e{};
  while (r.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) {
    if (e.severity != static_cast<std::uint32_t>(shm::EventSeverity::kInfo)) {
      out += std::string(shm::arm_name(static_cast<shm::ArmId>(e.arm))) + ": " + e.text + "\n";
    }
  }
  return out;
}
}  // namespace

TEST(CycleAlloc, FourArmCyclesAllocateNothing) {
  if (!test::AllocGuard::kActive) GTEST_SKIP() << "allocation guard inactive under sanitizers";
  test::ArmTasksFixture f(TELEMAND_SOURCE_DIR, TELEMAND_PLUGIN_DIR, "test_alloc");
  std::uint64_t allocations = 0, frees = 0;
  const std::uint64_t period = 1'000'000;
  for (std::uint64_t k = 0; k < 10'000; ++k) {
    const rt::CycleInfo ci{k, k * period, k * period, 0, period};
    {
      test::AllocGuard guard;
      for (auto& t : f.tasks) t->cycle(ci);
      allocations += guard.allocations();
      frees += guard.deallocations();
    }
    ASSERT_NE(f.backend->step((k + 1) * period, period), TM_FAULT);
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(frees, 0u);
  // The cycles did real work: the avatar arms went through initialisation into tracking.
  EXPECT_EQ(f.tasks[2]->state(), shm::ArmState::kTracking) << warnings(f);
  EXPECT_EQ(f.tasks[3]->state(), shm::ArmState::kTracking) << warnings(f);
}

// The passivity layer on (docs/control.md "Passivity") with the link emulation's 30 ms each way:
// the observers, the controllers (they act: some damping or admittance is published), the goal
// offset and the energies in the records allocate nothing.
TEST(CycleAlloc, PassivityAt30MsAllocatesNothing) {
  if (!test::AllocGuard::kActive) GTEST_SKIP() << "allocation guard inactive under sanitizers";
  daemon::EmulationConfig e30;
  e30.command.delay_ms = e30.feedback.delay_ms = 30.0;
  test::ArmTasksFixture f(TELEMAND_SOURCE_DIR, TELEMAND_PLUGIN_DIR, "test_alloc_pc", "", e30, true);
  shm::RingReader<shm::ArmSample> samples[2] = {
      shm::RingReader<shm::ArmSample>(f.segment->ring("sample.operator_left")),
      shm::RingReader<shm::ArmSample>(f.segment->ring("sample.avatar_left"))};
  std::uint64_t allocations = 0, frees = 0;
  double gain_max[2] = {0.0, 0.0}, remote_max[2] = {0.0, 0.0};
  const std::uint64_t period = 1'000'000;
  for (std::uint64_t k = 0; k < 10'000; ++k) {
    const rt::CycleInfo ci{k, k * period, k * period, 0, period};
    {
      test::AllocGuard guard;
      for (auto& t : f.tasks) t->cycle(ci);
      allocations += guard.allocations();
      frees += guard.deallocations();
    }
    for (int i = 0; i < 2; ++i) {
      shm::ArmSample s{};
      if (samples[i].read_latest(s)) {
        gain_max[i] = std::max({gain_max[i], s.passivity_damping[0], s.passivity_damping[1]});
        remote_max[i] = std::max(remote_max[i], s.energy_remote_in_J[0] + s.energy_remote_out_J[0]);
      }
    }
    ASSERT_NE(f.backend->step((k + 1) * period, period), TM_FAULT);
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(frees, 0u);
  EXPECT_EQ(f.tasks[2]->state(), shm::ArmState::kTracking) << warnings(f);
  // The energies crossed in the records, and at least one side's controller acted.
  EXPECT_GT(remote_max[0], 0.0);
  EXPECT_GT(remote_max[1], 0.0);
  EXPECT_GT(gain_max[0] + gain_max[1], 0.0);
}

// The fault paths (tests/common/fault_workout.hpp): boundary checks failing, latched faults with
// their torque ramp, partner records, slot reports, acknowledgement and re-engagement.
// The same with the link emulation on both directions, every impairment at once (config
// `emulation`): the release queues are allocated at setup, push and pop allocate nothing.
TEST(CycleAlloc, LinkEmulationAllocatesNothing) {
  if (!test::AllocGuard::kActive) GTEST_SKIP() << "allocation guard inactive under sanitizers";
  daemon::EmulationConfig e;
  e.seed = 3;
  for (rt::LinkParams* p : {&e.command, &e.feedback}) {
    p->delay_ms = 30;
    p->jitter_ms = 10;
    p->loss = 0.05;
    p->reorder = 0.05;
    p->duplicate = 0.05;
    p->burst_mean_ms = 100;
    p->burst_fraction = 0.02;
    p->outlier_probability = 0.002;
    p->outlier_max_ms = 500;
  }
  test::ArmTasksFixture f(TELEMAND_SOURCE_DIR, TELEMAND_PLUGIN_DIR, "test_alloc_emu", "", e);
  std::uint64_t allocations = 0, frees = 0;
  const std::uint64_t period = 1'000'000;
  for (std::uint64_t k = 0; k < 10'000; ++k) {
    const rt::CycleInfo ci{k, k * period, k * period, 0, period};
    {
      test::AllocGuard guard;
      for (auto& t : f.tasks) t->cycle(ci);
      allocations += guard.allocations();
      frees += guard.deallocations();
    }
    ASSERT_NE(f.backend->step((k + 1) * period, period), TM_FAULT);
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(frees, 0u);
  // The emulation ran: records went through it and some were lost, reordered, delivered (jitter
  // with the order kept releases records in bunches, of which the receiver takes the newest: about
  // a quarter of the cycles get a new one; outliers up to 500 ms make the avatar hold and fade in
  // again, so its state is not asserted here).
  const rt::LinkCounts& c = f.tasks[2]->avatar_arm()->command_link().counts();
  EXPECT_GT(c.arrived, 9000u);
  EXPECT_GT(c.lost, 0u);
  EXPECT_GT(c.reordered, 0u);
  EXPECT_GT(c.delivered, 1000u);
  EXPECT_GT(f.tasks[0]->operator_arm()->feedback_link().counts().delivered, 1000u);
  EXPECT_NE(f.tasks[2]->state(), shm::ArmState::kFault) << warnings(f);
}

TEST(CycleAlloc, FaultPathsAllocateNothing) {
  test::ArmTasksFixture f(TELEMAND_SOURCE_DIR, TELEMAND_PLUGIN_DIR, "test_alloc_faults", test::kFaultWorkout);
  f.board.policy = daemon::FaultPolicy::kSide;  // the policy hold's paths too
  std::uint64_t allocations = 0, frees = 0, fault_cycles = 0, ft_hold_cycles = 0, policy_cycles = 0;
  const std::uint64_t period = 1'000'000;
  for (std::uint64_t k = 0; k < test::kFaultWorkoutCycles; ++k) {
    const rt::CycleInfo ci{k, k * period, k * period, 0, period};
    {
      test::AllocGuard guard;
      if (k == test::kFaultWorkoutAckCycle) {
        for (auto& t : f.tasks) t->acknowledge();
      }
      for (auto& t : f.tasks) t->cycle(ci);
      allocations += guard.allocations();
      frees += guard.deallocations();
    }
    for (auto& t : f.tasks) {
      fault_cycles += t->state() == shm::ArmState::kFault ? 1 : 0;
      ft_hold_cycles += t->ft_hold() ? 1 : 0;
      policy_cycles += t->policy_hold() ? 1 : 0;
    }
    ASSERT_NE(f.backend->step((k + 1) * period, period), TM_FAULT);
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(frees, 0u);

  // operator_left's F/T hold from its first NaN reading, cycle 4600, until the ack clears it inside
  // cycle 6000 (counted after each cycle): 4600..5999, 1400 cycles.
  EXPECT_EQ(ft_hold_cycles, 1400u);
  EXPECT_GT(policy_cycles, 0u) << "the policy hold ran";
  // Worked out from the script: in fault from the first bad cycle through the ack cycle 6000
  // (the arm leaves it at the next): avatar_left 4000..6000, operator_right 4200..6000,
  // avatar_right 5700..6000 (stale after 200 cycles): 2001 + 1801 + 301 cycles.
  EXPECT_EQ(fault_cycles, 2001u + 1801u + 301u);
  for (auto& t : f.tasks)
    EXPECT_EQ(t->state(), shm::ArmState::kTracking) << shm::arm_name(t->id()) << "\n" << warnings(f);
}

// A device call over devices.call_budget_ms (here a budget no call can meet: 1 ns): the arm's read
// latches its fault, the wrist sensor's read the F/T hold; the text is formatted in the cycle.
TEST(CycleAlloc, SlowCallPathAllocatesNothing) {
  test::ArmTasksFixture f(TELEMAND_SOURCE_DIR, TELEMAND_PLUGIN_DIR, "test_alloc_slow");
  daemon::DeviceLimits lim = f.cfg.devices;
  lim.call_budget_ms = 1e-6;
  f.tasks[2]->configure_devices(lim, 0.2);
  std::uint64_t allocations = 0;
  const std::uint64_t period = 1'000'000;
  for (std::uint64_t k = 0; k < 300; ++k) {
    const rt::CycleInfo ci{k, k * period, k * period, 0, period};
    {
      test::AllocGuard guard;
      for (auto& t : f.tasks) t->cycle(ci);
      allocations += guard.allocations() + guard.deallocations();
    }
    ASSERT_NE(f.backend->step((k + 1) * period, period), TM_FAULT);
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_TRUE(f.tasks[2]->fault_latched());
  EXPECT_TRUE(f.tasks[2]->ft_hold());
  EXPECT_EQ(f.tasks[2]->faulted_slots(), TM_SLOT_BIT(TM_SLOT_ARM) | TM_SLOT_BIT(TM_SLOT_FT_SENSOR));
  EXPECT_FALSE(f.tasks[3]->fault_latched()) << "the other arms are not touched";
}

// Deadline misses (docs/ARCHITECTURE.md "The cycle's stages"): every cycle of every arm starts 2 ms
// after its deadline with a 1 ms period, so each is a miss whatever its own time (its write ends
// at now + its duration >= now > deadline + period); the stage stamps, the miss count and the
// rate-limited event (one per 1000 cycles of run clock: cycles 0, 1000, 2000, its text formatted
// in the cycle) allocate nothing.
TEST(CycleAlloc, DeadlineMissPathAllocatesNothing) {
  test::ArmTasksFixture f(TELEMAND_SOURCE_DIR, TELEMAND_PLUGIN_DIR, "test_alloc_miss");
  for (auto& t : f.tasks) t->set_deadline_check(true);
  shm::RingReader<shm::Event> events(f.segment->ring("events"));
  std::uint64_t allocations = 0;
  const std::uint64_t period = 1'000'000, late = 2'000'000, base = 10'000'000;
  constexpr std::uint64_t kCycles = 2100;
  for (std::uint64_t k = 0; k < kCycles; ++k) {
    const std::uint64_t now = base + k * period;
    rt::CycleInfo ci{k, now - late, now, late, period};
    ci.wait_ns = 500'000;
    {
      test::AllocGuard guard;
      for (auto& t : f.tasks) t->cycle(ci);
      allocations += guard.allocations() + guard.deallocations();
    }
    ASSERT_NE(f.backend->step((k + 1) * period, period), TM_FAULT);
  }
  EXPECT_EQ(allocations, 0u);
  for (auto& t : f.tasks) {
    EXPECT_EQ(t->stages().deadline_misses(), kCycles);
    EXPECT_EQ(t->stages().histogram(daemon::CycleStage::kWait).max_ns(), 500'000u);
    EXPECT_EQ(t->stages().histogram(daemon::CycleStage::kPublish).count(), kCycles);
  }
  std::uint64_t reports = 0;
  shm::Event e{};
  while (events.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) {
    if (e.code == shm::kEventDeadlineMiss) ++reports;
  }
  EXPECT_EQ(reports, 3u * f.tasks.size());  // at 0, 1 s and 2 s of run clock, per arm
}
