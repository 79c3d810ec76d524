// TrackerClutch on hand-worked poses: the goal follows the tracker's displacement and rotation
// increment only while the clutch is held, from where the avatar hand was at the press. TrackerHold
// (tracker mode's operator hold) on a one-joint arm worked by hand.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/tracker_clutch.hpp"

using telemand::rt::TrackerClutch;

namespace {

Eigen::Isometry3d pose(double x, double y, double z, const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity()) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}
Eigen::Matrix3d rot(double angle, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
}

void expect_pos(const Eigen::Isometry3d& T, double x, double y, double z) {
  EXPECT_NEAR(T.translation().x(), x, 1e-12);
  EXPECT_NEAR(T.translation().y(), y, 1e-12);
  EXPECT_NEAR(T.translation().z(), z, 1e-12);
}

}  // namespace

TEST(TrackerClutch, FollowsOnlyWhileHeldRelativeToTheHandAtThePress) {
  TrackerClutch c;
  const Eigen::Isometry3d hand0 = pose(0.3, 0.2, 0.1);
  c.reset(hand0);
  // Released: the tracker moves 1 m, the goal stays at the hand.
  expect_pos(c.update(pose(1.0, 0.0, 0.0), false, false, hand0), 0.3, 0.2, 0.1);
  expect_pos(c.update(pose(2.0, 0.0, 0.0), false, false, hand0), 0.3, 0.2, 0.1);
  EXPECT_FALSE(c.engaged());
  // Press at tracker (2, 0, 0): no motion yet.
  expect_pos(c.update(pose(2.0, 0.0, 0.0), true, false, hand0), 0.3, 0.2, 0.1);
  EXPECT_TRUE(c.engaged());
  // Tracker +0.1 x, +0.05 z: goal (0.3 + 0.1, 0.2, 0.1 + 0.05).
  expect_pos(c.update(pose(2.1, 0.0, 0.05), true, false, hand0), 0.4, 0.2, 0.15);
  // Release, move the tracker back by 0.5 m: the goal holds (0.4, 0.2, 0.15).
  expect_pos(c.update(pose(1.6, 0.0, 0.05), false, false, pose(0.39, 0.2, 0.15)), 0.4, 0.2, 0.15);
  // Press again at (1.6, 0, 0.05) with the avatar hand measured at (0.39, 0.2, 0.15) (it lagged):
  // motion counts from the hand, so tracker -0.02 y gives (0.39, 0.18, 0.15).
  expect_pos(c.update(pose(1.6, 0.0, 0.05), true, false, pose(0.39, 0.2, 0.15)), 0.39, 0.2, 0.15);
  expect_pos(c.update(pose(1.6, -0.02, 0.05), true, false, pose(0.39, 0.2, 0.15)), 0.39, 0.18, 0.15);
}

TEST(TrackerClutch, RotationIncrementIsAppliedInTheCommonFrame) {
  TrackerClutch c;
  // Avatar hand rotated 90 deg about x; the tracker starts at identity and turns 90 deg about z.
  const Eigen::Isometry3d hand0 = pose(0.0, 0.0, 0.0, rot(M_PI / 2, Eigen::Vector3d::UnitX()));
  c.reset(hand0);
  c.update(pose(0.0, 0.0, 0.0), true, false, hand0);
  const Eigen::Isometry3d& g =
      c.update(pose(0.0, 0.0, 0.0, rot(M_PI / 2, Eigen::Vector3d::UnitZ())), true, false, hand0);
  // R_goal = Rz(90) Rx(90): hand y -> (Rx) z -> (Rz) z; hand x -> x -> y; hand z -> -y -> x.
  const Eigen::Vector3d y = g.linear() * Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x = g.linear() * Eigen::Vector3d::UnitX();
  const Eigen::Vector3d z = g.linear() * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR((y - Eigen::Vector3d(0, 0, 1)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((x - Eigen::Vector3d(0, 1, 0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((z - Eigen::Vector3d(1, 0, 0)).norm(), 0.0, 1e-12);
  // A tracker turned 90 deg about z but pressed already turned: no increment, the hand's own pose.
  TrackerClutch d;
  d.reset(hand0);
  const Eigen::Isometry3d tr = pose(0.5, 0.0, 0.0, rot(M_PI / 2, Eigen::Vector3d::UnitZ()));
  EXPECT_NEAR((d.update(tr, true, false, hand0).linear() - hand0.linear()).norm(), 0.0, 1e-12);
}

TEST(TrackerClutch, ButtonTogglesOnRisingEdgesAndBadTrackerHolds) {
  TrackerClutch c;
  const Eigen::Isometry3d hand0 = pose(0.1, 0.0, 0.0);
  c.reset(hand0);
  EXPECT_FALSE(c.hand_closed());
  c.update(pose(0, 0, 0), false, true, hand0);  // press: closed
  EXPECT_TRUE(c.hand_closed());
  c.update(pose(0, 0, 0), false, true, hand0);  // still held: no toggle
  EXPECT_TRUE(c.hand_closed());
  c.update(pose(0, 0, 0), false, false, hand0);
  c.update(pose(0, 0, 0), false, true, hand0);  // second press: open
  EXPECT_FALSE(c.hand_closed());
  // Clutch held, then the tracker reports NaN: treated as released, goal holds.
  c.update(pose(0, 0, 0), true, false, hand0);
  expect_pos(c.update(pose(0.2, 0, 0), true, false, hand0), 0.3, 0.0, 0.0);
  expect_pos(c.update(pose(NAN, 0, 0), true, false, hand0), 0.3, 0.0, 0.0);
  EXPECT_FALSE(c.engaged());
  // Valid again: a new press from the hand's measured pose (0.1, 0, 0) at tracker (1, 0, 0).
  expect_pos(c.update(pose(1.0, 0, 0), true, false, hand0), 0.1, 0.0, 0.0);
  expect_pos(c.update(pose(1.05, 0, 0), true, false, hand0), 0.15, 0.0, 0.0);
}

// ---- TrackerHold on a one-joint arm worked by hand ----
//
// tests/data/one_joint.urdf: one revolute joint about z carrying a link of 2 kg whose centre of mass
// is 0.5 m out along x, inertia izz 0.1 kg m^2 about it: M = 0.1 + 2 * 0.5^2 = 0.6 kg m^2. At
// dq = 1 rad/s the hold is -M dq / 0.1 s = -6 Nm. Fade 0.5 s at dt 1 ms: the blend moves 0.002 per
// cycle.

namespace {

std::unique_ptr<telemand::rt::ArmModel> one_joint_model() {
  telemand::rt::ArmModelSpec s;
  s.urdf_path = std::string(TELEMAND_SOURCE_DIR) + "/tests/data/one_joint.urdf";
  s.root_link = "base";
  s.base_link = "base";
  s.tip_link = "arm";
  return telemand::rt::ArmModel::load(s);
}

}  // namespace

TEST(TrackerHold, BlendsTowardTheInertiaWeightedDampingHold) {
  using telemand::rt::JointVec;
  const auto model = one_joint_model();
  ASSERT_EQ(model->n_joints(), 1);
  telemand::rt::TrackerHold hold;
  hold.configure(*model, 0.5, 1e-3, false);
  const JointVec q = JointVec::Constant(1, 0.3), dq = JointVec::Constant(1, 1.0);
  const JointVec tau_max = JointVec::Constant(1, 100.0), dtau_max = JointVec::Constant(1, 1e4);  // 10 Nm/cycle
  JointVec tau = JointVec::Constant(1, 4.0);
  hold.update(true, true, q, dq, tau_max, dtau_max, tau);
  EXPECT_NEAR(hold.blend(), 0.002, 1e-15);
  EXPECT_NEAR(tau[0], 0.998 * 4.0 + 0.002 * -6.0, 1e-12);  // 3.98
  // 499 more cycles: blend 1, the hold alone.
  for (int k = 1; k < 500; ++k) {
    tau = JointVec::Constant(1, 4.0);
    hold.update(true, true, q, dq, tau_max, dtau_max, tau);
  }
  EXPECT_NEAR(hold.blend(), 1.0, 1e-12);
  tau = JointVec::Constant(1, 4.0);
  hold.update(true, true, q, dq, tau_max, dtau_max, tau);
  EXPECT_EQ(hold.blend(), 1.0);
  EXPECT_NEAR(tau[0], -6.0, 1e-12);
  // Not tracking: the torque passes unchanged, the blend still moves (here down, hold off).
  tau = JointVec::Constant(1, 4.0);
  hold.update(false, false, q, dq, tau_max, dtau_max, tau);
  EXPECT_EQ(tau[0], 4.0);
  EXPECT_NEAR(hold.blend(), 0.998, 1e-12);
}

TEST(TrackerHold, StartsHeldAndRateLimitsFromTheTorqueSent) {
  using telemand::rt::JointVec;
  const auto model = one_joint_model();
  telemand::rt::TrackerHold hold;
  hold.configure(*model, 0.5, 1e-3, true);
  EXPECT_EQ(hold.blend(), 1.0);
  const JointVec q = JointVec::Constant(1, 0.0), dq = JointVec::Constant(1, 1.0);
  const JointVec tau_max = JointVec::Constant(1, 5.0), dtau_max = JointVec::Constant(1, 1000.0);  // 1 Nm/cycle
  // From 0: -1, -2, ..., -5 (the torque limit), never -6.
  for (int k = 1; k <= 7; ++k) {
    JointVec tau = JointVec::Constant(1, 4.0);
    hold.update(true, true, q, dq, tau_max, dtau_max, tau);
    EXPECT_NEAR(tau[0], -std::min(k, 5), 1e-12) << "cycle " << k;
  }
  // A fault sent 0 Nm: the next limit starts there.
  hold.sent(JointVec::Zero(1));
  JointVec tau = JointVec::Constant(1, 4.0);
  hold.update(true, true, q, dq, tau_max, dtau_max, tau);
  EXPECT_NEAR(tau[0], -1.0, 1e-12);
}
