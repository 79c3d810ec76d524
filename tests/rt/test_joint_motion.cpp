// Joint-space minimum-jerk moves and their joint impedance (used by the F/T calibration) against
// hand-worked values of the quintic, finite differences, and a closed loop on unit-free toy joints.
#include <gtest/gtest.h>

#include <cmath>

#include "common/alloc_guard.hpp"
#include "telemand/rt/joint_motion.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

using namespace telemand::rt;

namespace {

std::unique_ptr<ArmModel> avatar_right() {
  ArmModelSpec s;
  s.urdf_path = std::string(TELEMAND_SOURCE_DIR) + "/config/urdf/avatar.urdf";
  s.root_link = "avatar_torso";
  s.base_link = "right_panda_link0";
  s.tip_link = "right_palm";
  s.ft_link = "right_ft_sensor";
  return ArmModel::load(s);
}

JointVec vec(std::initializer_list<double> v) {
  JointVec out(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double x : v) out[i++] = x;
  return out;
}

}  // namespace

// s = 10 t^3 - 15 t^4 + 6 t^5, ds = 30 t^2 - 60 t^3 + 30 t^4, dds = 60 t - 180 t^2 + 120 t^3.
TEST(MinJerk, HandWorkedValues) {
  EXPECT_DOUBLE_EQ(MinJerk::s(0.0), 0.0);
  EXPECT_DOUBLE_EQ(MinJerk::s(1.0), 1.0);
  EXPECT_DOUBLE_EQ(MinJerk::s(0.5), 0.5);
  EXPECT_DOUBLE_EQ(MinJerk::s(0.25), 0.103515625);  // 10/64 - 15/256 + 6/1024
  EXPECT_DOUBLE_EQ(MinJerk::ds(0.25), 1.0546875);   // 30/16 - 60/64 + 30/256
  EXPECT_DOUBLE_EQ(MinJerk::dds(0.25), 5.625);      // 15 - 11.25 + 1.875
  EXPECT_DOUBLE_EQ(MinJerk::ds(0.5), MinJerk::kPeakVelocity);
  EXPECT_NEAR(MinJerk::dds(0.5), 0.0, 1e-15);
  EXPECT_NEAR(MinJerk::dds(0.5 - std::sqrt(3.0) / 6.0), MinJerk::kPeakAcceleration, 1e-12);
  EXPECT_DOUBLE_EQ(MinJerk::ds(0.0), 0.0);
  EXPECT_DOUBLE_EQ(MinJerk::ds(1.0), 0.0);
  EXPECT_NEAR(MinJerk::dds(1.0), 0.0, 1e-12);
  // Clamped outside [0, 1].
  EXPECT_DOUBLE_EQ(MinJerk::s(-1.0), 0.0);
  EXPECT_DOUBLE_EQ(MinJerk::s(2.0), 1.0);
}

TEST(MinJerk, MoveDerivativesMatchFiniteDifferences) {
  MinJerkJointMove m;
  m.start(vec({0.1, -0.4, 2.0}), vec({1.3, -0.9, 2.0}), 2.5);
  JointVec q, dq, ddq, qa, dqa, ddqa, qb, dqb, ddqb;
  const double h = 1e-6;
  for (double t : {0.1, 0.7, 1.25, 2.0, 2.4}) {
    m.sample(t, q, dq, ddq);
    m.sample(t - h, qa, dqa, ddqa);
    m.sample(t + h, qb, dqb, ddqb);
    EXPECT_LT((dq - (qb - qa) / (2 * h)).cwiseAbs().maxCoeff(), 1e-7) << t;
    EXPECT_LT((ddq - (dqb - dqa) / (2 * h)).cwiseAbs().maxCoeff(), 1e-6) << t;
  }
  m.sample(1.25, q, dq, ddq);  // half-way: midpoint, peak velocity 1.875 * delta / T
  EXPECT_NEAR(q[0], 0.7, 1e-12);
  EXPECT_NEAR(dq[0], 1.875 * 1.2 / 2.5, 1e-12);
  EXPECT_NEAR(dq[2], 0.0, 1e-15);
  m.sample(3.0, q, dq, ddq);  // after the end: at the goal, at rest
  EXPECT_NEAR(q[1], -0.9, 1e-15);
  EXPECT_EQ(dq.norm(), 0.0);
  m.sample(-1.0, q, dq, ddq);  // before the start: at the start
  EXPECT_NEAR(q[0], 0.1, 1e-15);
}

TEST(MinJerk, DurationFromPeaks) {
  const JointVec from = vec({0.0, 0.0});
  // Velocity-limited: 1.875 * 1.2 / 0.6 = 3.75 s (acceleration needs sqrt(5.7735 * 1.2 / 1) = 2.63 s).
  EXPECT_NEAR(min_jerk_duration(from, vec({1.2, 0.1}), vec({0.6, 0.6}), vec({1.0, 1.0}), 1.0), 3.75, 1e-12);
  // Acceleration-limited: sqrt(10/sqrt(3) * 0.5 / 1) = 1.69904 s.
  EXPECT_NEAR(min_jerk_duration(from, vec({0.5, 0.0}), vec({10.0, 10.0}), vec({1.0, 1.0}), 0.5),
              std::sqrt(5.773502691896258 * 0.5), 1e-12);
  // Short move: the minimum.
  EXPECT_NEAR(min_jerk_duration(from, vec({0.01, 0.0}), vec({0.6, 0.6}), vec({1.0, 1.0}), 1.0), 1.0, 1e-12);
  // The second joint sets it: 1.875 * 0.8 / 0.3 = 5 s.
  EXPECT_NEAR(min_jerk_duration(from, vec({0.1, -0.8}), vec({0.6, 0.3}), vec({1.0, 1.0}), 1.0), 5.0, 1e-12);
}

TEST(JointMotionController, TorqueIsTheImpedanceLawWithinLimits) {
  const auto model = avatar_right();
  JointMotionParams p = default_joint_motion_params(*model);
  p.coriolis = false;
  p.dtau_max_Nm_s.setConstant(1e9);
  JointMotionController c;
  c.configure(*model, p, 1e-3);
  const JointVec q0 = vec({-1.7, -0.6, 0.43, -2.76, 2.41, 1.61, -0.59});
  c.reset(q0, JointVec::Zero(7), 0);
  // At rest on the reference: no torque. Displaced by 0.01 rad on joint 2 and moving 0.1 rad/s on
  // joint 7: tau_2 = -600 * 0.01 = -6 Nm, tau_7 = -2 * 0.1 = -0.2 Nm.
  JointVec tau(7);
  JointVec q = q0, dq = JointVec::Zero(7);
  ASSERT_TRUE(c.update(0, q, dq, tau));
  EXPECT_LT(tau.norm(), 1e-12);
  q[1] += 0.01;
  dq[6] = 0.1;
  ASSERT_TRUE(c.update(1'000'000, q, dq, tau));
  EXPECT_NEAR(tau[1], -6.0, 1e-12);
  EXPECT_NEAR(tau[6], -0.2, 1e-12);
  EXPECT_NEAR(tau[0], 0.0, 1e-12);
  // Torque limit: joint 5 (12 Nm) displaced by 0.1 rad would need 25 Nm.
  q = q0;
  dq.setZero();
  q[4] -= 0.1;
  c.update(2'000'000, q, dq, tau);
  EXPECT_NEAR(tau[4], 12.0, 1e-12);
  // Torque-rate limit: 1000 Nm/s at 1 kHz is 1 Nm per cycle from the previous command.
  p.dtau_max_Nm_s.setConstant(1000.0);
  c.configure(*model, p, 1e-3);
  c.reset(q0, JointVec::Zero(7), 0);
  q = q0;
  q[1] += 0.01;
  c.update(0, q, dq, tau);
  EXPECT_NEAR(tau[1], -1.0, 1e-12);
  c.update(1'000'000, q, dq, tau);
  EXPECT_NEAR(tau[1], -2.0, 1e-12);
}

// Closed loop on decoupled toy joints (inertia 0.05 kg m^2 each, exact integration of constant
// torque over the 1 ms step): the reference is followed closely, the goal reached and the
// controller reports arrived, then settled after the settle time.
TEST(JointMotionController, ReachesAndSettlesOnAToyArm) {
  const auto model = avatar_right();
  JointMotionParams p = default_joint_motion_params(*model);
  p.coriolis = false;
  p.settle_s = 0.5;
  JointMotionController c;
  c.configure(*model, p, 1e-3);
  JointVec q = vec({-1.7, -0.6, 0.43, -2.76, 2.41, 1.61, -0.59});
  JointVec dq = JointVec::Zero(7), tau(7);
  const JointVec goal = q + vec({0.0, 0.0, 0.0, 0.0, -0.8, 0.6, 1.5});
  c.reset(q, JointVec::Zero(7), 0);
  telemand::test::AllocGuard guard;
  c.move_to(goal, 0);
  // Joint 7 sets the duration: 1.5 rad at 0.4 * 2.0 rad/s peak: 1.875 * 1.5 / 0.8 = 3.5156 s.
  EXPECT_NEAR(c.move_duration_s(), 1.875 * 1.5 / 0.8, 1e-12);
  const double I = 0.05;
  double max_err = 0.0;
  std::uint64_t arrived_ns = 0, settled_ns = 0;
  for (int k = 0; k < 6000; ++k) {
    const std::uint64_t now = static_cast<std::uint64_t>(k) * 1'000'000ull;
    c.update(now, q, dq, tau);
    const JointVec a = tau / I;
    q += dq * 1e-3 + 0.5 * a * 1e-6;
    dq += a * 1e-3;
    max_err = std::max(max_err, (q - c.q_ref()).cwiseAbs().maxCoeff());
    if (!arrived_ns && c.arrived(now)) arrived_ns = now;
    if (!settled_ns && c.settled(now)) settled_ns = now;
  }
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_LT((q - goal).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_LT(max_err, 0.02);
  EXPECT_NEAR(static_cast<double>(arrived_ns) * 1e-9, 3.516, 0.001);
  EXPECT_GE(static_cast<double>(settled_ns) * 1e-9, 3.516 + 0.5 - 0.001);
  EXPECT_LT(static_cast<double>(settled_ns) * 1e-9, 3.516 + 0.5 + 0.3);
}

// A velocity that only passes through zero (an oscillation) is not rest: settled() needs the
// velocity below the threshold for the whole window (0.1 s).
TEST(JointMotionController, ZeroCrossingIsNotRest) {
  const auto model = avatar_right();
  JointMotionParams p = default_joint_motion_params(*model);
  p.coriolis = false;
  JointMotionController c;
  c.configure(*model, p, 1e-3);
  const JointVec q0 = vec({-1.7, -0.6, 0.43, -2.76, 2.41, 1.61, -0.59});
  c.reset(q0, JointVec::Zero(7), 0);
  JointVec tau(7), dq = JointVec::Zero(7);
  // 0 .. 1 s: oscillating at 3 Hz with 0.5 rad/s amplitude (never settled, although it is slow at
  // every zero crossing); from 1 s at rest: settled 0.1 s later (1.1 s; the move of length 0 and
  // settle_s = 0.5 s are long over).
  std::uint64_t settled_ns = 0;
  for (int k = 0; k < 1500; ++k) {
    const std::uint64_t now = static_cast<std::uint64_t>(k) * 1'000'000ull;
    dq[6] = k < 1000 ? 0.5 * std::cos(2.0 * M_PI * 3.0 * k * 1e-3) : 0.0;
    c.update(now, q0, dq, tau);
    if (c.settled(now) && !settled_ns) settled_ns = now;
    if (k < 1000) {
      ASSERT_FALSE(c.settled(now)) << k;
    }
  }
  EXPECT_EQ(settled_ns, 1'100'000'000ull);
}

TEST(JointMotionController, GoalIsClampedIntoTheJointLimits) {
  const auto model = avatar_right();
  JointMotionController c;
  c.configure(*model, default_joint_motion_params(*model), 1e-3);
  const JointVec q0 = vec({-1.7, -0.6, 0.43, -2.76, 2.41, 1.61, -0.59});
  c.reset(q0, JointVec::Zero(7), 0);
  JointVec goal = q0;
  goal[3] = 1.0;  // joint 4 upper limit -0.0698
  c.move_to(goal, 0);
  EXPECT_NEAR(c.goal()[3], model->limits().q_max_rad[3], 1e-12);
}

TEST(JointMotionController, RejectsMisSizedParameters) {
  const auto model = avatar_right();
  JointMotionParams p = default_joint_motion_params(*model);
  p.damping_Nms_rad.resize(6);
  JointMotionController c;
  EXPECT_THROW(c.configure(*model, p, 1e-3), std::invalid_argument);
}
