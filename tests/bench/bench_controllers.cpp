// Benchmark (printed, not asserted): compute time of one operator and one avatar controller
// update with every term on (operator: tau_cmd, tau_f + tau_diff, tau_lo/alpha, the predictive
// avatar model with its DLS IK, the three-axis oscillation observer, null space, Coriolis; avatar:
// impedance, null space, Coriolis, safety checks), against a baseline measured in the same run:
// the bare model calls one controller needs (KDL FK + Jacobian + Coriolis of one Panda).
// Targets on this machine (docs/BENCHMARKS.md): operator median <= 20 us, avatar <= 10 us, p99.9 < 100 us.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "telemand/daemon/config.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/controllers.hpp"
#include "telemand/rt/periodic.hpp"

using namespace telemand;

namespace {

struct Figures {
  double median, p99, p999, max;
};

Figures figures(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  auto at = [&](double q) { return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))]; };
  return {at(0.5), at(0.99), at(0.999), v.back()};
}

void print(const char* name, const Figures& f, double baseline_median) {
  std::printf("%-34s median %6.2f us  p99 %6.2f  p99.9 %6.2f  max %7.2f  (median %.1fx baseline)\n", name, f.median, f.p99,
              f.p999, f.max, f.median / baseline_median);
}

rt::JointVec joints(const std::vector<double>& v) {
  rt::JointVec q(static_cast<Eigen::Index>(v.size()));
  for (std::size_t i = 0; i < v.size(); ++i) q[static_cast<Eigen::Index>(i)] = v[i];
  return q;
}

}  // namespace

int main() {
  constexpr int kCycles = 50'000;
  const double dt = 1e-3;
  const daemon::DaemonConfig cfg = daemon::load_config(std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml");
  const daemon::ArmConfig& op_cfg = cfg.arms[0];
  const daemon::ArmConfig& av_cfg = cfg.arms[2];
  auto op_model = rt::ArmModel::load(op_cfg.model);
  auto av_model = rt::ArmModel::load(av_cfg.model);
  auto av_for_op = rt::ArmModel::load(av_cfg.model);  // the operator's predictive model instance
  const int n = op_model->n_joints();
  const rt::JointVec q_op0 = joints(op_cfg.q_initial_rad), q_av0 = joints(av_cfg.q_initial_rad);

  // Baseline in the same run: the model calls alone.
  std::vector<double> base;
  base.reserve(kCycles);
  {
    rt::JointVec q = q_av0, dq = rt::JointVec::Constant(n, 0.1), tau(n);
    rt::Jacobian J;
    Eigen::Isometry3d T;
    for (int k = 0; k < kCycles; ++k) {
      q[0] = q_av0[0] + 0.05 * std::sin(k * dt);
      const std::uint64_t t0 = rt::monotonic_ns();
      av_model->fk(q, T);
      av_model->jacobian_root(q, J);
      av_model->coriolis(q, dq, tau);
      base.push_back(static_cast<double>(rt::monotonic_ns() - t0) / 1e3);
    }
  }
  const Figures b = figures(base);
  print("baseline (fk + J + C, one Panda)", b, b.median);

  // Operator: the hand moves on a 5 cm circle-like joint path at 0.5 Hz; the avatar joints received
  // lag behind (seeded IK has work each cycle); a 5.86 Hz force oscillation (the default bin) feeds the observer.
  rt::OperatorParams op_p = cfg.operator_params;
  op_p.limits = {op_model->limits().tau_max_Nm, joints(op_cfg.dtau_max_Nm_s)};
  op_p.ft = op_cfg.ft;
  op_p.null_space.q_null_rad = joints(op_cfg.q_null_rad);
  op_p.null_space.stiffness_Nm_rad = cfg.operator_null_stiffness;
  rt::OperatorController op;
  op.configure(*op_model, av_for_op.get(), op_p, dt);
  op.reset(q_op0);
  rt::OperatorInput oin;
  oin.q_rad = q_op0;
  oin.dq_rad_s = rt::JointVec::Zero(n);
  oin.feedback_valid = true;
  oin.avatar_q_valid = true;
  oin.q_avatar_rad = q_av0;
  rt::ControllerOutput oout;
  std::vector<double> op_t;
  op_t.reserve(kCycles);
  std::vector<double> iters;
  iters.reserve(kCycles);
  for (int k = 0; k < kCycles; ++k) {
    const double t = k * dt, w = 2.0 * M_PI * 0.5;
    for (int i = 0; i < n; ++i) {
      oin.q_rad[i] = q_op0[i] + 0.08 * std::sin(w * t + i);
      oin.dq_rad_s[i] = 0.08 * w * std::cos(w * t + i);
    }
    if (k % 200 == 0 && k > 0) oin.q_avatar_rad = oout.q_model_rad;  // a stale seed, 200 ms old at worst
    oin.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    oin.feedback_rx_ns = oin.now_ns;
    oin.F_avatar_hand[2] = 3.0 * std::sin(2.0 * M_PI * 5.859375 * t);
    oin.F_ext_avatar_hand[2] = oin.F_avatar_hand[2] + 1.0;
    const std::uint64_t t0 = rt::monotonic_ns();
    op.update(oin, oout);
    op_t.push_back(static_cast<double>(rt::monotonic_ns() - t0) / 1e3);
    iters.push_back(static_cast<double>(oout.ik_iterations));
  }
  const Figures fo = figures(op_t);
  print("operator update (all terms, IK)", fo, b.median);
  const Figures fi = figures(iters);
  std::printf("  IK iterations per cycle: median %.0f  p99 %.0f  max %.0f (cap %d)\n", fi.median, fi.p99, fi.max,
              op_p.predictive.ik.max_iterations);

  // Avatar: tracking a goal moving on a 5 cm circle at 0.5 Hz.
  rt::AvatarParams av_p = cfg.avatar_params;
  av_p.limits = {av_model->limits().tau_max_Nm, joints(av_cfg.dtau_max_Nm_s)};
  av_p.ft = av_cfg.ft;
  av_p.null_space.q_null_rad = joints(av_cfg.q_null_rad);
  av_p.init_duration_s = 0.0;
  rt::AvatarController av;
  av.configure(*av_model, av_p, dt);
  av.reset(q_av0);
  Eigen::Isometry3d T0;
  av_model->fk(q_av0, T0);
  rt::AvatarInput ain;
  ain.q_rad = q_av0;
  ain.dq_rad_s = rt::JointVec::Zero(n);
  ain.tau_ext_Nm = rt::JointVec::Zero(n);
  ain.command_valid = true;
  rt::ControllerOutput aout;
  std::vector<double> av_t;
  av_t.reserve(kCycles);
  for (int k = 0; k < kCycles; ++k) {
    const double t = k * dt, w = 2.0 * M_PI * 0.5;
    ain.T_common_goal = T0;
    ain.T_common_goal.translation() += 0.05 * Eigen::Vector3d(std::cos(w * t) - 1.0, std::sin(w * t), 0.0);
    for (int i = 0; i < n; ++i) ain.q_rad[i] = q_av0[i] + 0.02 * std::sin(w * t + i);
    ain.now_ns = static_cast<std::uint64_t>(k) * 1'000'000;
    ain.command_rx_ns = ain.now_ns;
    const std::uint64_t t0 = rt::monotonic_ns();
    av.update(ain, aout);
    av_t.push_back(static_cast<double>(rt::monotonic_ns() - t0) / 1e3);
  }
  print("avatar update (all terms)", figures(av_t), b.median);
  std::printf("targets: operator median <= 20 us, avatar median <= 10 us, p99.9 < 100 us\n");
  return 0;
}
