// AvatarController: the goal-velocity feedforward across the initialisation fade (docs/control.md,
// state machine). The goal moves at a constant twist V from the first command on; the arm is held
// still (q fixed, dq = 0) and the spring switched off (S = 0), so the impedance wrench is the
// damping's alone, F = -D (J dq - g V_goal) = D V_goal (gate g = 1: no contact force), and the hand
// wrench is recovered from the joint torque, F = (J J^T)^-1 J tau (7 joints, J of full rank).
//
// Expected by hand: V_goal = s V with s = t / init_duration_s during the fade, V in tracking. With
// D = diag(80, 80, 80, 4, 4, 4) and V = (0.1 m/s along x, 0.5 rad/s about z), D V = (8, 0, 0, 0, 0,
// 2), |D V| = 8.246 N; per cycle the wrench changes by |D V| dt / 3 s = 2.75 mN, also in the cycle
// tracking begins (a step of |D V| = 8.25 N there without the blend).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/controllers.hpp"

using namespace telemand::rt;
using telemand::shm::ArmState;

TEST(AvatarTrackStart, GoalVelocityBlendsInWithTheFade) {
  ArmModelSpec spec;
  spec.urdf_path = std::string(TELEMAND_SOURCE_DIR) + "/config/urdf/panda_arm.urdf";
  spec.root_link = "panda_link0";
  spec.base_link = "panda_link0";
  spec.tip_link = "palm";
  spec.ft_link = "ft_sensor";
  const auto m = ArmModel::load(spec);
  JointVec q(7);
  q << 0.1, -0.6, 0.2, -2.2, 0.3, 1.7, 0.5;

  AvatarParams p;
  p.stiffness = Matrix6::Zero();
  p.damping = Vector6(80, 80, 80, 4, 4, 4).asDiagonal();
  p.velocity_feedforward = 1.0;
  p.init_duration_s = 3.0;
  p.limits.tau_max_Nm = JointVec::Constant(7, 1e9);
  p.limits.dtau_max_Nm_s = JointVec::Constant(7, 1e12);  // the law itself, not the rate limit
  p.null_space.q_null_rad = q;
  p.null_space.stiffness_Nm_rad = 0.0;
  p.null_space.damping_Nms_rad = 0.0;
  p.safety.enabled = false;
  AvatarController c;
  c.configure(*m, p, 1e-3);
  c.reset(q);

  Jacobian J;
  m->jacobian_root(q, J);
  Eigen::Isometry3d T0;
  m->fk(q, T0);
  Vector6 V;
  V << 0.1, 0.0, 0.0, 0.0, 0.0, 0.5;
  const Vector6 DV(8.0, 0.0, 0.0, 0.0, 0.0, 2.0);
  const double step_bound = DV.norm() * 1e-3 / 3.0;  // 2.75 mN per cycle

  AvatarInput in;
  in.q_rad = q;
  in.dq_rad_s = JointVec::Zero(7);
  in.tau_ext_Nm = JointVec::Zero(7);
  in.command_valid = true;
  ControllerOutput out;
  Vector6 F_prev = Vector6::Zero();
  double max_step = 0.0, step_at_start = 0.0, max_dev = 0.0;
  int k_tracking = -1;
  for (int k = 0; k <= 3100; ++k) {
    const double t = k * 1e-3;
    in.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    in.command_rx_ns = in.now_ns;
    in.T_common_goal = T0;
    in.T_common_goal.translation() += t * V.head<3>();
    in.T_common_goal.linear() = Eigen::AngleAxisd(t * V[5], Eigen::Vector3d::UnitZ()).toRotationMatrix() * T0.linear();
    in.V_common_goal = V;
    c.update(in, out);
    const Vector6 F = (J * J.transpose()).ldlt().solve(J * out.tau_Nm);
    const double s = std::min(1.0, t / 3.0);
    max_dev = std::max(max_dev, (F - s * DV).norm());
    if (k > 0) {
      const double step = (F - F_prev).norm();
      max_step = std::max(max_step, step);
      if (out.state == ArmState::kTracking && k_tracking < 0) {
        k_tracking = k;
        step_at_start = step;
      }
    }
    F_prev = F;
  }
  std::printf(
      "tracking from cycle %d: wrench step there %.4f N, largest per cycle %.4f N (bound %.4f N; "
      "without the blend %.3f N); largest |F - s D V| %.3g N\n",
      k_tracking, step_at_start, max_step, step_bound, DV.norm(), max_dev);
  EXPECT_EQ(k_tracking, 3000);
  EXPECT_LT(max_dev, 1e-9) << "F = s D V in every cycle";
  EXPECT_LE(step_at_start, step_bound * (1.0 + 1e-6));
  EXPECT_LE(max_step, step_bound * (1.0 + 1e-6));
}
