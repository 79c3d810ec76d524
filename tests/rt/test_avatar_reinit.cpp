// AvatarController::request_reinitialise (control-mode switches, docs/modes.md) against hand-worked
// goal sequences: the old goal coasts to rest over kReinitCoastS with its velocity falling linearly,
// the new goal fades in linearly over init_duration_s, the goal velocity blends from the old one to
// the new; states before and after.
#include <gtest/gtest.h>

#include <cmath>

#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/controllers.hpp"

using namespace telemand::rt;
using telemand::shm::ArmState;

namespace {

std::unique_ptr<ArmModel> panda() {
  ArmModelSpec s;
  s.urdf_path = std::string(TELEMAND_SOURCE_DIR) + "/config/urdf/panda_arm.urdf";
  s.root_link = "panda_link0";
  s.base_link = "panda_link0";
  s.tip_link = "palm";
  s.ft_link = "ft_sensor";
  return ArmModel::load(s);
}

AvatarParams params() {
  AvatarParams p;
  p.stiffness = Matrix6::Identity() * 1000;
  p.damping = Matrix6::Identity() * 10;
  p.velocity_feedforward = 1.0;
  p.init_duration_s = 3.0;
  p.limits.tau_max_Nm = JointVec::Constant(7, 1e9);
  p.limits.dtau_max_Nm_s = JointVec::Constant(7, 1e12);
  p.null_space.q_null_rad = JointVec::Zero(7);
  p.safety.enabled = false;
  return p;
}

struct Fixture {
  std::unique_ptr<ArmModel> m = panda();
  AvatarController c;
  AvatarInput in;
  ControllerOutput out;
  Eigen::Isometry3d T0;
  Fixture() {
    c.configure(*m, params(), 1e-3);
    JointVec q(7);
    q << 0.1, -0.6, 0.2, -2.2, 0.3, 1.7, 0.5;
    c.reset(q);
    m->fk(q, T0);
    in.q_rad = q;  // the arm is not simulated: only the goal logic is under test
    in.dq_rad_s = JointVec::Zero(7);
    in.command_valid = true;
  }
  void cycle(int k, const Eigen::Vector3d& p_goal, const Vector6& V_goal) {
    in.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    in.command_rx_ns = in.now_ns;
    in.T_common_goal = T0;
    in.T_common_goal.translation() = p_goal;
    in.V_common_goal = V_goal;
    c.update(in, out);
  }
};

}  // namespace

TEST(AvatarReinitialise, OldGoalCoastsToRestNewGoalFadesInLinearly) {
  Fixture f;
  // Old source: a goal moving at v = 0.2 m/s along x (after the first 3 s fade at rest).
  const Eigen::Vector3d v(0.2, 0.0, 0.0);
  Vector6 V_old = Vector6::Zero();
  V_old.head<3>() = v;
  for (int k = 0; k <= 3100; ++k) f.cycle(k, f.T0.translation(), Vector6::Zero());
  ASSERT_EQ(f.out.state, ArmState::kTracking);
  const int k0 = 3101;
  auto p_old = [&](int k) { return f.T0.translation() + v * (k - k0) * 1e-3; };
  for (int k = k0; k < 4000; ++k) f.cycle(k, p_old(k), V_old);
  ASSERT_EQ(f.out.state, ArmState::kTracking);
  const Eigen::Vector3d p_prev = f.out.T_common_goal.translation();  // = p_old(3999)
  EXPECT_NEAR((p_prev - p_old(3999)).norm(), 0.0, 1e-12);

  // New source at 4.0 s: a fixed goal 0.1 m away in y.
  const Eigen::Vector3d p_new = f.T0.translation() + Eigen::Vector3d(0.0, 0.1, 0.0);
  f.c.request_reinitialise();
  // Hand-worked: at cycle 4000 + j (age j ms) the old goal has advanced by v dt sum_{i=0..j} c_i,
  // c_i = max(0, 1 - i / 200) (kReinitCoastS = 0.2 s), and the goal in use is
  // p_from + s (p_new - p_from) with s = j / 3000; its velocity (1 - s) c_j v.
  Eigen::Vector3d p_from = p_prev;
  double largest_step = 0.0;
  Eigen::Vector3d last = p_prev;
  for (int j = 0; j <= 3000; ++j) {
    f.cycle(4000 + j, p_new, Vector6::Zero());
    const double c = std::max(0.0, 1.0 - j / 200.0);
    p_from += v * 1e-3 * c;
    const double s = j / 3000.0;
    if (j < 3000) {
      ASSERT_EQ(f.out.state, ArmState::kInitialising) << j;
      const Eigen::Vector3d expected = p_from + s * (p_new - p_from);
      ASSERT_NEAR((f.out.T_common_goal.translation() - expected).norm(), 0.0, 1e-12) << "cycle " << j;
    }
    largest_step = std::max(largest_step, (f.out.T_common_goal.translation() - last).norm());
    last = f.out.T_common_goal.translation();
  }
  EXPECT_EQ(f.out.state, ArmState::kTracking);
  EXPECT_NEAR((f.out.T_common_goal.translation() - p_new).norm(), 0.0, 1e-12);
  // Coasting distance v * 0.2 s / 2 = 20 mm (+ one cycle's v dt / 2 from the discrete sum).
  EXPECT_NEAR((p_from - p_prev).norm(), 0.2 * 0.2 / 2 + 0.2e-3 / 2, 1e-9);
  // Per cycle the goal moved at most v dt (the old source) + |p_new - p_from| / 3000: never a jump.
  EXPECT_LE(largest_step, 0.2e-3 + 0.11 / 3000.0 + 1e-12);
}

TEST(AvatarReinitialise, OnlyTrackingOrInitialisingArmsRestart) {
  Fixture f;
  f.cycle(0, f.T0.translation(), Vector6::Zero());
  ASSERT_EQ(f.out.state, ArmState::kInitialising);
  for (int k = 1; k <= 3100; ++k) f.cycle(k, f.T0.translation(), Vector6::Zero());
  ASSERT_EQ(f.out.state, ArmState::kTracking);
  f.c.request_reinitialise();
  f.cycle(3101, f.T0.translation(), Vector6::Zero());
  EXPECT_EQ(f.out.state, ArmState::kInitialising);
  EXPECT_STREQ(f.out.reason, "goal source changed: initialisation fade");
  // Holding (no command for 100 ms): the request is dropped; the next command fades from the held
  // pose as always (the fade of "command again").
  f.in.now_ns += 200'000'000;
  f.c.update(f.in, f.out);
  ASSERT_EQ(f.out.state, ArmState::kHolding);
  f.c.request_reinitialise();
  f.c.update(f.in, f.out);
  EXPECT_EQ(f.out.state, ArmState::kHolding);
}
