// sim_ode arms: FCI-like torque interface with gravity compensation, dynamics against the arm
// model's mass matrix, joint limits, command faults.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "sim_test_util.hpp"

namespace telemand::test {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// (a) Zero command: the backend's gravity compensation (arm model incl. the hand) holds every
// arm still, in both worlds at once.
TEST(SimOdeArm, GravityCompensatedArmsHoldStill) {
  SimConfig cfg({panda_arm("operator_left"), panda_arm("operator_right"), panda_arm("avatar_left"),
                 panda_arm("avatar_right"), test_arm("extra", "operator", {0.3, 0.6, 0.9, 0.2, -0.8, 0.1})});
  auto b = cfg.load();
  Lockstep clock(*b);
  std::vector<std::unique_ptr<rt::ArmModel>> models;
  std::vector<Eigen::Isometry3d> T0;
  for (std::size_t i = 0; i < 5; ++i) {
    models.push_back(cfg.model(i));
    Eigen::Isometry3d T;
    models[i]->fk(joint_vec(cfg.spec(i).q.data(), models[i]->n_joints()), T);
    T0.push_back(T);
  }
  double max_dq_deg = 0.0, max_dp_mm = 0.0;
  for (int k = 0; k < 2000; ++k) {
    ASSERT_EQ(clock.step(), TM_OK);
    for (std::uint32_t i = 0; i < 5; ++i) {
      tm_arm_state s{};
      ASSERT_EQ(b->read_arm(i, s), TM_OK);
      const int n = static_cast<int>(s.n_joints);
      for (int j = 0; j < n; ++j) max_dq_deg = std::max(max_dq_deg, std::abs(s.q_rad[j] - cfg.spec(i).q[static_cast<std::size_t>(j)]) / kDeg);
      Eigen::Isometry3d T;
      models[i]->fk(joint_vec(s.q_rad, n), T);
      max_dp_mm = std::max(max_dp_mm, (T.translation() - T0[i].translation()).norm() * 1e3);
    }
  }
  EXPECT_LT(max_dq_deg, 0.1);
  EXPECT_LT(max_dp_mm, 1.0);
  RecordProperty("max_dq_deg", std::to_string(max_dq_deg));
  RecordProperty("max_dp_mm", std::to_string(max_dp_mm));
}

// Joint velocities after one step, from rest, under a torque command.
rt::JointVec velocity_after_one_step(const SimConfig& cfg, const rt::JointVec& tau) {
  auto b = cfg.load();
  Lockstep clock(*b);
  EXPECT_EQ(b->write_arm(0, command(tau)), TM_OK);
  clock.step();
  tm_arm_state s{};
  b->read_arm(0, s);
  return joint_vec(s.dq_rad_s, static_cast<int>(s.n_joints));
}

// (d) A torque on one joint from rest: ddq = M(q)^-1 tau, M from the arm model (KDL, same URDF,
// independent of the ODE bodies). The zero-torque run is subtracted so that only the commanded
// torque's effect is compared.
void check_acceleration(const ArmSpec& spec, int joint, double torque) {
  SimConfig cfg({spec}, std::string("arm: {friction: none}\n") + kNoTable);
  auto model = cfg.model(0);
  const int n = model->n_joints();
  const rt::JointVec q0 = joint_vec(spec.q.data(), n);
  rt::JointVec tau = rt::JointVec::Zero(n);
  const rt::JointVec dq_zero = velocity_after_one_step(cfg, tau);
  tau(joint) = torque;
  const rt::JointVec dq_tau = velocity_after_one_step(cfg, tau);
  const rt::JointVec ddq_sim = (dq_tau - dq_zero) / 1e-3;
  rt::JointMat M;
  model->mass(q0, M);
  const Eigen::MatrixXd Md = M;
  const Eigen::VectorXd ddq_model = Md.ldlt().solve(Eigen::VectorXd(tau));
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(ddq_sim(i), ddq_model(i), 0.005 * ddq_model.cwiseAbs().maxCoeff()) << "joint " << i;
  }
  EXPECT_NEAR(ddq_sim(joint), ddq_model(joint), 0.005 * std::abs(ddq_model(joint)));
}

TEST(SimOdeArm, TorqueFromRestGivesMassMatrixAcceleration) {
  check_acceleration(test_arm("one", "avatar", {0.3, 0.6, 0.9, 0.2, -0.8, 0.1}), 2, 2.0);
  check_acceleration(test_arm("one", "avatar", {0.3, 0.6, 0.9, 0.2, -0.8, 0.1}), 5, 0.05);
  check_acceleration(panda_arm("avatar_left"), 3, 5.0);
  check_acceleration(panda_arm("operator_right"), 0, 3.0);
}

TEST(SimOdeArm, JointStopsHoldAtUrdfLimits) {
  // Test arm joint 2 (j3, limits +-2.6) driven hard against its upper limit.
  SimConfig cfg({test_arm("one", "avatar", {0.0, 0.0, 2.3, 0.0, 0.0, 0.0})}, std::string("arm: {friction: none}\n") + kNoTable);
  auto b = cfg.load();
  Lockstep clock(*b);
  rt::JointVec tau = rt::JointVec::Zero(6);
  tau(2) = 20.0;
  double q_max = 0.0;
  for (int k = 0; k < 1000; ++k) {
    b->write_arm(0, command(tau));
    clock.step();
    tm_arm_state s{};
    b->read_arm(0, s);
    q_max = std::max(q_max, s.q_rad[2]);
  }
  EXPECT_GT(q_max, 2.55);
  EXPECT_LT(q_max, 2.6 + 0.02);

  // Panda joint 6 spans [-0.0175, 3.7525] rad, more than ODE's (-pi, pi] hinge range: the
  // simulation must still report angles above pi correctly.
  ArmSpec p = panda_arm("avatar_left");
  p.q[5] = 3.6;
  SimConfig cfg6({p});
  auto b6 = cfg6.load();
  Lockstep clock6(*b6);
  for (int k = 0; k < 10; ++k) clock6.step();
  tm_arm_state s{};
  b6->read_arm(0, s);
  EXPECT_NEAR(s.q_rad[5], 3.6, 1e-3);
}

TEST(SimOdeArm, TorqueIsClampedToTheEffortLimit) {
  // Command + gravity compensation is limited to the URDF effort (j6: 10 Nm): 1000 Nm accelerate
  // exactly like the command that makes the sum 10 Nm.
  const ArmSpec spec = test_arm("one", "avatar", {0.3, 0.6, 0.9, 0.2, -0.8, 0.1});
  SimConfig cfg({spec}, std::string("arm: {friction: none}\n") + kNoTable);
  rt::JointVec g;
  cfg.model(0)->gravity(joint_vec(spec.q.data(), 6), g);
  rt::JointVec tau = rt::JointVec::Zero(6);
  tau(5) = 10.0 - g(5);
  const rt::JointVec at_limit = velocity_after_one_step(cfg, tau);
  tau(5) = 1000.0;
  const rt::JointVec beyond = velocity_after_one_step(cfg, tau);
  EXPECT_GT(at_limit(5), 0.1);
  EXPECT_NEAR(beyond(5), at_limit(5), 1e-6 * std::abs(at_limit(5)));
}

TEST(SimOdeArm, NonFiniteCommandFaultsAndGivesZeroTorque) {
  SimConfig cfg({test_arm("one", "avatar", {0.3, 0.6, 0.9, 0.2, -0.8, 0.1})}, kNoTable);
  auto b = cfg.load();
  Lockstep clock(*b);
  rt::JointVec tau = rt::JointVec::Zero(6);
  tau(1) = 5.0;
  ASSERT_EQ(b->write_arm(0, command(tau)), TM_OK);
  tau(3) = std::nan("");
  EXPECT_EQ(b->write_arm(0, command(tau)), TM_FAULT);
  EXPECT_EQ(clock.step(), TM_DEGRADED);  // the simulation reports the rejected command
  for (int k = 0; k < 199; ++k) clock.step();
  tm_arm_state s{};
  b->read_arm(0, s);
  // Zero command with gravity compensation: the arm stays where it was (the 5 Nm were dropped).
  EXPECT_NEAR(s.q_rad[1], 0.6, 1e-3);
  // Wrong joint count is refused too.
  tm_arm_command c = command(rt::JointVec::Zero(5));
  EXPECT_EQ(b->write_arm(0, c), TM_FAULT);
  EXPECT_EQ(b->write_arm(7, command(rt::JointVec::Zero(6))), TM_FAULT);
}

TEST(SimOdeArm, LostCommandsKeepTheLastTorque) {
  const ArmSpec spec = test_arm("one", "avatar", {0.3, 0.6, 0.9, 0.2, -0.8, 0.1});
  SimConfig cfg({spec}, kNoTable);
  rt::JointVec tau = rt::JointVec::Zero(6);
  tau(0) = 1.5;
  auto every = cfg.load();
  auto once = cfg.load();
  Lockstep c1(*every), c2(*once);
  once->write_arm(0, command(tau));
  for (int k = 0; k < 50; ++k) {
    every->write_arm(0, command(tau));
    c1.step();
    c2.step();
  }
  tm_arm_state s1{}, s2{};
  every->read_arm(0, s1);
  once->read_arm(0, s2);
  EXPECT_GT(s1.dq_rad_s[0], 0.01);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(s1.q_rad[i], s2.q_rad[i]);
}

TEST(SimOdeArm, MeasuredTorqueIsGravityPlusCommand) {
  // At rest: tau_measured = tau_cmd + g(q) (friction is zero at zero speed).
  const ArmSpec spec = panda_arm("avatar_right");
  SimConfig cfg({spec}, "arm: {tau_measured_noise_Nm: 0}\n");
  auto b = cfg.load();
  auto model = cfg.model(0);
  Lockstep clock(*b);
  rt::JointVec tau = rt::JointVec::Zero(7);
  tau(4) = 0.5;
  b->write_arm(0, command(tau));
  clock.step();
  tm_arm_state s{};
  b->read_arm(0, s);
  rt::JointVec g;
  model->gravity(joint_vec(spec.q.data(), 7), g);  // host model without load; add the hand's
  // The host model here has no end-effector load configured, but the chain to the palm contains
  // the hand inertials, so g is the full gravity torque.
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(s.tau_measured_Nm[i], g(i) + tau(i), 1e-6 + 1e-3 * std::abs(g(i))) << i;
}

TEST(SimOdeArm, StartConfigurationOutsideTheLimitsIsRefused) {
  SimConfig cfg({test_arm("one", "avatar", {0.0, -2.5, 0.0, 0.0, 0.0, 0.0})});
  try {
    cfg.load();
    FAIL();
  } catch (const plugins::PluginError& e) {
    EXPECT_NE(std::string(e.what()).find("arm 'one': q_initial[1] = -2.500000 outside joint 'j2' limits [-1.800000, 2.000000]"),
              std::string::npos)
        << e.what();
  }
}

TEST(SimOdeArm, UnknownLinkIsNamed) {
  ArmSpec a = test_arm("one", "avatar", {0, 0, 0, 0, 0, 0});
  a.base = "bsae";
  SimConfig cfg({a});
  try {
    cfg.load();
    FAIL();
  } catch (const plugins::PluginError& e) {
    EXPECT_NE(std::string(e.what()).find("arm 'one'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("bsae"), std::string::npos) << e.what();
  }
}

TEST(SimOdeArm, ReadsBeforeTheFirstStepGiveTheStartConfiguration) {
  SimConfig cfg({panda_arm("operator_left")});
  auto b = cfg.load();
  tm_arm_state s{};
  ASSERT_EQ(b->read_arm(0, s), TM_OK);
  EXPECT_EQ(s.n_joints, 7u);
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(s.q_rad[i], kOperatorLeftQ[static_cast<std::size_t>(i)], 1e-9);
}

}  // namespace
}  // namespace telemand::test
