// TrackerClutch on hand-worked poses: the goal follows the tracker's displacement and rotation
// increment only while the clutch is held, from where the avatar hand was at the press.
#include <gtest/gtest.h>

#include <cmath>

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
