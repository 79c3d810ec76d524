// The 1 kHz arm cycle allocates nothing: ArmTask::cycle (backend reads/writes, wrench correction,
// controller, ring exchange, ArmSample) of all four arms under the allocation-counting guard, for
// 10,000 cycles of the reach/press scenario with the ODE backend. The simulation step runs outside
// the guard (it is the plant, not the controller).
#include <gtest/gtest.h>

#include "common/alloc_guard.hpp"
#include "common/arm_tasks_fixture.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

using namespace telemand;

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
  EXPECT_EQ(f.tasks[2]->state(), shm::ArmState::kTracking);
  EXPECT_EQ(f.tasks[3]->state(), shm::ArmState::kTracking);
}
