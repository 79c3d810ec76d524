// Damped-least-squares IK with a fixed iteration cap, and the avatar->operator torque mapping.
#include "telemand/rt/ik.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "telemand/rt/control_common.hpp"

namespace telemand::rt {

namespace {

void clamp_to(const JointLimits& limits, JointVec& q) noexcept {
  for (Eigen::Index i = 0; i < q.size(); ++i) {
    q[i] = std::clamp(q[i], limits.q_min_rad[i], limits.q_max_rad[i]);
  }
}

}  // namespace

IkResult solve_dls_ik(const ArmModel& model, const Eigen::Isometry3d& T_root_hand_goal, const JointVec& q_seed,
                      const DlsIkParams& params, JointVec& q_out) noexcept {
  const int n = model.n_joints();
  IkResult result;
  q_out = q_seed;
  if (q_seed.size() != n || !q_seed.allFinite() || !T_root_hand_goal.matrix().allFinite()) {
    if (q_seed.size() != n || !q_seed.allFinite()) q_out.setZero(n);
    result.status = IkStatus::kNonFinite;
    return result;
  }
  const double lambda2 = params.lambda * params.lambda;
  const double lambda_min2 = params.lambda_min * params.lambda_min;
  const double inv_damping_error = params.damping_error > 0.0 ? 1.0 / params.damping_error : 0.0;
  const int max_iterations = std::max(0, params.max_iterations);
  Jacobian J(6, n);
  JointVec q = q_seed;
  JointVec dq(n);
  Eigen::Isometry3d T_root_hand;
  if (params.clamp_to_limits) clamp_to(model.limits(), q);
  for (int it = 0;; ++it) {
    model.fk(q, T_root_hand);
    const Vector6 e = pose_error(T_root_hand, T_root_hand_goal);
    result.err_pos_m = e.head<3>().norm();
    result.err_rot_rad = e.tail<3>().norm();
    if (!e.allFinite()) {
      result.status = IkStatus::kNonFinite;
      q_out = q_seed;
      return result;
    }
    result.iterations = it;
    if (result.err_pos_m < params.tol_pos_m && result.err_rot_rad < params.tol_rot_rad) {
      result.status = IkStatus::kConverged;
      q_out = q;
      return result;
    }
    if (it >= max_iterations) break;
    // Geometric Jacobian and pose error both in the root frame: e ~ J dq to first order.
    model.jacobian_root(q, J);
    Matrix6 A = J * J.transpose();
    const double fade = params.damping_error > 0.0 ? std::min(1.0, e.norm() * inv_damping_error) : 1.0;
    A.diagonal().array() += lambda2 * fade + lambda_min2;
    const Vector6 y = A.llt().solve(e);
    dq.noalias() = -(J.transpose() * y);
    const double step = dq.cwiseAbs().maxCoeff();
    if (!(step <= params.max_step_rad) && step > 0.0) dq *= params.max_step_rad / step;
    q += dq;
    if (params.clamp_to_limits) clamp_to(model.limits(), q);
  }
  result.status = IkStatus::kMaxIterations;
  q_out = q;
  return result;
}

void map_avatar_torque_to_operator(const Jacobian& J_O_hand, const Jacobian& J_A_hand, const JointVec& tau_A,
                                   double lambda, JointVec& tau_O) noexcept {
  // W = (J_A^T)^+ tau_A, damped: a wrench in the common hand frame.
  const Vector6 W_hand = wrench_from_torque(J_A_hand, tau_A, lambda);
  tau_O.resize(J_O_hand.cols());
  tau_O.noalias() = J_O_hand.transpose() * W_hand;
}

}  // namespace telemand::rt
