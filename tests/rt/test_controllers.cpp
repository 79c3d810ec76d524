// Controllers and their building blocks against independently computed values: hand calculations,
// finite differences of the forward kinematics, analytic filter responses.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/control_common.hpp"
#include "telemand/rt/controllers.hpp"

using namespace telemand::rt;

namespace {

constexpr double kPi = 3.14159265358979323846;

std::unique_ptr<ArmModel> panda() {
  ArmModelSpec s;
  s.urdf_path = std::string(TELEMAND_SOURCE_DIR) + "/config/urdf/panda_arm.urdf";
  s.root_link = "panda_link0";
  s.base_link = "panda_link0";
  s.tip_link = "palm";
  s.ft_link = "ft_sensor";
  return ArmModel::load(s);
}

JointVec q_test() {
  JointVec q(7);
  q << 0.1, -0.6, 0.2, -2.2, 0.3, 1.7, 0.5;
  return q;
}

// Body twist of the hand frame for a joint step, from FK alone: log(T(q)^-1 T(q + h e_i)) / h.
Vector6 fd_body_twist(const ArmModel& m, const JointVec& q, int i, double h) {
  JointVec qp = q, qm = q;
  qp[i] += h;
  qm[i] -= h;
  Eigen::Isometry3d Tp, Tm;
  m.fk(qp, Tp);
  m.fk(qm, Tm);
  Eigen::Isometry3d T0;
  m.fk(q, T0);
  const Eigen::Isometry3d dT = T0.inverse() * Tp;
  const Eigen::Isometry3d dTm = T0.inverse() * Tm;
  Vector6 v;
  v.head<3>() = (dT.translation() - dTm.translation()) / (2 * h);
  const Eigen::AngleAxisd ap(dT.linear()), am(dTm.linear());
  v.tail<3>() = (ap.angle() * ap.axis() - am.angle() * am.axis()) / (2 * h);
  return v;
}

}  // namespace

TEST(RotationError, AxisAngleByHand) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d e = rotation_error(R, Eigen::Matrix3d::Identity());
  EXPECT_NEAR(e.x(), 0.0, 1e-12);
  EXPECT_NEAR(e.y(), 0.0, 1e-12);
  EXPECT_NEAR(e.z(), 0.7, 1e-12);
  // Error is the rotation from goal to current, expressed in the common frame.
  const Eigen::Matrix3d G = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector3d e2 = rotation_error(R * G, G);
  EXPECT_NEAR((e2 - Eigen::Vector3d(0, 0, 0.7)).norm(), 0.0, 1e-12);
}

TEST(RotationError, LargeRotationsStayWellDefined) {
  // 179 deg about a tilted axis: magnitude 179 deg, axis preserved; 181 deg becomes 179 deg the other way.
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, 3).normalized();
  const double a179 = 179.0 * kPi / 180.0;
  const Eigen::Vector3d e = rotation_error(Eigen::AngleAxisd(a179, axis).toRotationMatrix(), Eigen::Matrix3d::Identity());
  EXPECT_NEAR(e.norm(), a179, 1e-9);
  EXPECT_NEAR(e.normalized().dot(axis), 1.0, 1e-9);
  const Eigen::Vector3d e181 =
      rotation_error(Eigen::AngleAxisd(181.0 * kPi / 180.0, axis).toRotationMatrix(), Eigen::Matrix3d::Identity());
  EXPECT_NEAR(e181.norm(), a179, 1e-9);
  EXPECT_NEAR(e181.normalized().dot(axis), -1.0, 1e-9);
}

TEST(Wrench, TransformByHand) {
  // Sensor 5 cm along z of the hand frame, same orientation: a 1 N force along x at the sensor
  // gives a torque p x f = (0, 0.05, 0) Nm about the hand origin.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0, 0, 0.05);
  Vector6 F;
  F << 1, 0, 0, 0, 0, 0;
  const Vector6 Fh = transform_wrench(F, T);
  EXPECT_NEAR((Fh - (Vector6() << 1, 0, 0, 0, 0.05, 0).finished()).norm(), 0.0, 1e-12);
  // A rotation of 90 deg about z turns x into y.
  T.linear() = Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation().setZero();
  const Vector6 Fr = transform_wrench(F, T);
  EXPECT_NEAR((Fr - (Vector6() << 0, 1, 0, 0, 0, 0).finished()).norm(), 0.0, 1e-12);
}

TEST(Wrench, CorrectionRemovesBiasAndLoad) {
  FtCalibration cal;
  cal.bias_force_N = Eigen::Vector3d(0.5, -0.3, 1.2);
  cal.bias_torque_Nm = Eigen::Vector3d(0.01, 0.02, -0.03);
  cal.load_mass_kg = 1.3;
  cal.load_com_sensor_m = Eigen::Vector3d(0.01, 0.0, 0.08);
  // Sensor tilted: gravity along -x of the sensor. Load force m g = (-12.753, 0, 0) N; its torque
  // c x f = (0.01, 0, 0.08) x (-12.753, 0, 0) = (0, -1.02024, 0) Nm.
  const Eigen::Vector3d g(-9.81, 0, 0);
  const double f = 1.3 * 9.81;
  Vector6 raw;
  raw << 0.5 - f, -0.3, 1.2, 0.01, 0.02 - 0.08 * f, -0.03;
  // Plus an external push of 2 N along z.
  raw[2] += 2.0;
  const Vector6 F = correct_wrench(raw, cal, g, Eigen::Isometry3d::Identity());
  EXPECT_NEAR((F - (Vector6() << 0, 0, 2, 0, 0, 0).finished()).norm(), 0.0, 1e-12);
}

TEST(TorqueLimit, ValueRateAndNonFinite) {
  JointVec tau(3), prev(3), max(3), rate(3);
  tau << 100, -0.5, std::nan("");
  prev << 0, 0, 0.2;
  max << 87, 87, 12;
  rate << 1000, 1000, 1000;
  EXPECT_FALSE(limit_torque(tau, prev, max, rate, 1e-3));
  EXPECT_DOUBLE_EQ(tau[0], 1.0);    // rate: 1000 Nm/s * 1 ms
  EXPECT_DOUBLE_EQ(tau[1], -0.5);
  EXPECT_DOUBLE_EQ(tau[2], 0.2);    // NaN replaced by the previous command
  JointVec t2(1), p2(1), m2(1), r2(1);
  t2 << 20;
  p2 << 11.9;
  m2 << 12;
  r2 << 1e6;
  EXPECT_TRUE(limit_torque(t2, p2, m2, r2, 1e-3));
  EXPECT_DOUBLE_EQ(t2[0], 12.0);
}

TEST(LowPass, FirstOrderStepResponse) {
  LowPass<1> lp;
  const double fc = 15.0, dt = 1e-3;
  lp.configure(fc, dt);
  lp.reset(Eigen::Matrix<double, 1, 1>::Zero());
  const Eigen::Matrix<double, 1, 1> one = Eigen::Matrix<double, 1, 1>::Ones();
  for (int k = 1; k <= 50; ++k) {
    lp.update(one);
    // Exact discretisation: y_k = 1 - exp(-2 pi fc k dt).
    EXPECT_NEAR(lp.value()[0], 1.0 - std::exp(-2 * kPi * fc * k * dt), 1e-12);
  }
}

// A non-finite sample is skipped: the output holds and the step response goes on as if the bad
// sample never came (y_k = 1 - exp(-2 pi fc (k - 1) dt) after one skipped cycle).
TEST(LowPass, NonFiniteSampleIsSkippedAndTheFilterRecovers) {
  LowPass<1> lp;
  const double fc = 15.0, dt = 1e-3;
  lp.configure(fc, dt);
  lp.reset(Eigen::Matrix<double, 1, 1>::Zero());
  const Eigen::Matrix<double, 1, 1> one = Eigen::Matrix<double, 1, 1>::Ones();
  const Eigen::Matrix<double, 1, 1> nan = Eigen::Matrix<double, 1, 1>::Constant(std::nan(""));
  for (int k = 1; k <= 10; ++k) lp.update(one);
  const double y10 = lp.value()[0];
  lp.update(nan);
  EXPECT_EQ(lp.value()[0], y10);
  for (int k = 11; k <= 40; ++k) {
    lp.update(one);
    EXPECT_NEAR(lp.value()[0], 1.0 - std::exp(-2 * kPi * fc * k * dt), 1e-12) << k;
  }
  // Unprimed: a NaN first sample does not prime the filter; the first finite one does.
  LowPass<1> fresh;
  fresh.configure(fc, dt);
  fresh.update(nan);
  fresh.update(one);
  EXPECT_EQ(fresh.value()[0], 1.0);
}

TEST(NullSpace, ProjectionProducesNoHandWrench) {
  auto m = panda();
  Jacobian J;
  m->jacobian_root(q_test(), J);
  JointVec tau0(7), tau(7);
  tau0 << 1, -2, 3, 0.5, -1, 2, 0.3;
  project_null_space(J, tau0, 0.0, tau);
  // A null-space torque is explained by no wrench: (J J^T)^-1 J tau = 0, i.e. J tau = 0 here.
  EXPECT_LT((J * tau).norm(), 1e-9);
  // Projection is idempotent.
  JointVec tau2(7);
  project_null_space(J, tau, 0.0, tau2);
  EXPECT_LT((tau2 - tau).norm(), 1e-9);
}

TEST(OperatorController, CommandTorqueIsVirtualWorkOfTheHandWrench) {
  auto m = panda();
  OperatorParams p;
  p.limits.tau_max_Nm = m->limits().tau_max_Nm;
  p.limits.dtau_max_Nm_s = JointVec::Constant(7, 1e9);
  p.feedback_gain = 0.0;
  OperatorController c;
  c.configure(*m, nullptr, p, 1e-3);
  const JointVec q = q_test();
  c.reset(q);
  // A pure push in the hand frame; sensor = hand frame orientation offset from the URDF.
  Vector6 F_hand;
  F_hand << 3, -2, 5, 0.2, -0.1, 0.05;
  OperatorInput in;
  in.q_rad = q;
  in.dq_rad_s = JointVec::Zero(7);
  // Raw reading that corrects to F_hand: sensor wrench = inverse transform (no bias, no load).
  in.F_sensor_raw = transform_wrench(F_hand, m->T_hand_sensor().inverse());
  ControllerOutput out;
  c.update(in, out);
  ASSERT_EQ(out.state, telemand::shm::ArmState::kTracking);
  EXPECT_LT((out.F_hand - F_hand).norm(), 1e-9);
  for (int i = 0; i < 7; ++i) {
    // tau_i = F · (body twist per unit dq_i), the twist from finite differences of FK.
    const double expected = F_hand.dot(fd_body_twist(*m, q, i, 1e-6));
    EXPECT_NEAR(out.terms[telemand::shm::kTermCmd][i], expected, 1e-5) << "joint " << i;
    EXPECT_NEAR(out.tau_Nm[i], expected, 1e-5);  // only term at rest (null term pulls to q_null = 0 stiffness)
  }
}

TEST(OperatorController, FeedbackFadesInAndOut) {
  auto m = panda();
  OperatorParams p;
  p.limits.tau_max_Nm = m->limits().tau_max_Nm;
  p.limits.dtau_max_Nm_s = JointVec::Constant(7, 1e9);
  p.feedback_gain = 2.0;
  p.feedback_fade_s = 0.1;
  p.feedback_timeout_s = 0.1;
  OperatorController c;
  c.configure(*m, nullptr, p, 1e-3);
  c.reset(q_test());
  OperatorInput in;
  in.q_rad = q_test();
  in.dq_rad_s = JointVec::Zero(7);
  in.F_avatar_hand << 0, 0, 10, 0, 0, 0;
  in.feedback_valid = true;
  ControllerOutput out;
  // Fresh feedback every cycle: after 50 ms the scale is 0.5, after 100 ms it is 1 (gain 2 -> 20 N).
  for (int k = 1; k <= 150; ++k) {
    in.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    in.feedback_rx_ns = in.now_ns;
    c.update(in, out);
    if (k == 50) { EXPECT_NEAR(out.F_feedback_hand[2], 10.0, 1e-9); }
    if (k == 150) { EXPECT_NEAR(out.F_feedback_hand[2], 20.0, 1e-9); }
  }
  // Feedback stops arriving: stale after 100 ms, then fades out over 100 ms.
  const std::uint64_t last_rx = in.feedback_rx_ns;
  for (int k = 151; k <= 400; ++k) {
    in.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    c.update(in, out);
    if (k == 250) { EXPECT_NEAR(out.F_feedback_hand[2], 20.0, 1e-9) << "still fresh at exactly 100 ms"; }
    if (k == 300) { EXPECT_NEAR(out.F_feedback_hand[2], 10.0, 1e-9); }
    if (k == 400) { EXPECT_NEAR(out.F_feedback_hand[2], 0.0, 1e-9); }
  }
  (void)last_rx;
}

namespace {
AvatarParams avatar_params(const ArmModel& m) {
  AvatarParams p;
  p.stiffness = Matrix6::Zero();
  p.stiffness.diagonal() << 1000, 1200, 800, 50, 40, 30;
  p.damping = Matrix6::Identity() * 10;
  p.limits.tau_max_Nm = JointVec::Constant(7, 1e9);
  p.limits.dtau_max_Nm_s = JointVec::Constant(7, 1e12);
  p.null_space.q_null_rad = JointVec::Zero(7);
  (void)m;
  return p;
}
}  // namespace

TEST(AvatarController, ImpedanceTorqueIsGradientOfTheSpringEnergy) {
  auto m = panda();
  AvatarController c;
  c.configure(*m, avatar_params(*m), 1e-3);
  const JointVec q = q_test();
  c.reset(q);
  Eigen::Isometry3d T0;
  m->fk(q, T0);
  // Goal 2 cm away in translation only (orientation equal): V = 1/2 dp^T S dp, tau = -dV/dq.
  AvatarInput in;
  in.q_rad = q;
  in.dq_rad_s = JointVec::Zero(7);
  in.command_valid = true;
  in.T_common_goal = T0;
  in.T_common_goal.translation() += Eigen::Vector3d(0.02, -0.01, 0.015);
  ControllerOutput out;
  // Run through the 3 s initialisation at rest; tracking afterwards uses the goal directly.
  for (int k = 0; k <= 3100; ++k) {
    in.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    in.command_rx_ns = in.now_ns;
    c.update(in, out);
  }
  ASSERT_EQ(out.state, telemand::shm::ArmState::kTracking);
  const Eigen::Vector3d s(1000, 1200, 800);
  auto energy = [&](const JointVec& qq) {
    Eigen::Isometry3d T;
    m->fk(qq, T);
    const Eigen::Vector3d d = T.translation() - in.T_common_goal.translation();
    const Eigen::Vector3d r = rotation_error(T.linear(), in.T_common_goal.linear());
    const Eigen::Vector3d sr(50, 40, 30);
    return 0.5 * d.dot(s.cwiseProduct(d)) + 0.5 * r.dot(sr.cwiseProduct(r));
  };
  for (int i = 0; i < 7; ++i) {
    JointVec qp = q, qm = q;
    qp[i] += 1e-6;
    qm[i] -= 1e-6;
    const double expected = -(energy(qp) - energy(qm)) / 2e-6;
    EXPECT_NEAR(out.terms[telemand::shm::kTermCmd][i], expected, 2e-3 * std::max(1.0, std::abs(expected))) << "joint " << i;
  }
}

TEST(AvatarController, HoldAfter100msAndLinearInitialisationFade) {
  auto m = panda();
  AvatarController c;
  c.configure(*m, avatar_params(*m), 1e-3);
  const JointVec q = q_test();
  c.reset(q);
  Eigen::Isometry3d T0;
  m->fk(q, T0);
  AvatarInput in;
  in.q_rad = q;
  in.dq_rad_s = JointVec::Zero(7);
  ControllerOutput out;
  in.now_ns = 0;
  c.update(in, out);
  EXPECT_EQ(out.state, telemand::shm::ArmState::kIdle);
  // First command at t = 1 s, 10 cm ahead: initialising; halfway (1.5 s later) the goal in use is
  // the midpoint, after 3 s it is the goal.
  in.command_valid = true;
  in.T_common_goal = T0;
  in.T_common_goal.translation() += Eigen::Vector3d(0.1, 0, 0);
  for (int k = 1000; k <= 4100; ++k) {
    in.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    in.command_rx_ns = in.now_ns;
    c.update(in, out);
    if (k == 1000) { EXPECT_EQ(out.state, telemand::shm::ArmState::kInitialising); }
    if (k == 2500) {
      EXPECT_NEAR((out.T_common_goal.translation() - (T0.translation() + Eigen::Vector3d(0.05, 0, 0))).norm(), 0.0, 1e-9);
    }
  }
  EXPECT_EQ(out.state, telemand::shm::ArmState::kTracking);
  // Commands stop at 4.1 s: at 4.2 s (exactly 100 ms) still tracking, one cycle later holding.
  const std::uint64_t last = in.command_rx_ns;
  in.now_ns = last + 100'000'000;
  c.update(in, out);
  EXPECT_EQ(out.state, telemand::shm::ArmState::kTracking);
  in.now_ns = last + 101'000'000;
  c.update(in, out);
  EXPECT_EQ(out.state, telemand::shm::ArmState::kHolding);
  // Holding keeps the pose measured when the hold began (here: the unchanged q), not the stale goal.
  EXPECT_NEAR((out.T_common_goal.translation() - T0.translation()).norm(), 0.0, 1e-12);
  // A command again: initialising from the current pose.
  in.command_rx_ns = in.now_ns + 1'000'000;
  in.now_ns = in.command_rx_ns;
  c.update(in, out);
  EXPECT_EQ(out.state, telemand::shm::ArmState::kInitialising);
}

namespace {
// An arm at rest at q with commands toward T_goal.
AvatarInput at_rest(const JointVec& q, const Eigen::Isometry3d& T_goal) {
  AvatarInput in;
  in.q_rad = q;
  in.dq_rad_s = JointVec::Zero(q.size());
  in.command_valid = true;
  in.T_common_goal = T_goal;
  return in;
}
// Runs an avatar controller through its 3 s initialisation at rest to tracking.
void track(AvatarController& c, AvatarInput& in, ControllerOutput& out, int cycles = 3100) {
  for (int k = 0; k <= cycles; ++k) {
    in.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    in.command_rx_ns = in.now_ns;
    c.update(in, out);
  }
}
// Translational Jacobian column i of the hand origin by central differences of FK (independent
// of ArmModel::jacobian_root).
Eigen::Vector3d fd_dp_dq(const ArmModel& m, const JointVec& q, int i) {
  JointVec qp = q, qm = q;
  qp[i] += 1e-6;
  qm[i] -= 1e-6;
  Eigen::Isometry3d Tp, Tm;
  m.fk(qp, Tp);
  m.fk(qm, Tm);
  return (Tp.translation() - Tm.translation()) / 2e-6;
}
}  // namespace

// safety.push_budget: the spring wrench is scaled by the largest factor that keeps its force under
// budget·force_N and its joint torques under budget·torque_fraction·effort (Panda efforts from
// panda_arm.urdf, typed here: 87 on joints 1-4, 12 on 5-7). Two goals 10 cm away: along x and
// along -z; for each the factor by hand from the FD Jacobian, and the impedance torque = factor · J^T F.
TEST(AvatarController, PushBudgetKeepsTheSpringUnderTheSafetyThresholds) {
  auto m = panda();
  const JointVec q = q_test();
  Eigen::Isometry3d T0;
  m->fk(q, T0);
  const double effort[7] = {87, 87, 87, 87, 12, 12, 12};
  bool torque_bound_seen = false;
  for (const Eigen::Vector3d& offset : {Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(0, 0, -0.1)}) {
    AvatarParams p = avatar_params(*m);
    p.stiffness = Matrix6::Identity() * 1000.0;
    p.safety.force_N = 80.0;
    p.safety.torque_fraction = 0.9;
    p.safety.push_budget = 0.8;
    AvatarController c;
    c.configure(*m, p, 1e-3);
    c.reset(q);
    Eigen::Isometry3d T_goal = T0;
    T_goal.translation() += offset;
    AvatarInput in = at_rest(q, T_goal);
    ControllerOutput out;
    track(c, in, out);
    ASSERT_EQ(out.state, telemand::shm::ArmState::kTracking);
    const Eigen::Vector3d F = 1000.0 * offset;  // spring force toward the goal, 100 N
    double s = 0.8 * 80.0 / F.norm();           // 0.64
    const double s_force = s;
    for (int i = 0; i < 7; ++i) {
      const double t = std::abs(fd_dp_dq(*m, q, i).dot(F));
      s = std::min(s, 0.8 * 0.9 * effort[i] / t);
    }
    torque_bound_seen = torque_bound_seen || s < s_force - 1e-6;
    std::printf("goal offset (%.2f %.2f %.2f): factor %.4f (force alone %.4f)\n", offset.x(), offset.y(), offset.z(), s,
                s_force);
    EXPECT_NEAR(out.push_budget_scale, s, 1e-6);
    for (int i = 0; i < 7; ++i) {
      const double expected = s * fd_dp_dq(*m, q, i).dot(F);
      EXPECT_NEAR(out.terms[telemand::shm::kTermCmd][i], expected, 1e-4 * std::max(1.0, std::abs(expected))) << i;
      EXPECT_LE(std::abs(out.terms[telemand::shm::kTermCmd][i]), 0.8 * 0.9 * effort[i] + 1e-6) << i;
    }
    // Budget 0: the full spring.
    p.safety.push_budget = 0.0;
    c.set_params(p, 0.0);
    in.now_ns += 1'000'000;
    in.command_rx_ns = in.now_ns;
    c.update(in, out);
    EXPECT_EQ(out.push_budget_scale, 1.0);
    EXPECT_NEAR(out.terms[telemand::shm::kTermCmd][1], fd_dp_dq(*m, q, 1).dot(F), 1e-3);
  }
  EXPECT_TRUE(torque_bound_seen) << "neither goal made a joint torque the binding limit";
}

// feedforward_fade_*: at the goal (no spring), the impedance force is D·(ff·V_goal) along the goal
// velocity. Contact force 4 N with the gate at 2..6 N: target 0.5, reached at the drop rate
// (1 per 20 ms: 0.95 after one cycle, 0.5 after ten); contact gone: back at 1 per 200 ms.
TEST(AvatarController, FeedforwardFadesOutInContactAndBack) {
  auto m = panda();
  const JointVec q = q_test();
  Eigen::Isometry3d T0;
  m->fk(q, T0);
  AvatarParams p = avatar_params(*m);
  // (Rotational damping 1 Nms/rad: within the Panda wrist's bound, docs/control.md "Damping and
  // the control period", so D is used as given.)
  p.damping = Vector6(10, 10, 10, 1, 1, 1).asDiagonal();
  p.velocity_feedforward = 1.0;
  p.feedforward_fade_start_N = 2.0;
  p.feedforward_fade_end_N = 6.0;
  AvatarController c;
  c.configure(*m, p, 1e-3);
  c.reset(q);
  AvatarInput in = at_rest(q, T0);
  in.V_common_goal << 0.1, 0, 0, 0, 0, 0;  // the goal moves at 0.1 m/s along x (held in place here)
  ControllerOutput out;
  track(c, in, out);
  ASSERT_EQ(out.state, telemand::shm::ArmState::kTracking);
  auto expect_ff = [&](double ff, const char* when) {
    EXPECT_NEAR(out.feedforward_gate, ff, 1e-9) << when;
    const Eigen::Vector3d F = 10.0 * ff * Eigen::Vector3d(0.1, 0, 0);
    for (int i = 0; i < 7; ++i) {
      EXPECT_NEAR(out.terms[telemand::shm::kTermCmd][i], fd_dp_dq(*m, q, i).dot(F), 1e-6) << when << " joint " << i;
    }
  };
  auto step = [&](int n) {
    for (int k = 0; k < n; ++k) {
      in.now_ns += 1'000'000;
      in.command_rx_ns = in.now_ns;
      c.update(in, out);
    }
  };
  expect_ff(1.0, "free");
  in.F_ext_root << 0, 4.0, 0, 0, 0, 0;  // 4 N, the arm estimate
  step(1);
  expect_ff(0.95, "1 ms into contact");
  step(9);
  expect_ff(0.5, "10 ms into contact");
  step(50);
  expect_ff(0.5, "60 ms into contact");
  // The wrist sensor counts too: 8 N raw (no bias, no load configured) -> target 0.
  in.F_sensor_raw << 0, 0, 8.0, 0, 0, 0;
  step(10);
  expect_ff(0.0, "8 N on the wrist sensor");
  in.F_ext_root.setZero();
  in.F_sensor_raw.setZero();
  step(100);
  expect_ff(0.5, "100 ms after the contact");
  step(100);
  expect_ff(1.0, "200 ms after the contact");
  // Gate off (end 0): full feedforward at any contact force.
  p.feedforward_fade_end_N = 0.0;
  c.set_params(p, 0.0);
  in.F_ext_root << 0, 30.0, 0, 0, 0, 0;
  step(50);
  expect_ff(1.0, "gate off");
}
