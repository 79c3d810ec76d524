// The full force-feedback controllers (docs/control.md), term by term, against values computed independently of the
// controller code: the paper's formulas evaluated by hand, finite differences of the forward
// kinematics for Jacobian transposes, an SVD pseudo-inverse for the avatar-model mapping, the
// analytic DFT amplitude of a sinusoid for the observer, the safety thresholds by hand.
#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <cmath>
#include <string>

#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/control_common.hpp"
#include "telemand/rt/controllers.hpp"

using namespace telemand::rt;
using telemand::shm::ArmState;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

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

// Body twist of the hand frame per unit joint velocity i, from FK alone (central differences).
Vector6 fd_body_twist(const ArmModel& m, const JointVec& q, int i, double h = 1e-6) {
  JointVec qp = q, qm = q;
  qp[i] += h;
  qm[i] -= h;
  Eigen::Isometry3d Tp, Tm, T0;
  m.fk(qp, Tp);
  m.fk(qm, Tm);
  m.fk(q, T0);
  const Eigen::Isometry3d dT = T0.inverse() * Tp, dTm = T0.inverse() * Tm;
  Vector6 v;
  v.head<3>() = (dT.translation() - dTm.translation()) / (2 * h);
  const Eigen::AngleAxisd ap(dT.linear()), am(dTm.linear());
  v.tail<3>() = (ap.angle() * ap.axis() - am.angle() * am.axis()) / (2 * h);
  return v;
}

OperatorParams operator_params(const ArmModel& m) {
  OperatorParams p;
  p.limits.tau_max_Nm = JointVec::Constant(7, 1e9);
  p.limits.dtau_max_Nm_s = JointVec::Constant(7, 1e12);
  p.null_space.q_null_rad = JointVec::Zero(7);
  p.feedback_fade_s = 0.0;  // feedback applies at once (the fade has its own test)
  (void)m;
  return p;
}

// The paper's hyperbolic law by hand: gamma (1/d - 1/t) inside the threshold.
double hyperbolic(double gamma, double d, double t) { return d < t ? gamma * (1.0 / d - 1.0 / t) : 0.0; }
// alpha = max(0, min(1, 2 min(d_p/t_p, d_v/t_v) - 1)).
double alpha_formula(double d_p, double t_p, double d_v, double t_v) {
  return std::max(0.0, std::min(1.0, 2.0 * std::min(d_p / t_p, d_v / t_v) - 1.0));
}

}  // namespace

TEST(OperatorFull, AlphaScalesCommandAndLimitTorqueAddsNearALimit) {
  auto m = panda();
  OperatorParams p = operator_params(*m);
  p.feedback_gain = 0.0;
  p.limit_avoidance.gamma_p_Nm_rad = 2.0;
  p.limit_avoidance.tau_max_Nm = 100.0;  // the clamp is not under test here
  OperatorController c;
  c.configure(*m, nullptr, p, 1e-3);
  JointVec q = q_test();
  const JointLimits& lim = m->limits();
  q[3] = lim.q_max_rad[3] - 5.0 * kDeg;  // joint 4: 5 deg from its upper limit -> alpha 0
  q[5] = lim.q_min_rad[5] + 7.5 * kDeg;  // joint 6: 7.5 deg from its lower limit -> alpha 0.5
  c.reset(q);
  Vector6 F_hand;
  F_hand << 4, -3, 6, 0.3, -0.2, 0.1;
  OperatorInput in;
  in.q_rad = q;
  in.dq_rad_s = JointVec::Zero(7);
  in.F_sensor_raw = transform_wrench(F_hand, m->T_hand_sensor().inverse());
  ControllerOutput out;
  c.update(in, out);
  const double t_p = 10.0 * kDeg, t_v = 40.0 * kDeg;
  for (int i = 0; i < 7; ++i) {
    const double d_lo = q[i] - lim.q_min_rad[i], d_hi = lim.q_max_rad[i] - q[i];
    const double d_p = std::min(d_lo, d_hi);
    const double d_v = lim.dq_max_rad_s[i];  // at rest
    const double a = alpha_formula(d_p, t_p, d_v, t_v);
    const double lo = (d_lo <= d_hi ? 1.0 : -1.0) * hyperbolic(2.0, d_p, t_p);
    const double cmd = F_hand.dot(fd_body_twist(*m, q, i));
    EXPECT_NEAR(out.alpha[i], a, 1e-9) << "joint " << i;
    EXPECT_NEAR(out.terms[telemand::shm::kTermLimitOp][i], lo, 1e-9) << "joint " << i;
    // Coriolis is zero at rest, null stiffness zero, no feedback: tau = alpha cmd + tau_lo.
    EXPECT_NEAR(out.tau_Nm[i], a * cmd + lo, 1e-5) << "joint " << i;
  }
  EXPECT_NEAR(out.alpha[3], 0.0, 1e-12);
  EXPECT_NEAR(out.alpha[5], 0.5, 1e-9);
  // By hand: 2 (1/5deg - 1/10deg) = 2 * 5.7296 = 11.459 Nm, pushing joint 4 down (negative).
  EXPECT_NEAR(out.terms[telemand::shm::kTermLimitOp][3], -2.0 * (1.0 / (5 * kDeg) - 1.0 / (10 * kDeg)), 1e-9);
  EXPECT_NEAR(out.terms[telemand::shm::kTermLimitOp][3], -11.459, 1e-3);
}

TEST(OperatorFull, VelocityLimitTermOpposesFastMotionAndAlphaFollowsDv) {
  auto m = panda();
  OperatorParams p = operator_params(*m);
  p.feedback_gain = 0.0;
  p.limit_avoidance.gamma_v_Nm_rad_s = 3.0;
  OperatorController c;
  c.configure(*m, nullptr, p, 1e-3);
  const JointVec q = q_test();
  c.reset(q);
  JointVec dq = JointVec::Zero(7);
  const double dq_max = m->limits().dq_max_rad_s[1];  // 2.175 rad/s
  dq[1] = dq_max - 15.0 * kDeg;                        // d_v = 15 deg/s < t_v = 40 deg/s
  OperatorInput in;
  in.q_rad = q;
  in.dq_rad_s = dq;
  ControllerOutput out;
  c.update(in, out);
  const double d_v = 15.0 * kDeg;
  EXPECT_NEAR(out.terms[telemand::shm::kTermLimitOp][1], -hyperbolic(3.0, d_v, 40.0 * kDeg), 1e-9);
  EXPECT_NEAR(out.alpha[1], alpha_formula(1.0, 10 * kDeg, d_v, 40 * kDeg), 1e-12);  // 2*(15/40)-1 < 0 -> 0
  EXPECT_EQ(out.alpha[1], 0.0);
}

TEST(OperatorFull, ForceDifferenceShowsContactTheWristSensorMisses) {
  auto m = panda();
  OperatorParams p = operator_params(*m);
  p.feedback_gain = 2.0;
  p.observer.enabled = false;
  p.force_difference.cutoff_hz = 2.0;
  OperatorController c;
  c.configure(*m, nullptr, p, 1e-3);
  const JointVec q = q_test();
  c.reset(q);
  OperatorInput in;
  in.q_rad = q;
  in.dq_rad_s = JointVec::Zero(7);
  in.feedback_valid = true;
  // The avatar arm's estimate sees 10 N pushing its forearm (hand-frame z), its wrist sensor 0.
  in.F_ext_avatar_hand << 0, 0, 10, 0, 0, 0;
  ControllerOutput out;
  // Both filters start primed at their first sample: a constant input has no transient.
  for (int k = 1; k <= 100; ++k) {
    in.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    in.feedback_rx_ns = in.now_ns;
    c.update(in, out);
    ASSERT_NEAR(out.F_diff_hand.z(), 10.0, 1e-12);
  }
  // A step after priming: f_panda goes from 10 to 25 N: after 0.5 s, 15 (1 - exp(-2 pi 2 0.5)).
  in.F_ext_avatar_hand[2] = 25.0;
  for (int k = 1; k <= 500; ++k) {
    in.now_ns += 1'000'000;
    in.feedback_rx_ns = in.now_ns;
    c.update(in, out);
  }
  // First-order low-pass, exact discretisation: y_k = y_{k-1} + a (x - y_{k-1}), a = 1 - exp(-2 pi f T).
  const double a = 1.0 - std::exp(-2.0 * kPi * 2.0 * 1e-3);
  const double expected = 10.0 + 15.0 * (1.0 - std::pow(1.0 - a, 500));
  EXPECT_NEAR(out.F_diff_hand.z(), expected, 1e-9);
  // tau_diff = J^T [k_f f_diff; 0]: virtual work of a pure hand force of 2 * f_diff.
  Vector6 F;
  F << 0, 0, 2.0 * expected, 0, 0, 0;
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(out.terms[telemand::shm::kTermDiff][i], F.dot(fd_body_twist(*m, q, i)), 1e-5) << "joint " << i;
  }
}

TEST(OperatorFull, ObserverRemovesFeedbackOfAnOscillationWithinTheRateLimit) {
  auto m = panda();
  OperatorParams p = operator_params(*m);
  p.feedback_gain = 1.0;
  OperatorController c;
  c.configure(*m, nullptr, p, 1e-3);
  const JointVec q = q_test();
  c.reset(q);
  OperatorInput in;
  in.q_rad = q;
  in.dq_rad_s = JointVec::Zero(7);
  in.feedback_valid = true;
  ControllerOutput out;
  // 5 N amplitude exactly at the default bin 3 of 512 at 1 kHz (5.859375 Hz, the paper's "ca. 5.7 Hz"):
  // |X_3| = A N / 4 = 640 > 500, so the
  // beta target is 0 once the window is full; beta may fall 1/800 per sample: 0 within 0.8 s after
  // v crosses v_min (163 -> A N/4 with A = 1.27 N: a quarter of the window in, since the Hann window
  // weights the newest samples little; certainly within one window).
  const double f_hz = 3.0 / 0.512;
  int k_zero = -1;
  for (int k = 1; k <= 3000; ++k) {
    in.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    in.feedback_rx_ns = in.now_ns;
    in.F_avatar_hand[2] = 5.0 * std::sin(2.0 * kPi * f_hz * k * 1e-3);
    c.update(in, out);
    if (out.beta == 0.0 && k_zero < 0) k_zero = k;
  }
  ASSERT_GT(k_zero, 0) << "beta never reached 0";
  EXPECT_LE(k_zero, 512 + 800) << "within one window plus the 0.8 s removal time";
  EXPECT_GE(k_zero, 800) << "not faster than the rate limit allows";
  EXPECT_NEAR(out.observer_v, 640.0, 640.0 * 0.01);
  // beta = 0: the feedback torque contributes nothing to the total.
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(out.tau_Nm[i], out.terms[telemand::shm::kTermCmd][i] + out.terms[telemand::shm::kTermLimitOp][i] +
                                   out.terms[telemand::shm::kTermNull][i] + out.terms[telemand::shm::kTermCoriolis][i],
                1e-9);
  }
  // The oscillation stops: beta returns to 1, no faster than 1.7 s.
  int k_one = -1;
  for (int k = 3001; k <= 7000; ++k) {
    in.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    in.feedback_rx_ns = in.now_ns;
    in.F_avatar_hand[2] = 0.0;
    c.update(in, out);
    if (out.beta == 1.0 && k_one < 0) k_one = k;
  }
  ASSERT_GT(k_one, 0);
  EXPECT_GE(k_one - 3000, 1700);
}

TEST(OperatorFull, PredictiveModelTorqueIsTheRangeProjectionOfTheAvatarLimitTorque) {
  auto op = panda();
  auto av = panda();  // same kinematics on both sides: the hand poses correspond one to one
  OperatorParams p = operator_params(*op);
  p.feedback_gain = 0.0;
  p.limit_avoidance_enabled = false;
  p.predictive.map_lambda = 1e-7;  // (nearly) the exact pseudo-inverse, compared with an SVD
  p.predictive.limit_avoidance.gamma_p_Nm_rad = 1.5;
  p.predictive.limit_avoidance.tau_max_Nm = 100.0;
  OperatorController c;
  c.configure(*op, av.get(), p, 1e-3);
  JointVec q = q_test();
  q[3] = av->limits().q_max_rad[3] - 4.0 * kDeg;
  c.reset(q);
  OperatorInput in;
  in.q_rad = q;
  in.dq_rad_s = JointVec::Zero(7);
  in.feedback_valid = true;
  in.avatar_q_valid = true;
  in.q_avatar_rad = q;  // the avatar is where the operator is: IK converges at the seed
  ControllerOutput out;
  in.now_ns = 1'000'000;
  in.feedback_rx_ns = in.now_ns;
  c.update(in, out);
  ASSERT_EQ(out.ik_status, 0u);
  EXPECT_EQ(out.ik_iterations, 0u);
  EXPECT_LT((out.q_model_rad - q).norm(), 1e-9);
  // tau_la_model by hand: joint 4 only, -1.5 (1/4deg - 1/10deg).
  Eigen::VectorXd tau_model = Eigen::VectorXd::Zero(7);
  tau_model[3] = -hyperbolic(1.5, 4.0 * kDeg, 10.0 * kDeg);
  // J_hand from finite differences of FK; tau_la = J^T pinv(J^T) tau_model (SVD pseudo-inverse).
  Eigen::MatrixXd J(6, 7);
  for (int i = 0; i < 7; ++i) J.col(i) = fd_body_twist(*av, q, i);
  const Eigen::MatrixXd JT = J.transpose();
  const Eigen::VectorXd W = JT.jacobiSvd(Eigen::ComputeThinU | Eigen::ComputeThinV).solve(tau_model);
  const Eigen::VectorXd expected = JT * W;
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(out.terms[telemand::shm::kTermLimitAvatar][i], expected[i], 1e-4 * std::max(1.0, std::abs(expected[i])))
        << "joint " << i;
  }
  // The projection keeps the part that a hand wrench can make; joint 4 keeps most of its torque.
  EXPECT_LT(out.terms[telemand::shm::kTermLimitAvatar][3], 0.0);
}

TEST(OperatorFull, PredictiveModelOffWithoutAvatarJoints) {
  auto op = panda();
  auto av = panda();
  OperatorController c;
  c.configure(*op, av.get(), operator_params(*op), 1e-3);
  c.reset(q_test());
  OperatorInput in;
  in.q_rad = q_test();
  in.dq_rad_s = JointVec::Zero(7);
  ControllerOutput out;
  c.update(in, out);
  EXPECT_EQ(out.ik_status, 3u);
  EXPECT_EQ(out.terms[telemand::shm::kTermLimitAvatar].norm(), 0.0);
}

namespace {

AvatarParams avatar_params() {
  AvatarParams p;
  p.stiffness = Matrix6::Identity() * 500;
  p.stiffness.diagonal().tail<3>().setConstant(30);
  p.damping = Matrix6::Identity() * 10;
  p.limits.tau_max_Nm = JointVec::Constant(7, 1e9);
  p.limits.dtau_max_Nm_s = JointVec::Constant(7, 1e12);
  p.null_space.q_null_rad = JointVec::Zero(7);
  p.init_duration_s = 3.0;
  p.safety.filter_hz = 1000.0;  // thresholds under test; the filter has its own test
  return p;
}

struct AvatarRun {
  std::unique_ptr<ArmModel> m = panda();
  AvatarController c;
  AvatarInput in;
  ControllerOutput out;
  Eigen::Isometry3d T0;
  std::uint64_t k = 0;
  explicit AvatarRun(const AvatarParams& p) {
    c.configure(*m, p, 1e-3);
    c.reset(q_test());
    m->fk(q_test(), T0);
    in.q_rad = q_test();
    in.dq_rad_s = JointVec::Zero(7);
    in.tau_ext_Nm = JointVec::Zero(7);
    in.command_valid = true;
    in.T_common_goal = T0;
  }
  void step(int cycles) {
    for (int i = 0; i < cycles; ++i) {
      in.now_ns = ++k * 1'000'000;
      in.command_rx_ns = in.now_ns;
      c.update(in, out);
    }
  }
};

}  // namespace

TEST(AvatarFull, ForceOverThresholdStopsAndHoldsUntilAcknowledged) {
  AvatarParams p = avatar_params();
  p.safety.force_N = 80.0;
  AvatarRun r(p);
  r.step(3100);
  ASSERT_EQ(r.out.state, ArmState::kTracking);
  // 79 N: no stop. 81 N (estimate): stop, with the value and the limit in the reason.
  r.in.F_ext_root << 0, 0, 79, 0, 0, 0;
  r.step(1);
  EXPECT_EQ(r.out.state, ArmState::kTracking);
  r.in.F_ext_root << 0, 45, 67.6, 0, 0, 0;  // |F| = sqrt(45^2 + 67.6^2) = 81.2 N
  for (int i = 0; i < 20 && r.out.state != ArmState::kStopped; ++i) r.step(1);
  ASSERT_EQ(r.out.state, ArmState::kStopped);
  EXPECT_EQ(r.out.stop_reason, telemand::shm::StopReason::kForce);
  // filter_hz 1 kHz: a = 1 - exp(-2 pi) = 0.99813 per sample; from 79 N toward 81.21 N the filtered
  // value passes 80 N in the first sample: 79.0 + 0.99813 (81.21 - 79.0) = 81.20 N (after the
  // vector mix of (0,0,79) and (0,45,67.6)): |(0, 44.916, 67.62)| = 81.18 N.
  EXPECT_EQ(std::string(r.out.reason), "safety stop: hand force 81.18 N (arm estimate) > 80.00 N");
  // Stopped: it holds the pose it had at the stop, whatever the commands say.
  r.in.F_ext_root.setZero();
  r.in.T_common_goal.translation() += Eigen::Vector3d(0.1, 0, 0);
  r.step(2000);
  EXPECT_EQ(r.out.state, ArmState::kStopped);
  EXPECT_LT((r.out.T_common_goal.translation() - r.T0.translation()).norm(), 1e-12);
  EXPECT_STREQ(r.out.reason, "");
  // Acknowledged: holding for one cycle, then (commands fresh) the 3 s fade, then tracking.
  r.c.acknowledge();
  r.step(1);
  EXPECT_EQ(r.out.state, ArmState::kHolding);
  EXPECT_EQ(std::string(r.out.reason), "safety stop acknowledged");
  r.step(1);
  EXPECT_EQ(r.out.state, ArmState::kInitialising);
  EXPECT_EQ(std::string(r.out.reason), "command again: initialisation fade");
  r.step(1499);
  EXPECT_EQ(r.out.state, ArmState::kInitialising);
  EXPECT_NEAR((r.out.T_common_goal.translation() - (r.T0.translation() + Eigen::Vector3d(0.05, 0, 0))).norm(), 0.0, 1e-4);
  r.step(1600);
  EXPECT_EQ(r.out.state, ArmState::kTracking);
  EXPECT_EQ(r.out.stop_reason, telemand::shm::StopReason::kForce) << "the latest stop stays reported";
}

TEST(AvatarFull, WristSensorForceTorqueAndVelocityThresholds) {
  {
    AvatarParams p = avatar_params();
    p.safety.force_N = 50.0;
    AvatarRun r(p);
    r.step(100);
    // The wrist sensor (bias-free here) reads 60 N along its z: stop, reason names the sensor.
    Vector6 F_hand;
    F_hand << 0, 0, 60, 0, 0, 0;
    r.in.F_sensor_raw = transform_wrench(F_hand, r.m->T_hand_sensor().inverse());
    r.step(1);
    EXPECT_EQ(r.out.state, ArmState::kStopped);
    EXPECT_EQ(std::string(r.out.reason), "safety stop: hand force 60.00 N (wrist sensor) > 50.00 N");
  }
  {
    AvatarParams p = avatar_params();
    p.safety.torque_fraction = 0.5;
    AvatarRun r(p);
    r.step(100);
    // Joint 6 effort limit 12 Nm: 0.5 * 12 = 6 Nm; 6.5 Nm trips.
    r.in.tau_ext_Nm[5] = -6.5;
    r.step(1);
    EXPECT_EQ(r.out.state, ArmState::kStopped);
    EXPECT_EQ(r.out.stop_reason, telemand::shm::StopReason::kTorque);
    EXPECT_EQ(std::string(r.out.reason), "safety stop: external torque joint 6 6.49 Nm > 6.00 Nm");
  }
  {
    AvatarParams p = avatar_params();
    p.safety.velocity_fraction = 0.9;
    AvatarRun r(p);
    r.step(100);
    // Joint 1 velocity limit 2.175 rad/s: 0.9 * 2.175 = 1.9575; 2.0 trips.
    r.in.dq_rad_s[0] = 1.95;
    r.step(1);
    EXPECT_NE(r.out.state, ArmState::kStopped);
    r.in.dq_rad_s[0] = 2.0;
    r.step(1);
    EXPECT_EQ(r.out.state, ArmState::kStopped);
    EXPECT_EQ(r.out.stop_reason, telemand::shm::StopReason::kVelocity);
    EXPECT_EQ(std::string(r.out.reason), "safety stop: velocity joint 1 2.00 rad/s > 1.96 rad/s");
  }
}

TEST(AvatarFull, AutomaticRestartAfterTheConfiguredTime) {
  AvatarParams p = avatar_params();
  p.safety.auto_restart_s = 0.5;
  AvatarRun r(p);
  r.step(200);
  r.in.F_ext_root << 200, 0, 0, 0, 0, 0;
  r.step(1);
  ASSERT_EQ(r.out.state, ArmState::kStopped);
  r.in.F_ext_root.setZero();
  r.step(499);
  EXPECT_EQ(r.out.state, ArmState::kStopped) << "499 ms after the stop";
  r.step(1);
  EXPECT_EQ(r.out.state, ArmState::kHolding) << "500 ms: automatic restart";
  EXPECT_EQ(std::string(r.out.reason), "safety stop: automatic restart");
  r.step(1);
  EXPECT_EQ(r.out.state, ArmState::kInitialising);
}

TEST(AvatarFull, ContactImpulseIsFilteredASustainedForceIsNot) {
  AvatarParams p = avatar_params();
  p.safety.force_N = 80.0;
  p.safety.filter_hz = 20.0;
  AvatarRun r(p);
  r.step(100);
  // A 1 ms impulse of 300 N: the 20 Hz low-pass (a = 1 - exp(-2 pi 20 / 1000) = 0.1181) makes it
  // 35.4 N: no stop.
  r.in.F_ext_root << 0, 0, 300, 0, 0, 0;
  r.step(1);
  r.in.F_ext_root.setZero();
  r.step(50);
  EXPECT_NE(r.out.state, ArmState::kStopped);
  // A sustained 100 N: filtered 100 (1 - 0.8819^k) passes 80 N at k = ceil(ln 0.2 / ln 0.8819) = 13.
  r.in.F_ext_root << 0, 0, 100, 0, 0, 0;
  int k = 0;
  while (r.out.state != ArmState::kStopped && k < 100) {
    r.step(1);
    ++k;
  }
  const double a = 1.0 - std::exp(-2.0 * kPi * 20.0 * 1e-3);
  const int expected = static_cast<int>(std::ceil(std::log(0.2) / std::log(1.0 - a)));
  EXPECT_EQ(expected, 13);
  // (the residue of the impulse, 35.4 N decayed over 50 samples to 0.06 N, shifts nothing)
  EXPECT_EQ(k, expected);
}

TEST(AvatarFull, SafetyOffNeverStops) {
  AvatarParams p = avatar_params();
  p.safety.enabled = false;
  AvatarRun r(p);
  r.step(100);
  r.in.F_ext_root << 0, 0, 1000, 0, 0, 0;
  r.in.dq_rad_s[0] = 5.0;
  r.step(10);
  EXPECT_NE(r.out.state, ArmState::kStopped);
}

// The split-deployment link's force-feedback factor (docs/link.md "Acting on it"): it multiplies
// k_f, so F_feedback = k_f g F_avatar. By hand with k_f = 2, F_avatar = (4, -6, 10) N and
// (0.2, 0, -0.4) Nm: g = 1 gives 2 F_avatar, g = 0.5 gives F_avatar itself, g = 0 (and a
// non-finite g) nothing, g = 1.7 is clamped to 1.
TEST(OperatorFull, LinkGainScalesTheDisplayedFeedback) {
  auto m = panda();
  OperatorParams p = operator_params(*m);
  p.feedback_gain = 2.0;
  p.observer.enabled = false;
  p.force_difference.enabled = false;
  OperatorController c;
  c.configure(*m, nullptr, p, 1e-3);
  const JointVec q = q_test();
  c.reset(q);
  OperatorInput in;
  in.q_rad = q;
  in.dq_rad_s = JointVec::Zero(7);
  in.feedback_valid = true;
  in.F_avatar_hand << 4, -6, 10, 0.2, 0, -0.4;
  ControllerOutput out;
  std::uint64_t k = 0;
  auto run = [&](double link_gain) {
    in.link_gain = link_gain;
    in.now_ns = ++k * 1'000'000;
    in.feedback_rx_ns = in.now_ns;
    c.update(in, out);
  };
  EXPECT_EQ(OperatorInput{}.link_gain, 1.0);  // no link (role both): full feedback
  run(1.0);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(out.F_feedback_hand[i], 2.0 * in.F_avatar_hand[i], 1e-12) << i;
  run(0.5);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(out.F_feedback_hand[i], in.F_avatar_hand[i], 1e-12) << i;
  // tau_f = J^T F_feedback: the virtual work of the halved wrench (finite differences of the FK).
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(out.terms[telemand::shm::kTermFeedback][i], in.F_avatar_hand.dot(fd_body_twist(*m, q, i)), 1e-5)
        << "joint " << i;
  }
  run(0.0);
  EXPECT_EQ(out.F_feedback_hand.norm(), 0.0);
  run(std::nan(""));
  EXPECT_EQ(out.F_feedback_hand.norm(), 0.0);
  run(1.7);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(out.F_feedback_hand[i], 2.0 * in.F_avatar_hand[i], 1e-12) << i;
}
