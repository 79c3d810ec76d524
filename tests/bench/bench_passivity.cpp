// Benchmark (printed, not asserted): per-cycle cost of the passivity layer (docs/control.md
// "Passivity", rt/passivity.hpp) on the operator and the avatar arm, against the controller
// without it in the same run: two controller instances on the same input, updated alternately
// cycle by cycle (so machine noise falls on both), one bare, one with the layer's steps exactly as
// the arm roles run them (daemon/src/operator_arm.cpp, avatar_arm.cpp: the PC's wrench or goal
// twist and offset before the law, the frame change and the observer/controller after it), with
// the controller on and the partner's totals 30 cycles late so that it acts. Also the layer's
// steps alone. Goal (issue 12): the layer's median cost <= 5 us.
//   bench_passivity [cycles]   (default 50000; e.g. 2000 for a quick check)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "telemand/daemon/config.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/controllers.hpp"
#include "telemand/rt/passivity.hpp"
#include "telemand/rt/periodic.hpp"

using namespace telemand;

namespace {

struct Figures {
  double median, p99, max;
};

Figures figures(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
  };
  return {at(0.5), at(0.99), v.back()};
}

void print(const char* name, const Figures& f) {
  std::printf("%-44s median %6.2f us  p99 %6.2f  max %7.2f\n", name, f.median, f.p99, f.max);
}

rt::JointVec joints(const std::vector<double>& v) {
  rt::JointVec q(static_cast<Eigen::Index>(v.size()));
  for (std::size_t i = 0; i < v.size(); ++i) q[static_cast<Eigen::Index>(i)] = v[i];
  return q;
}

double us_since(std::uint64_t t0) {
  return static_cast<double>(rt::monotonic_ns() - t0) / 1e3;
}

}  // namespace

int main(int argc, char** argv) {
  const int cycles = argc > 1 ? std::max(100, std::atoi(argv[1])) : 50'000;
  constexpr int kDelay = 30;
  const double dt = 1e-3;
  const daemon::DaemonConfig cfg = daemon::load_config(std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml");
  const daemon::ArmConfig& op_cfg = cfg.arms[0];
  const daemon::ArmConfig& av_cfg = cfg.arms[2];
  auto op_model = rt::ArmModel::load(op_cfg.model);
  auto av_model = rt::ArmModel::load(av_cfg.model);
  auto av_for_op_a = rt::ArmModel::load(av_cfg.model), av_for_op_b = rt::ArmModel::load(av_cfg.model);
  const int n = op_model->n_joints();
  const rt::JointVec q_op0 = joints(op_cfg.q_initial_rad), q_av0 = joints(av_cfg.q_initial_rad);
  rt::PassivityParams pp;
  pp.enabled = true;

  // ---- operator: bare (a) and with the layer (b), the hand on a joint path, a felt contact force.
  rt::OperatorParams op_p = cfg.operator_params;
  op_p.limits = {op_model->limits().tau_max_Nm, joints(op_cfg.dtau_max_Nm_s)};
  op_p.ft = op_cfg.ft;
  op_p.null_space.q_null_rad = joints(op_cfg.q_null_rad);
  op_p.passivity = pp;
  rt::OperatorController op_a, op_b;
  op_a.configure(*op_model, av_for_op_a.get(), op_p, dt);
  op_b.configure(*op_model, av_for_op_b.get(), op_p, dt);
  op_a.reset(q_op0);
  op_b.reset(q_op0);
  rt::PassivityLayer op_layer;
  op_layer.configure(pp, dt);
  rt::OperatorInput oin;
  oin.q_rad = q_op0;
  oin.dq_rad_s = rt::JointVec::Zero(n);
  oin.feedback_valid = true;
  oin.avatar_q_valid = true;
  oin.q_avatar_rad = q_av0;
  rt::ControllerOutput oa, ob;
  std::vector<double> t_op_bare, t_op_with, t_op_layer;
  t_op_bare.reserve(cycles);
  t_op_with.reserve(cycles);
  t_op_layer.reserve(cycles);
  std::vector<double> av_in_hist(kDelay, 0.0);
  double acted = 0.0;
  for (int k = 0; k < cycles; ++k) {
    const double t = k * dt, w = 2.0 * M_PI * 0.5;
    for (int i = 0; i < n; ++i) {
      oin.q_rad[i] = q_op0[i] + 0.08 * std::sin(w * t + i);
      oin.dq_rad_s[i] = 0.08 * w * std::cos(w * t + i);
    }
    oin.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    oin.feedback_rx_ns = oin.now_ns;
    oin.F_avatar_hand[2] = 10.0 + 3.0 * std::sin(2.0 * M_PI * 1.3 * t);
    oin.F_avatar_hand[0] = 2.0 * std::cos(2.0 * M_PI * 0.7 * t);
    oin.F_ext_avatar_hand[2] = oin.F_avatar_hand[2] + 1.0;
    const double remote_in[2] = {av_in_hist[static_cast<std::size_t>(k % kDelay)], 0.0}, zero[2] = {0.0, 0.0};
    oin.F_passivity_hand.setZero();
    std::uint64_t t0 = rt::monotonic_ns();
    op_a.update(oin, oa);
    t_op_bare.push_back(us_since(t0));
    // With the layer, as OperatorArm::control (the received totals as OperatorArm::read_feedback).
    t0 = rt::monotonic_ns();
    op_layer.receive(remote_in, zero);
    op_layer.set_params(op_b.params().passivity);
    oin.F_passivity_hand = op_layer.operator_damping();
    const std::uint64_t t_law = rt::monotonic_ns();
    op_b.update(oin, ob);
    const std::uint64_t t_after = rt::monotonic_ns();
    const rt::Vector6 F_felt = 0.5 * ob.beta * ob.F_feedback_hand;
    const Eigen::Matrix3d Rt = ob.T_common_hand.linear().transpose();
    rt::Vector6 V_hand;
    V_hand << Rt * ob.V_common_hand.head<3>(), Rt * ob.V_common_hand.tail<3>();
    op_layer.operator_update(F_felt, F_felt - ob.beta * oin.F_passivity_hand, V_hand, ob.beta);
    for (int i = 0; i < 2; ++i) ob.passivity[i] = op_layer.part(i);
    const std::uint64_t t_end = rt::monotonic_ns();
    t_op_with.push_back(static_cast<double>(t_end - t0) / 1e3);
    t_op_layer.push_back(static_cast<double>((t_law - t0) + (t_end - t_after)) / 1e3);
    // A partner that puts in a little less than this port puts out: the controller has work.
    av_in_hist[static_cast<std::size_t>(k % kDelay)] = 0.9 * op_layer.part(0).out_J;
    acted += op_layer.part(0).gain;
  }
  std::printf("passivity layer, %d cycles each (controller with and without it alternately)\n", cycles);
  const Figures ob_f = figures(t_op_bare), ow_f = figures(t_op_with), ol_f = figures(t_op_layer);
  print("operator update without the layer", ob_f);
  print("operator update with the layer", ow_f);
  print("operator: the layer's steps alone", ol_f);
  std::printf("  operator: with - without: median %+.2f us, p99 %+.2f us; controller acted: %s\n",
              ow_f.median - ob_f.median, ow_f.p99 - ob_f.p99, acted > 0.0 ? "yes" : "no");

  // ---- avatar: bare (a) and with the layer (b), a goal on a 5 cm circle, a wrench against it.
  rt::AvatarParams av_p = cfg.avatar_params;
  av_p.limits = {av_model->limits().tau_max_Nm, joints(av_cfg.dtau_max_Nm_s)};
  av_p.ft = av_cfg.ft;
  av_p.null_space.q_null_rad = joints(av_cfg.q_null_rad);
  av_p.init_duration_s = 0.0;
  av_p.passivity = pp;
  rt::AvatarController av_a, av_b;
  av_a.configure(*av_model, av_p, dt);
  auto av_model_b = rt::ArmModel::load(av_cfg.model);
  av_b.configure(*av_model_b, av_p, dt);
  av_a.reset(q_av0);
  av_b.reset(q_av0);
  rt::PassivityLayer av_layer;
  av_layer.configure(pp, dt);
  Eigen::Isometry3d T0;
  av_model->fk(q_av0, T0);
  rt::AvatarInput ain;
  ain.q_rad = q_av0;
  ain.dq_rad_s = rt::JointVec::Zero(n);
  ain.tau_ext_Nm = rt::JointVec::Zero(n);
  ain.command_valid = true;
  rt::ControllerOutput aa, ab;
  std::vector<double> t_av_bare, t_av_with, t_av_layer, op_in_hist(kDelay, 0.0);
  t_av_bare.reserve(cycles);
  t_av_with.reserve(cycles);
  t_av_layer.reserve(cycles);
  acted = 0.0;
  for (int k = 0; k < cycles; ++k) {
    const double t = k * dt, w = 2.0 * M_PI * 0.5;
    Eigen::Isometry3d T_goal = T0;
    T_goal.translation() += 0.05 * Eigen::Vector3d(std::cos(w * t) - 1.0, std::sin(w * t), 0.0);
    rt::Vector6 V_goal = rt::Vector6::Zero();
    V_goal.head<3>() = 0.05 * w * Eigen::Vector3d(-std::sin(w * t), std::cos(w * t), 0.0);
    for (int i = 0; i < n; ++i) ain.q_rad[i] = q_av0[i] + 0.02 * std::sin(w * t + i);
    ain.F_sensor_raw.head<3>() = -8.0 * V_goal.head<3>() / (0.05 * w);  // the wrench resists the goal
    ain.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    ain.command_rx_ns = ain.now_ns;
    ain.T_common_goal = T_goal;
    ain.V_common_goal = V_goal;
    std::uint64_t t0 = rt::monotonic_ns();
    av_a.update(ain, aa);
    t_av_bare.push_back(us_since(t0));
    // With the layer, as AvatarArm::control (the received totals as AvatarArm::read_command).
    const double remote_in[2] = {op_in_hist[static_cast<std::size_t>(k % kDelay)], 0.0}, zero[2] = {0.0, 0.0};
    t0 = rt::monotonic_ns();
    av_layer.receive(remote_in, zero);
    av_layer.set_params(av_b.params().passivity);
    ain.V_common_goal = av_layer.avatar_goal_twist(V_goal);
    ain.T_common_goal = av_layer.offset_goal(T_goal);
    const std::uint64_t t_law = rt::monotonic_ns();
    av_b.update(ain, ab);
    const std::uint64_t t_after = rt::monotonic_ns();
    const Eigen::Matrix3d R = ab.T_common_hand.linear();
    rt::Vector6 F;
    F << R * ab.F_hand.head<3>(), R * ab.F_hand.tail<3>();
    av_layer.avatar_update(F, V_goal);
    for (int i = 0; i < 2; ++i) {
      ab.passivity[i] = av_layer.part(i);
      ab.drift[i] = av_layer.drift(i).norm();
    }
    const std::uint64_t t_end = rt::monotonic_ns();
    t_av_with.push_back(static_cast<double>(t_end - t0) / 1e3);
    t_av_layer.push_back(static_cast<double>((t_law - t0) + (t_end - t_after)) / 1e3);
    op_in_hist[static_cast<std::size_t>(k % kDelay)] = 0.9 * av_layer.part(0).out_J;
    acted += av_layer.part(0).gain;
  }
  const Figures ab_f = figures(t_av_bare), aw_f = figures(t_av_with), al_f = figures(t_av_layer);
  print("avatar update without the layer", ab_f);
  print("avatar update with the layer", aw_f);
  print("avatar: the layer's steps alone", al_f);
  std::printf("  avatar: with - without: median %+.2f us, p99 %+.2f us; controller acted: %s\n",
              aw_f.median - ab_f.median, aw_f.p99 - ab_f.p99, acted > 0.0 ? "yes" : "no");
  std::printf("goal: the layer's median <= 5 us per cycle\n");
  return 0;
}
