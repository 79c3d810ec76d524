// Hot reload inside the controllers (rt/src/controller_params.cpp, set_params): the ramp's
// interpolation of whole parameter sets against hand-computed midpoints, the checksum's coverage,
// the field lists' completeness, and the avatar's impedance torque moving with the ramped
// stiffness (compared with the torque of a controller configured with the midpoint stiffness).
#include <gtest/gtest.h>

#include "common/alloc_guard.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/controllers.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

using namespace telemand::rt;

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

AvatarParams avatar_params(double k) {
  AvatarParams p;
  p.stiffness = Matrix6::Zero();
  p.stiffness.diagonal() << k, k, k, 50, 40, 30;
  p.damping = Matrix6::Identity() * 10;
  p.limits.tau_max_Nm = JointVec::Constant(7, 1e9);
  p.limits.dtau_max_Nm_s = JointVec::Constant(7, 1e12);
  p.null_space.q_null_rad = JointVec::Zero(7);
  p.safety.enabled = false;
  return p;
}

JointVec q_test() {
  JointVec q(7);
  q << 0.1, -0.6, 0.2, -2.2, 0.3, 1.7, 0.5;
  return q;
}

// Runs an avatar controller at rest to tracking a goal 2 cm away; returns the input.
AvatarInput track(AvatarController& c, const ArmModel& m, ControllerOutput& out) {
  const JointVec q = q_test();
  c.reset(q);
  Eigen::Isometry3d T0;
  m.fk(q, T0);
  AvatarInput in;
  in.q_rad = q;
  in.dq_rad_s = JointVec::Zero(7);
  in.tau_ext_Nm = JointVec::Zero(7);
  in.command_valid = true;
  in.T_common_goal = T0;
  in.T_common_goal.translation() += Eigen::Vector3d(0.02, -0.01, 0.015);
  for (int k = 0; k <= 3100; ++k) {
    in.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    in.command_rx_ns = in.now_ns;
    c.update(in, out);
  }
  return in;
}

}  // namespace

// Direct members of an aggregate: the largest N for which T{x1, ..., xN} compiles, each x
// converting to any member type.
struct AnyField {
  template <class T>
  operator T() const;  // unevaluated only
};
template <class T, class... A>
constexpr std::size_t field_count() {
  if constexpr (requires { T{A{}..., AnyField{}}; }) {
    return field_count<T, A..., AnyField>();
  } else {
    return sizeof...(A);
  }
}

TEST(ControllerParams, FieldListsCoverTheStructs) {
  // rt/src/controller_params.cpp lists these many fields of each struct. A field added to one of
  // them changes its count here: add it to the list there (ramp and checksum), then here.
  EXPECT_EQ(field_count<OperatorParams>(), 13u);
  EXPECT_EQ(field_count<AvatarParams>(), 12u);
  EXPECT_EQ(field_count<NullSpaceParams>(), 4u);
  EXPECT_EQ(field_count<TorqueLimits>(), 2u);
  EXPECT_EQ(field_count<FtCalibration>(), 4u);
  EXPECT_EQ(field_count<LimitAvoidanceParams>(), 7u);
  EXPECT_EQ(field_count<DlsIkParams>(), 8u);
  EXPECT_EQ(field_count<PredictiveModelParams>(), 5u);
  EXPECT_EQ(field_count<ObserverParams>(), 9u);
  EXPECT_EQ(field_count<ForceDifferenceParams>(), 2u);
  EXPECT_EQ(field_count<SafetyParams>(), 7u);
  EXPECT_EQ(field_count<PassivityParams>(), 10u);
  // And the bytes the lists visit (sizeof minus padding, which depends on Eigen's alignment).
  const std::size_t jv = sizeof(JointVec);
  // S, D; velocity_feedforward, the two feedforward_fade forces, command_timeout, init_duration;
  // null space; limits; ft; safety (enabled + force, torque, velocity, auto restart, filter, push
  // budget); passivity (enabled + 9 numbers).
  EXPECT_EQ(listed_param_bytes(AvatarParams{}),
            2 * 288 + 5 * 8 + (jv + 3 * 8) + 2 * jv + (3 * 24 + 8) + (1 + 6 * 8) + (1 + 9 * 8));
}

TEST(ControllerParams, LerpIsLinearForNumbersAndSwitchesDiscreteValues) {
  OperatorParams a, b, out;
  a.feedback_gain = 2.0;
  b.feedback_gain = 1.0;
  a.null_space.q_null_rad = JointVec::Constant(7, 0.0);
  b.null_space.q_null_rad = JointVec::Constant(7, 1.0);
  a.ft.bias_force_N = Eigen::Vector3d(1, 2, 3);
  b.ft.bias_force_N = Eigen::Vector3d(3, 2, 1);
  a.limit_avoidance.t_p_rad = 0.1;
  b.limit_avoidance.t_p_rad = 0.2;
  a.predictive.ik.max_iterations = 10;
  b.predictive.ik.max_iterations = 4;
  a.limit_avoidance_enabled = true;
  b.limit_avoidance_enabled = false;
  param_lerp(a, b, 0.25, out);
  EXPECT_DOUBLE_EQ(out.feedback_gain, 1.75);
  EXPECT_DOUBLE_EQ(out.null_space.q_null_rad[6], 0.25);
  EXPECT_DOUBLE_EQ(out.ft.bias_force_N.x(), 1.5);
  EXPECT_DOUBLE_EQ(out.ft.bias_force_N.z(), 2.5);
  EXPECT_DOUBLE_EQ(out.limit_avoidance.t_p_rad, 0.125);
  EXPECT_EQ(out.predictive.ik.max_iterations, 4);
  EXPECT_FALSE(out.limit_avoidance_enabled);

  AvatarParams c = avatar_params(1000), d = avatar_params(1400), e;
  d.damping(0, 1) = d.damping(1, 0) = 2.0;
  d.safety.force_N = 100.0;
  param_lerp(c, d, 0.5, e);
  EXPECT_DOUBLE_EQ(e.stiffness(1, 1), 1200.0);
  EXPECT_DOUBLE_EQ(e.stiffness(4, 4), 40.0);
  EXPECT_DOUBLE_EQ(e.damping(0, 1), 1.0);
  EXPECT_DOUBLE_EQ(e.safety.force_N, 90.0);
}

TEST(ControllerParams, ChecksumSeesEveryKindOfField) {
  const OperatorParams base;
  const std::uint64_t h = param_checksum(base);
  EXPECT_EQ(param_checksum(base), h);
  auto differs = [&](auto change) {
    OperatorParams p = base;
    change(p);
    return param_checksum(p) != h;
  };
  EXPECT_TRUE(differs([](OperatorParams& p) { p.feedback_gain += 1e-12; }));
  EXPECT_TRUE(differs([](OperatorParams& p) { p.null_space.q_null_rad = JointVec::Zero(7); }));
  EXPECT_TRUE(differs([](OperatorParams& p) { p.ft.load_com_sensor_m.y() = 0.01; }));
  EXPECT_TRUE(differs([](OperatorParams& p) { p.predictive.ik.max_iterations = 11; }));
  EXPECT_TRUE(differs([](OperatorParams& p) { p.observer.enabled = false; }));
  EXPECT_TRUE(differs([](OperatorParams& p) { p.force_difference.cutoff_hz = 3.0; }));
  const AvatarParams av = avatar_params(1000);
  AvatarParams av2 = av;
  av2.stiffness(5, 0) = 1e-9;
  EXPECT_NE(param_checksum(av), param_checksum(av2));
}

TEST(ControllerParams, AvatarTorqueFollowsTheRampedStiffness) {
  auto m = panda();
  AvatarController c, mid;
  c.configure(*m, avatar_params(1000), 1e-3);
  mid.configure(*m, avatar_params(1200), 1e-3);
  ControllerOutput out, out_mid;
  AvatarInput in = track(c, *m, out);
  (void)track(mid, *m, out_mid);
  ASSERT_EQ(out.state, telemand::shm::ArmState::kTracking);

  c.set_params(avatar_params(1400), 1.0);
  EXPECT_DOUBLE_EQ(c.params().stiffness(0, 0), 1000.0);  // the ramp starts from the value in use
  double max_step = 0.0;
  JointVec prev = out.tau_Nm;
  telemand::test::AllocGuard guard;
  for (int k = 0; k < 500; ++k) {
    in.now_ns += 1'000'000;
    in.command_rx_ns = in.now_ns;
    c.update(in, out);
    max_step = std::max(max_step, (out.tau_Nm - prev).cwiseAbs().maxCoeff());
    prev = out.tau_Nm;
  }
  if (telemand::test::AllocGuard::kActive) {
    EXPECT_EQ(guard.allocations(), 0u);
  }
  // Half-way: the stiffness of a controller configured with 1200 N/m, and the same torque at the
  // same pose (every other term is equal: at rest, same goal).
  EXPECT_NEAR(c.params().stiffness(0, 0), 1200.0, 1e-9);
  AvatarInput in_mid = in;
  mid.update(in_mid, out_mid);
  EXPECT_LT((out.tau_Nm - out_mid.tau_Nm).cwiseAbs().maxCoeff(), 1e-9) << (out.tau_Nm - out_mid.tau_Nm).transpose();
  // The per-cycle change stays tiny: 400 N/m over 1 s at a 2.7 cm error is 0.011 N per cycle.
  EXPECT_LT(max_step, 0.02);
  for (int k = 0; k < 600; ++k) {
    in.now_ns += 1'000'000;
    in.command_rx_ns = in.now_ns;
    c.update(in, out);
  }
  EXPECT_DOUBLE_EQ(c.params().stiffness(2, 2), 1400.0);
}

TEST(ControllerParams, OperatorKeepsItsObserverAndFilterSettings) {
  auto m = panda();
  OperatorController c;
  OperatorParams p;
  p.limits.tau_max_Nm = JointVec::Constant(7, 1e9);
  p.limits.dtau_max_Nm_s = JointVec::Constant(7, 1e12);
  p.null_space.q_null_rad = JointVec::Zero(7);
  c.configure(*m, nullptr, p, 1e-3);
  c.reset(q_test());
  OperatorParams q = p;
  q.feedback_gain = 1.0;
  q.observer.window_length = 256;
  q.force_difference.cutoff_hz = 9.0;
  q.predictive.velocity_cutoff_hz = 1.0;
  c.set_params(q, 0.0);  // at once
  EXPECT_DOUBLE_EQ(c.params().feedback_gain, 1.0);
  EXPECT_EQ(c.params().observer.window_length, 512);
  EXPECT_DOUBLE_EQ(c.params().force_difference.cutoff_hz, p.force_difference.cutoff_hz);
  EXPECT_DOUBLE_EQ(c.params().predictive.velocity_cutoff_hz, p.predictive.velocity_cutoff_hz);
}
