// The safe states of both controllers on the light wrist of
// tests/data/arm6.urdf in a closed loop with the arm's own rigid-body model as the plant
// (M(q) ddq + C(q, dq) dq = tau, gravity compensated as by the backend; semi-implicit Euler at the
// 1 kHz control period, torque held over the period, as the simulation steps it).
//
// arm6's joint 6 turns link6 alone about its own axis (CoM on the axis): M_66 = izz = 2e-4 kg m².
// The Cartesian rotational damping 4 Nms/rad acts on it in full (the tool point lies on the axis,
// so the joint only rotates the hand: J_6 = [0; z_6]): dt·d/M_66 = 1e-3·4/2e-4 = 20 of the
// joint's velocity per cycle, v_k+1 = -19 v_k. The operator's hold damping 8 Nms/rad: 40. A stable
// damper needs under 2; one that never reverses a velocity, at most 1.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "common/alloc_guard.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/control_common.hpp"
#include "telemand/rt/controllers.hpp"

using namespace telemand::rt;
using telemand::shm::ArmState;

TELEMAND_DEFINE_ALLOC_GUARD();

namespace {

constexpr double kDt = 1e-3;

std::unique_ptr<ArmModel> arm6() {
  ArmModelSpec s;
  s.urdf_path = std::string(TELEMAND_SOURCE_DIR) + "/tests/data/arm6.urdf";
  s.root_link = "base_link";
  s.base_link = "base_link";
  s.tip_link = "tool";
  return ArmModel::load(s);
}

JointVec q_arm6() {
  JointVec q(6);
  q << 0.0, 0.3, 0.5, 0.0, 0.4, 0.0;  // tests/daemon/test_config.cpp's arm6 start
  return q;
}

// The plant: one 1 ms step of M ddq + C dq = tau.
void plant_step(const ArmModel& m, const JointVec& tau, JointVec& q, JointVec& dq) {
  JointMat M;
  m.mass(q, M);
  JointVec c;
  m.coriolis(q, dq, c);
  const JointVec ddq = M.llt().solve(tau - c);
  dq += kDt * ddq;
  q += kDt * dq;
}

double kinetic_energy(const ArmModel& m, const JointVec& q, const JointVec& dq) {
  JointMat M;
  m.mass(q, M);
  return 0.5 * dq.dot(M * dq);
}

// What a stable safe state shows from a disturbed start: the kinetic energy never exceeds the
// start's (a passive spring-damper only takes energy out) and is nearly gone after 0.5 s, and no
// joint's velocity reverses on two consecutive cycles (the spring's own oscillation reverses it
// at most every few cycles). Counts and prints the worst figures.
struct Stability {
  double ke0 = 0.0, ke_max = 0.0, ke_end = 0.0;
  int double_flips = 0;  // cycles where some joint's velocity reversed for the second cycle in a row
  double max_dtau_Nm = 0.0;
};

template <class Cycle>
Stability run_closed_loop(const ArmModel& m, JointVec q, JointVec dq, int cycles, Cycle&& cycle) {
  Stability st;
  st.ke0 = kinetic_energy(m, q, dq);
  JointVec dq_prev = dq, dq_prev2 = dq;
  JointVec tau_prev = JointVec::Zero(m.n_joints());
  for (int k = 0; k < cycles; ++k) {
    const JointVec tau = cycle(k, q, dq);
    if (k > 0) st.max_dtau_Nm = std::max(st.max_dtau_Nm, (tau - tau_prev).cwiseAbs().maxCoeff());
    tau_prev = tau;
    plant_step(m, tau, q, dq);
    st.ke_max = std::max(st.ke_max, kinetic_energy(m, q, dq));
    for (Eigen::Index i = 0; i < dq.size(); ++i) {
      const bool flip1 = dq[i] * dq_prev[i] < 0.0 && std::abs(dq[i]) > 1e-4;
      const bool flip0 = dq_prev[i] * dq_prev2[i] < 0.0 && std::abs(dq_prev[i]) > 1e-4;
      if (flip1 && flip0) {
        ++st.double_flips;
        break;
      }
    }
    dq_prev2 = dq_prev;
    dq_prev = dq;
  }
  st.ke_end = kinetic_energy(m, q, dq);
  return st;
}

}  // namespace

// The avatar's safety stop on arm6 (the shipped gains): initialising at the first cycle, stopped by
// a velocity over a low threshold at the second, then holding the pose measured there for 1 s.
TEST(SafeStateLightWrist, Arm6AvatarStopIsStable) {
  const auto m = arm6();
  AvatarParams p;
  p.stiffness = Vector6(1000, 1000, 1000, 60, 60, 60).asDiagonal();
  p.damping = Vector6(80, 80, 80, 4, 4, 4).asDiagonal();
  p.null_space.q_null_rad = q_arm6();
  p.null_space.stiffness_Nm_rad = 5.0;
  p.null_space.damping_Nms_rad = 1.0;
  p.limits.tau_max_Nm = m->limits().tau_max_Nm;
  p.limits.dtau_max_Nm_s = JointVec::Constant(6, 1000.0);
  p.safety.velocity_fraction = 0.01;  // 0.03 rad/s on joint 6: the disturbance below trips it
  AvatarController c;
  c.configure(*m, p, kDt);
  c.reset(q_arm6());
  JointVec dq0 = JointVec::Zero(6);
  dq0 << 0.05, -0.05, 0.05, 0.1, -0.1, 0.5;
  AvatarInput in;
  in.tau_ext_Nm = JointVec::Zero(6);
  in.command_valid = true;  // commands for the start pose: idle -> initialising, then the stop
  m->fk(q_arm6(), in.T_common_goal);
  ControllerOutput out;
  int not_stopped = 0;
  std::uint64_t allocations = 0;
  const Stability st = run_closed_loop(*m, q_arm6(), dq0, 1000, [&](int k, const JointVec& q, const JointVec& dq) {
    in.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    in.command_rx_ns = in.now_ns;
    in.q_rad = q;
    in.dq_rad_s = dq;
    const telemand::test::AllocGuard guard;
    c.update(in, out);  // with the damping bounds lowering D and the null damping
    allocations += guard.allocations();
    if (k >= 1 && out.state != ArmState::kStopped) ++not_stopped;
    return out.tau_Nm;
  });
  std::printf(
      "arm6 avatar stop: kinetic energy %.3g J at the stop, peak %.3g J, after 1 s %.3g J; "
      "%d cycles with a velocity reversed twice in a row; largest torque step %.3f Nm\n",
      st.ke0, st.ke_max, st.ke_end, st.double_flips, st.max_dtau_Nm);
  EXPECT_EQ(not_stopped, 0);
  if (telemand::test::AllocGuard::kActive) {
    EXPECT_EQ(allocations, 0u) << "realtime context";
  }
  EXPECT_EQ(st.double_flips, 0);
  EXPECT_LE(st.ke_max, 1.01 * st.ke0);
  EXPECT_LT(st.ke_end, 1e-3 * st.ke0);
}

// The operator's safe hold on arm6 (8 Nms/rad on every joint, no spring): every mode decays,
// none reverses; the kinetic energy falls monotonically.
TEST(SafeStateLightWrist, Arm6OperatorHoldIsStable) {
  const auto m = arm6();
  OperatorParams p;
  p.null_space.q_null_rad = q_arm6();
  p.limits.tau_max_Nm = m->limits().tau_max_Nm;
  p.limits.dtau_max_Nm_s = JointVec::Constant(6, 1000.0);
  p.predictive.enabled = false;
  OperatorController c;
  c.configure(*m, nullptr, p, kDt);
  c.reset(q_arm6());
  c.request_hold();
  JointVec dq0 = JointVec::Zero(6);
  dq0 << 0.05, -0.05, 0.05, 0.1, -0.1, 0.5;
  OperatorInput in;
  ControllerOutput out;
  double ke_prev = kinetic_energy(*m, q_arm6(), dq0);
  int ke_rises = 0;
  std::uint64_t allocations = 0;
  const Stability st = run_closed_loop(*m, q_arm6(), dq0, 2000, [&](int k, const JointVec& q, const JointVec& dq) {
    in.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    in.q_rad = q;
    in.dq_rad_s = dq;
    const double ke = kinetic_energy(*m, q, dq);
    if (ke > ke_prev * (1.0 + 1e-6) + 1e-15) ++ke_rises;
    ke_prev = ke;
    const telemand::test::AllocGuard guard;
    c.update(in, out);  // with the hold's bound lowering its damping
    allocations += guard.allocations();
    return out.tau_Nm;
  });
  std::printf(
      "arm6 operator hold: kinetic energy %.3g J, peak %.3g J, after 2 s %.3g J; %d rises; "
      "%d double reversals; largest torque step %.3f Nm\n",
      st.ke0, st.ke_max, st.ke_end, ke_rises, st.double_flips, st.max_dtau_Nm);
  EXPECT_EQ(out.state, ArmState::kHolding);
  if (telemand::test::AllocGuard::kActive) {
    EXPECT_EQ(allocations, 0u) << "realtime context";
  }
  EXPECT_EQ(st.double_flips, 0);
  EXPECT_EQ(ke_rises, 0);
  EXPECT_LE(st.ke_max, st.ke0);
  EXPECT_LT(st.ke_end, 0.05 * st.ke0);
}
