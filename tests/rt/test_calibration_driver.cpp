// rt::CalibrationDriver's hand-over protocol and rt::calibration_output on the one-joint arm of
// tests/data/one_joint.urdf (hand frame = the link frame on the joint axis), values worked by hand:
// at q = 0.3 rad the hand is Rz(0.3) at the origin; its twist at dq = 0.7 rad/s is (0, 0, 0, 0, 0,
// 0.7); a raw reading equal to the sensor bias with no load is no wrench at all.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>

#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/calibration_driver.hpp"

using namespace telemand::rt;

namespace {

std::unique_ptr<ArmModel> one_joint_model() {
  ArmModelSpec s;
  s.urdf_path = std::string(TELEMAND_SOURCE_DIR) + "/tests/data/one_joint.urdf";
  s.root_link = "base";
  s.base_link = "base";
  s.tip_link = "arm";
  return ArmModel::load(s);
}

CalibrationCommand command(std::uint64_t id, CalibrationCommand::Kind kind) {
  CalibrationCommand c;
  c.id = id;
  c.kind = kind;
  return c;
}

}  // namespace

TEST(CalibrationDriver, BeginTakesTheArmEndAndAbortHandItBack) {
  const auto model = one_joint_model();
  CalibrationDriver d;
  d.configure(*model, default_joint_motion_params(*model), 1e-3, 15.0);
  const JointVec q = JointVec::Constant(1, 0.3), dq = JointVec::Zero(1), tau_prev = JointVec::Zero(1);
  const Vector6 F = Vector6::Zero();
  JointVec tau = JointVec::Zero(1);
  CalibrationStatus st;
  EXPECT_EQ(d.cycle(0, q, dq, 0, F, tau_prev, tau), CalibrationDriver::Cycle::kInactive);
  EXPECT_FALSE(d.take_status(st));

  d.post(command(1, CalibrationCommand::kBegin));
  EXPECT_EQ(d.cycle(1'000'000, q, dq, 1, F, tau_prev, tau), CalibrationDriver::Cycle::kActive);
  EXPECT_TRUE(d.active());
  ASSERT_TRUE(d.take_status(st));
  EXPECT_EQ(st.id, 1u);
  EXPECT_EQ(st.result, CalibrationStatus::kDone);
  EXPECT_EQ(st.q_rad[0], 0.3);
  // At rest on its reference: the joint impedance commands no torque.
  EXPECT_NEAR(tau[0], 0.0, 1e-12);
  EXPECT_EQ(d.cycle(2'000'000, q, dq, 2, F, tau_prev, tau), CalibrationDriver::Cycle::kActive);

  d.post(command(2, CalibrationCommand::kEnd));
  EXPECT_EQ(d.cycle(3'000'000, q, dq, 3, F, tau_prev, tau), CalibrationDriver::Cycle::kReleased);
  ASSERT_TRUE(d.take_status(st));
  EXPECT_EQ(st.id, 2u);
  EXPECT_EQ(st.result, CalibrationStatus::kDone);
  EXPECT_EQ(d.cycle(4'000'000, q, dq, 4, F, tau_prev, tau), CalibrationDriver::Cycle::kInactive);

  // A fault while active: the pending command fails, the next cycle hands the arm back.
  d.post(command(3, CalibrationCommand::kBegin));
  EXPECT_EQ(d.cycle(5'000'000, q, dq, 5, F, tau_prev, tau), CalibrationDriver::Cycle::kActive);
  ASSERT_TRUE(d.take_status(st));
  d.fault();
  ASSERT_TRUE(d.take_status(st));
  EXPECT_EQ(st.result, CalibrationStatus::kFailed);
  EXPECT_EQ(st.failure, CalibrationStatus::kArmFault);
  EXPECT_EQ(d.cycle(6'000'000, q, dq, 6, F, tau_prev, tau), CalibrationDriver::Cycle::kReleased);
  EXPECT_EQ(d.cycle(7'000'000, q, dq, 7, F, tau_prev, tau), CalibrationDriver::Cycle::kInactive);
}

TEST(CalibrationOutput, TheCommandAsTheCmdTermAndTheMeasuredHandAsGoal) {
  const auto model = one_joint_model();
  FtCalibration ft;
  ft.bias_force_N = Eigen::Vector3d(1.0, 2.0, 3.0);
  ft.bias_torque_Nm = Eigen::Vector3d(0.1, 0.2, 0.3);
  Vector6 F_raw;
  F_raw << 1.0, 2.0, 3.0, 0.1, 0.2, 0.3;
  const JointVec q = JointVec::Constant(1, 0.3), dq = JointVec::Constant(1, 0.7), tau = JointVec::Constant(1, 1.5);
  Jacobian J;
  J.setZero(6, 1);
  ControllerOutput out;
  for (auto& t : out.terms) t = JointVec::Constant(1, 9.0);
  out.fresh = true;
  out.torque_was_nonfinite = true;
  calibration_output(*model, ft, q, dq, F_raw, tau, J, out);
  EXPECT_EQ(out.tau_Nm[0], 1.5);
  for (int t = 0; t < kNumTerms; ++t) {
    EXPECT_EQ(out.terms[static_cast<std::size_t>(t)][0], t == telemand::shm::kTermCmd ? 1.5 : 0.0) << "term " << t;
  }
  EXPECT_EQ(out.alpha[0], 1.0);
  EXPECT_EQ(out.beta, 1.0);
  const Eigen::Matrix3d R = out.T_common_hand.linear();
  EXPECT_NEAR(R(0, 0), std::cos(0.3), 1e-12);
  EXPECT_NEAR(R(1, 0), std::sin(0.3), 1e-12);
  EXPECT_NEAR(R(2, 2), 1.0, 1e-12);
  EXPECT_NEAR(out.T_common_hand.translation().norm(), 0.0, 1e-12);
  EXPECT_TRUE(out.T_common_goal.isApprox(out.T_common_hand));
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(out.V_common_hand[i], 0.0, 1e-12) << i;
  EXPECT_NEAR(out.V_common_hand[5], 0.7, 1e-12);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(out.F_hand[i], 0.0, 1e-12) << i;
    EXPECT_EQ(out.F_feedback_hand[i], 0.0);
  }
  EXPECT_FALSE(out.fresh);
  EXPECT_FALSE(out.torque_was_nonfinite);
  EXPECT_EQ(out.state, telemand::shm::ArmState::kHolding);
  EXPECT_STREQ(out.reason, "F/T calibration: the arm visits the calibration poses, teleoperation paused");
}
