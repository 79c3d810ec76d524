// Where a cycle's time went (docs/ARCHITECTURE.md "The cycle's stages"), on the in-test arm device
// (tests/daemon/fake/arm_device.hpp), whose read_arm spins for a set time: the stall lands in the
// read stage. The run clock of these cycles is given by the test (CycleInfo now_ns/deadline_ns,
// so the deadline and the 1 s rate limit are exact); only the stage durations are measured, and
// the test asserts lower bounds the spin guarantees (the stalled stage took at least the stall),
// never a wall-clock upper bound.
//
// Expected values, from the rules of CycleStages:
//   - a cycle is late when now_ns + (end of write - start of cycle) > deadline_ns + period_ns; with
//     deadline_ns = now_ns and period 1 ms a 30 ms stall in read makes it late by >= 29 ms;
//   - the share of the budget named is the largest of: the late start (wake_latency_ns), read,
//     control, write;
//   - the first miss is reported at once; later ones at most once per 1 s of run clock, with the
//     count since the last report ("N misses, latest: ...").
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "fake/arm_device.hpp"
#include "telemand/daemon/arm_cycle.hpp"
#include "telemand/daemon/avatar_arm.hpp"
#include "telemand/daemon/cycle_stages.hpp"
#include "telemand/plugins/loader.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/shm/events.hpp"
#include "telemand/shm/segment.hpp"

using namespace telemand;

namespace {

constexpr std::uint64_t kMs = 1'000'000;
constexpr std::uint64_t kStallNs = 30 * kMs;
constexpr std::uint64_t kRunStart = 1'000 * kMs;  // run-clock time of the first cycle

struct Rig {
  std::unique_ptr<rt::ArmModel> model;
  std::unique_ptr<shm::Segment> segment;
  std::unique_ptr<plugins::Backend> backend;
  std::unique_ptr<daemon::ArmCycle> arm;
  std::unique_ptr<shm::RingReader<shm::Event>> events;

  explicit Rig(const std::string& tag, bool deadline_check) {
    test::reset_fake_arm_devices();
    rt::ArmModelSpec spec;
    spec.urdf_path = std::string(TELEMAND_SOURCE_DIR) + "/tests/data/arm6.urdf";
    spec.root_link = "base_link";
    spec.base_link = "base_link";
    spec.tip_link = "tool";
    model = rt::ArmModel::load(spec);
    segment = std::make_unique<shm::Segment>(
        shm::Segment::create(tag + "_" + std::to_string(getpid()), shm::daemon_ring_specs(true)));
    tm_backend_config bc{};
    bc.struct_size = sizeof(bc);
    bc.backend_yaml = "";
    bc.config_dir = "";
    backend = plugins::Backend::load(TELEMAND_TEST_ARM_DEVICE, {}, bc);
    test::FakeArmDevice& d = test::fake_arm_device(2);
    d.state.n_joints = 6;
    rt::JointVec q0(6);
    q0 << 0.3, -0.4, 0.8, 0.2, 0.5, -0.1;
    for (int j = 0; j < 6; ++j) d.state.q_rad[j] = q0[j];
    daemon::ArmSetup s;
    s.id = shm::ArmId::kAvatarLeft;
    s.serve_all(backend.get(), 2);
    s.model = model.get();
    s.dt_s = 1e-3;
    arm = std::make_unique<daemon::ArmCycle>(s, *segment);
    rt::AvatarParams p;
    p.limits = {rt::JointVec::Constant(6, 1000.0), rt::JointVec::Constant(6, 100.0)};
    arm->avatar_arm()->configure(p);
    daemon::DeviceLimits lim;
    lim.call_budget_ms = 0.0;  // no call budget: the stalled read is slow, not a device fault
    arm->configure_devices(lim, 100.0);
    arm->reset(q0);
    arm->set_deadline_check(deadline_check);
    events = std::make_unique<shm::RingReader<shm::Event>>(segment->ring("events"), true);
  }

  test::FakeArmDevice& device() { return test::fake_arm_device(2); }

  // One cycle at run-clock time now: deadline now - wake (the cycle starts wake late).
  void cycle(std::uint64_t k, std::uint64_t now, std::uint64_t period, std::uint64_t wake = 0,
             std::uint64_t wait = 0) {
    rt::CycleInfo info{k, now - wake, now, wake, period};
    info.wait_ns = wait;
    arm->cycle(info);
  }

  std::vector<shm::Event> misses() {
    std::vector<shm::Event> out;
    shm::Event e;
    while (events->try_read(e) == shm::RingReader<shm::Event>::Result::kOk) {
      if (e.code == shm::kEventDeadlineMiss) out.push_back(e);
    }
    return out;
  }
};

// "late by L ms: STAGE S ms ..." -> L and S; false when the text has another shape.
bool parse_miss(const char* text, double& late_ms, std::string& stage, double& stage_ms) {
  const char* p = std::strstr(text, "late by ");
  if (p == nullptr) return false;
  char name[16] = {};
  return std::sscanf(p, "late by %lf ms: %15s %lf ms", &late_ms, name, &stage_ms) == 3 && (stage = name, true);
}

}  // namespace

// A 30 ms stall in read_arm: the read histogram's max is at least the stall, the read stage is the
// cycle's largest, and the miss event names it with the device call.
TEST(CycleStages, StalledReadIsTheStageNamedByTheMissEvent) {
  Rig rig("test_stages_read", true);
  const std::uint64_t generous = 10'000 * kMs;  // warm-up cycles: a 10 s budget nothing misses
  std::uint64_t k = 0;
  for (; k < 5; ++k) rig.cycle(k, kRunStart + k * kMs, generous);
  ASSERT_TRUE(rig.misses().empty());
  ASSERT_EQ(rig.arm->stages().deadline_misses(), 0u);

  rig.device().read_stall_ns = kStallNs;
  rig.cycle(k, kRunStart + k * kMs, kMs);
  ++k;
  const daemon::CycleStages& st = rig.arm->stages();
  EXPECT_GE(st.histogram(daemon::CycleStage::kRead).max_ns(), kStallNs);
  EXPECT_GE(st.last_ns(daemon::CycleStage::kRead), kStallNs);
  EXPECT_GT(st.last_ns(daemon::CycleStage::kRead), st.last_ns(daemon::CycleStage::kControl));
  EXPECT_GT(st.last_ns(daemon::CycleStage::kRead), st.last_ns(daemon::CycleStage::kWrite));
  EXPECT_EQ(st.deadline_misses(), 1u);
  EXPECT_EQ(st.histogram(daemon::CycleStage::kRead).count(), 6u);
  EXPECT_EQ(st.histogram(daemon::CycleStage::kPublish).count(), 6u);

  const std::vector<shm::Event> ev = rig.misses();
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].severity, static_cast<std::uint32_t>(shm::EventSeverity::kWarning));
  EXPECT_EQ(ev[0].arm, static_cast<std::uint32_t>(shm::ArmId::kAvatarLeft));
  EXPECT_EQ(ev[0].stamp_ns, kRunStart + 5 * kMs);
  double late = 0, share = 0;
  std::string stage;
  std::printf("read max %.3f ms, control %.3f ms, write %.3f ms; event: \"%s\"\n",
              static_cast<double>(st.histogram(daemon::CycleStage::kRead).max_ns()) * 1e-6,
              static_cast<double>(st.last_ns(daemon::CycleStage::kControl)) * 1e-6,
              static_cast<double>(st.last_ns(daemon::CycleStage::kWrite)) * 1e-6, ev[0].text);
  ASSERT_TRUE(parse_miss(ev[0].text, late, stage, share)) << ev[0].text;
  EXPECT_EQ(std::string(ev[0].text).rfind("late by ", 0), 0u) << ev[0].text;  // the first: no count
  EXPECT_EQ(stage, "read") << ev[0].text;
  EXPECT_GE(share, 30.0) << ev[0].text;       // the stall, at least
  EXPECT_GE(late, 29.0) << ev[0].text;        // >= 30 ms of read - the 1 ms budget
  EXPECT_TRUE(std::strstr(ev[0].text, "(device read_arm ") != nullptr) << ev[0].text;
  EXPECT_STREQ(shm::events::event_code_name(ev[0].code), "deadline_miss");
}

// Misses after the first are reported at most once per second of run clock, with the count since
// the last report; every miss is counted.
TEST(CycleStages, MissReportsAreRateLimitedWithTheirCount) {
  Rig rig("test_stages_rate", true);
  rig.device().read_stall_ns = 10 * kMs;  // each cycle late by >= 9 ms against a 1 ms period
  rig.cycle(0, kRunStart, kMs);           // reported at once
  rig.cycle(1, kRunStart + 1 * kMs, kMs);
  rig.cycle(2, kRunStart + 2 * kMs, kMs);
  rig.cycle(3, kRunStart + 999 * kMs, kMs);  // 0.999 s after the report: not yet
  EXPECT_EQ(rig.arm->stages().deadline_misses(), 4u);
  std::vector<shm::Event> ev = rig.misses();
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].stamp_ns, kRunStart);
  rig.cycle(4, kRunStart + 1'000 * kMs, kMs);  // 1 s after: reported, the 4 since the first
  ev = rig.misses();
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].stamp_ns, kRunStart + 1'000 * kMs);
  std::printf("second report: \"%s\"\n", ev[0].text);
  EXPECT_EQ(std::string(ev[0].text).rfind("4 misses, latest: late by ", 0), 0u) << ev[0].text;
  double late = 0, share = 0;
  std::string stage;
  ASSERT_TRUE(parse_miss(ev[0].text, late, stage, share)) << ev[0].text;
  EXPECT_EQ(stage, "read") << ev[0].text;
  EXPECT_EQ(rig.arm->stages().deadline_misses(), 5u);
}

// The wait stage takes CycleInfo::wait_ns as it is; a cycle that starts 50 ms after its deadline
// is late because of that start, which the event names as the wait's share.
TEST(CycleStages, WaitIsRecordedAndALateStartIsNamed) {
  Rig rig("test_stages_wait", true);
  rig.cycle(0, kRunStart, 10'000 * kMs, 0, 777'000);
  EXPECT_EQ(rig.arm->stages().last_ns(daemon::CycleStage::kWait), 777'000u);
  EXPECT_EQ(rig.arm->stages().histogram(daemon::CycleStage::kWait).max_ns(), 777'000u);
  ASSERT_TRUE(rig.misses().empty());
  rig.cycle(1, kRunStart + 60 * kMs, kMs, 50 * kMs);  // deadline 10 ms past the last cycle, woke 50 ms late
  const std::vector<shm::Event> ev = rig.misses();
  ASSERT_EQ(ev.size(), 1u);
  double late = 0, share = 0;
  std::string stage;
  ASSERT_TRUE(parse_miss(ev[0].text, late, stage, share)) << ev[0].text;
  std::printf("late start: \"%s\"\n", ev[0].text);
  EXPECT_EQ(stage, "wait") << ev[0].text;
  EXPECT_DOUBLE_EQ(share, 50.0) << ev[0].text;
  EXPECT_GE(late, 49.0) << ev[0].text;  // 50 ms late start - 1 ms budget + the cycle's own time
  EXPECT_TRUE(std::strstr(ev[0].text, "(the cycle started late)") != nullptr) << ev[0].text;
}

// Without the deadline check (lockstep: the run has no deadline) nothing is counted or reported,
// however long the cycle; the stages are still measured.
TEST(CycleStages, LockstepChecksNoDeadline) {
  Rig rig("test_stages_off", false);
  rig.device().read_stall_ns = 5 * kMs;
  rig.cycle(0, kRunStart, kMs);
  rig.cycle(1, kRunStart + kMs, kMs);
  EXPECT_EQ(rig.arm->stages().deadline_misses(), 0u);
  EXPECT_TRUE(rig.misses().empty());
  EXPECT_GE(rig.arm->stages().histogram(daemon::CycleStage::kRead).max_ns(), 5 * kMs);
  EXPECT_EQ(rig.arm->stages().histogram(daemon::CycleStage::kRead).count(), 2u);
}
