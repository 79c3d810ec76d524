// The arm cycle's roles driven alone, on an in-test arm device (tests/daemon/fake/arm_device.hpp:
// no simulation plugin, no configuration file), the model tests/data/arm6.urdf. Expected values
// are worked out from the rules the code implements (docs/modes.md, docs/safety.md):
//   - tracker mode's operator hold: tau = -M(q) dq / rt::TrackerHold::kHoldTimeS, reached from zero
//     at the torque-rate limit dtau_max dt per cycle;
//   - a latched fault: the torque of the last command falls to zero at dtau_max dt per cycle, and the
//     operator tells its avatar with a command flagged shm::kCmdOperatorFault and no pose;
//   - the avatar reports an operator fault (kCmdOperatorFault) as a partner-fault event, and the
//     recovery as a second one; in its own fault it sends feedback with state fault.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "fake/arm_device.hpp"
#include "telemand/daemon/arm_cycle.hpp"
#include "telemand/daemon/avatar_arm.hpp"
#include "telemand/shm/events.hpp"
#include "telemand/daemon/operator_arm.hpp"
#include "telemand/plugins/loader.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/tracker_clutch.hpp"
#include "telemand/shm/segment.hpp"

using namespace telemand;

namespace {

constexpr std::uint64_t kPeriodNs = 1'000'000;
constexpr double kDt = 1e-3;
constexpr double kDtauMax = 100.0;        // Nm/s: 0.1 Nm per cycle
constexpr double kStep = kDtauMax * kDt;  // 0.1 Nm

struct RolesRig {
  std::unique_ptr<rt::ArmModel> model;
  std::unique_ptr<shm::Segment> segment;
  std::unique_ptr<plugins::Backend> backend;
  rt::JointVec q0;

  explicit RolesRig(const std::string& tag) {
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
    q0.resize(6);
    q0 << 0.3, -0.4, 0.8, 0.2, 0.5, -0.1;
  }

  // The device of backend index i reports q0 and dq.
  test::FakeArmDevice& device(std::uint32_t i, const rt::JointVec& dq) {
    test::FakeArmDevice& d = test::fake_arm_device(i);
    d.state.n_joints = 6;
    for (int j = 0; j < 6; ++j) {
      d.state.q_rad[j] = q0[j];
      d.state.dq_rad_s[j] = dq[j];
    }
    return d;
  }

  daemon::ArmSetup setup(shm::ArmId id, std::uint32_t index) const {
    daemon::ArmSetup s;
    s.id = id;
    s.serve_all(backend.get(), index);
    s.model = model.get();
    s.dt_s = kDt;
    if (id == shm::ArmId::kOperatorLeft || id == shm::ArmId::kOperatorRight) s.avatar_model = model.get();
    return s;
  }

  rt::TorqueLimits limits() const { return {rt::JointVec::Constant(6, 1000.0), rt::JointVec::Constant(6, kDtauMax)}; }
};

rt::CycleInfo cycle_info(std::uint64_t k) {
  return rt::CycleInfo{k, k * kPeriodNs, k * kPeriodNs, 0, kPeriodNs};
}

// Torque of the last command the device got, joint j.
double last_tau(const test::FakeArmDevice& d, int j) {
  return d.commands.back().tau_Nm[j];
}

std::vector<shm::Event> drain_events(shm::RingReader<shm::Event>& r) {
  std::vector<shm::Event> out;
  shm::Event e;
  while (r.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) out.push_back(e);
  return out;
}

}  // namespace

// Operator arm started in tracker mode (hold blend 1 from the first cycle), standing at q0 with a
// joint velocity: every cycle's torque moves toward -M(q0) dq / 0.1 s by at most 0.1 Nm per joint;
// then the arm faults (TM_FAULT) and its torque falls to zero by 0.1 Nm per cycle.
TEST(ArmRoles, OperatorHoldThenFaultRampsTheTorqueToZeroAtTheRateLimit) {
  RolesRig rig("test_roles_op");
  rt::JointVec dq = rt::JointVec::Zero(6);
  dq[0] = 0.15;
  dq[2] = -0.1;
  test::FakeArmDevice& dev = rig.device(0, dq);
  dev.has_tracker = true;
  daemon::ArmCycle arm(rig.setup(shm::ArmId::kOperatorLeft, 0), *rig.segment);
  daemon::OperatorArm* op = arm.operator_arm();
  ASSERT_NE(op, nullptr);
  ASSERT_EQ(arm.avatar_arm(), nullptr);
  rt::OperatorParams p;
  p.limits = rig.limits();
  op->request_mode(rt::ControlMode::kTracker);
  op->configure(p);
  arm.configure_devices(daemon::DeviceLimits{}, 0.2);
  arm.reset(rig.q0);
  ASSERT_TRUE(arm.tracker_available());

  rt::JointMat M;
  rig.model->mass(rig.q0, M);
  const rt::JointVec tau_hold = -(M * dq) / rt::TrackerHold::kHoldTimeS;
  double largest = 0.0;
  for (int j = 0; j < 6; ++j) largest = std::max(largest, std::abs(tau_hold[j]));
  ASSERT_GT(largest, 3 * kStep) << "the hold torque must take several cycles to reach";
  const auto reach = static_cast<std::uint64_t>(std::ceil(largest / kStep)) + 5;

  std::uint64_t k = 0;
  for (; k < reach; ++k) {
    arm.cycle(cycle_info(k));
    ASSERT_EQ(arm.state(), shm::ArmState::kTracking) << "cycle " << k;
    const double bound = static_cast<double>(k + 1) * kStep;
    for (int j = 0; j < 6; ++j) {
      EXPECT_NEAR(last_tau(dev, j), std::clamp(tau_hold[j], -bound, bound), 1e-9) << "cycle " << k << " joint " << j;
    }
  }

  shm::RingReader<shm::TeleopCommand> cmd_r(rig.segment->ring("cmd.left"));
  dev.arm_status = TM_FAULT;
  for (std::uint64_t i = 0; i < reach; ++i, ++k) {
    arm.cycle(cycle_info(k));
    const double fall = static_cast<double>(i + 1) * kStep;
    for (int j = 0; j < 6; ++j) {
      const double expected = std::copysign(std::max(std::abs(tau_hold[j]) - fall, 0.0), tau_hold[j]);
      EXPECT_NEAR(last_tau(dev, j), expected, 1e-9) << "fault cycle " << i << " joint " << j;
    }
    shm::TeleopCommand c{};
    ASSERT_TRUE(cmd_r.read_latest(c));
    EXPECT_EQ(c.flags, shm::kCmdOperatorFault) << "a fault command carries no pose";
    EXPECT_EQ(c.stamp_ns, (k * kPeriodNs));
  }
  EXPECT_TRUE(arm.fault_latched());
  EXPECT_EQ(arm.state(), shm::ArmState::kFault);
  for (int j = 0; j < 6; ++j) EXPECT_EQ(last_tau(dev, j), 0.0);
}

// Avatar arm: a command flagged kCmdOperatorFault gives one partner-fault warning, a normal record
// one info event; its own fault goes out as feedback with state fault and no forces.
TEST(ArmRoles, AvatarReportsThePartnerFaultAndSendsItsOwn) {
  RolesRig rig("test_roles_av");
  test::FakeArmDevice& dev = rig.device(2, rt::JointVec::Zero(6));
  daemon::ArmCycle arm(rig.setup(shm::ArmId::kAvatarLeft, 2), *rig.segment);
  daemon::AvatarArm* av = arm.avatar_arm();
  ASSERT_NE(av, nullptr);
  ASSERT_FALSE(arm.is_operator());
  rt::AvatarParams p;
  p.limits = rig.limits();
  av->configure(p);
  arm.configure_devices(daemon::DeviceLimits{}, 0.2);
  arm.reset(rig.q0);

  shm::RingWriter<shm::TeleopCommand> cmd_w(rig.segment->ring("cmd.left"));
  shm::RingReader<shm::AvatarFeedback> fb_r(rig.segment->ring("fb.left"));
  shm::RingReader<shm::Event> events(rig.segment->ring("events"), true);
  drain_events(events);

  shm::TeleopCommand c{};
  c.stamp_ns = 0;
  c.seq = 1;
  c.flags = shm::kCmdOperatorFault;
  c.quat_common_hand[0] = 1.0;
  cmd_w.publish(c);
  arm.cycle(cycle_info(0));
  std::vector<shm::Event> ev = drain_events(events);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].code, shm::kEventPartnerFault);
  EXPECT_EQ(ev[0].severity, static_cast<std::uint32_t>(shm::EventSeverity::kWarning));
  EXPECT_STREQ(ev[0].text, "operator arm of this side in fault: holding after command_timeout_s");
  shm::AvatarFeedback f{};
  ASSERT_TRUE(fb_r.read_latest(f));
  EXPECT_EQ(f.seq, 1u);
  EXPECT_EQ(f.n_joints, 6u);
  for (int j = 0; j < 6; ++j) EXPECT_EQ(f.q_avatar_rad[j], rig.q0[j]);

  c.seq = 2;
  c.stamp_ns = kPeriodNs;
  c.flags = 0;
  cmd_w.publish(c);
  arm.cycle(cycle_info(1));
  ev = drain_events(events);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].code, shm::kEventPartnerFault);
  EXPECT_EQ(ev[0].severity, static_cast<std::uint32_t>(shm::EventSeverity::kInfo));
  EXPECT_STREQ(ev[0].text, "operator arm of this side is back from its fault or stall");

  dev.arm_status = TM_FAULT;
  arm.cycle(cycle_info(2));
  ASSERT_TRUE(fb_r.read_latest(f));
  EXPECT_EQ(f.seq, 3u);
  EXPECT_EQ(f.state, static_cast<std::uint32_t>(shm::ArmState::kFault));
  EXPECT_EQ(f.n_joints, 0u) << "a fault record carries no joints";
  for (int i = 0; i < 6; ++i) EXPECT_EQ(f.F_hand[i], 0.0);
  EXPECT_EQ(arm.state(), shm::ArmState::kFault);
  ev = drain_events(events);
  ASSERT_EQ(ev.size(), 2u);  // the fault (backend fault) and the state change into it
  EXPECT_EQ(ev[0].code, shm::kEventBackendFault);
  EXPECT_EQ(ev[1].code, shm::kEventStateChange);
}

// A device-clocked arm whose device falls silent (backend ABI 2.1): the cycle the watchdog runs
// (CycleInfo.device_timeout) latches the arm's fault with the configured watchdog time in the
// event; later cycles with valid readings keep it latched until acknowledged.
TEST(ArmRoles, DeviceClockWatchdogLatchesTheArmFault) {
  RolesRig rig("test_roles_wd");
  rig.device(2, rt::JointVec::Zero(6));
  daemon::ArmCycle arm(rig.setup(shm::ArmId::kAvatarLeft, 2), *rig.segment);
  rt::AvatarParams p;
  p.limits = rig.limits();
  arm.avatar_arm()->configure(p);
  daemon::DeviceLimits limits;
  limits.clock_watchdog_ms = 7.0;
  arm.configure_devices(limits, 0.2);
  arm.reset(rig.q0);
  EXPECT_FALSE(arm.device_clocked()) << "the fake device does not clock its cycle";
  shm::RingReader<shm::Event> events(rig.segment->ring("events"), true);
  drain_events(events);

  arm.cycle(cycle_info(0));
  EXPECT_FALSE(arm.fault_latched());
  rt::CycleInfo silent = cycle_info(1);
  silent.device_timeout = true;
  arm.cycle(silent);
  EXPECT_TRUE(arm.fault_latched());
  EXPECT_EQ(arm.state(), shm::ArmState::kFault);
  std::vector<shm::Event> ev = drain_events(events);
  ASSERT_GE(ev.size(), 1u);
  EXPECT_EQ(ev[0].code, shm::kEventBackendFault);
  const std::string text = ev[0].text;
  EXPECT_EQ(text.rfind("arm (", 0), 0u) << text;
  EXPECT_NE(text.find("): no state from the device for 7.0 ms (devices.clock_watchdog_ms)"), std::string::npos)
      << text;

  for (std::uint64_t k = 2; k < 20; ++k) arm.cycle(cycle_info(k));
  EXPECT_TRUE(arm.fault_latched()) << "valid readings alone do not clear the watchdog's fault";
  arm.acknowledge();
  arm.cycle(cycle_info(20));
  EXPECT_FALSE(arm.fault_latched());
}
