// Fixed-size damped-least-squares inverse kinematics and the avatar->operator torque mapping of
// the predictive avatar model (paper, "Predictive Limit Avoidance": the avatar arm's joint
// positions are predicted on the operator side by IK for the operator's hand pose, the avoidance
// law gives tau_la_model on the avatar's joints, and tau_la = J_O^T (J_A^T)^+ tau_la_model).
//
// KDL's ChainIkSolverPos_LMA allocates per call; this solver uses only 6x6 fixed-size and
// max-size Eigen objects and the ArmModel's allocation-free FK/Jacobian, with a fixed iteration
// cap, so it runs in bounded time in the 1 kHz cycle.
#pragma once

#include <cstdint>

#include <Eigen/Geometry>

#include "telemand/rt/arm_model.hpp"
#include "telemand/shm/realtime.hpp"

namespace telemand::rt {

struct DlsIkParams {
  int max_iterations = 10;  // fixed cap: bounded time (one FK + Jacobian + 6x6 solve each)
  double lambda = 0.01;     // damping: dq = J^T (J J^T + lambda_eff^2 I)^-1 e (units m ~ rad)
  // lambda_eff^2 = lambda^2 min(1, |e| / damping_error) + lambda_min^2: full damping far from the
  // goal (robust near singularities, unreachable goals), fading near it so the last iterations
  // converge quadratically even close to a singularity (fixed damping stalls there).
  double damping_error = 0.01;
  double lambda_min = 1e-4;
  double tol_pos_m = 5e-5;      // converged when |e_pos| < tol_pos_m ...
  double tol_rot_rad = 1e-3;    // ... and |e_rot| < tol_rot_rad
  double max_step_rad = 0.3;    // per iteration, the largest |dq_i|; the step is scaled, not clipped
  bool clamp_to_limits = true;  // clamp each iterate into [q_min, q_max]
};

/// Outcome of solve_dls_ik, as ArmSample::ik_status carries it. kNotRun: the controller ran no IK
/// this cycle (predictive model off or without avatar joints, or the arm holding).
enum class IkStatus : std::uint32_t { kConverged = 0, kMaxIterations = 1, kNonFinite = 2, kNotRun = 3 };

struct IkResult {
  IkStatus status = IkStatus::kNonFinite;
  int iterations = 0;        // updates applied
  double err_pos_m = 0.0;    // |p(q_out) - p_goal|
  double err_rot_rad = 0.0;  // angle of the rotation between R(q_out) and R_goal
};

/// Joint positions q_out whose hand pose (ArmModel::fk, root frame) approaches T_root_hand_goal,
/// starting from q_seed (warm start, n_joints() rows). Each iteration: e = pose_error(fk(q), goal)
/// in the root frame, dq = -J_root^T (J_root J_root^T + lambda_eff^2 I)^-1 e, step scaled to
/// max_step_rad, optionally clamped to the joint limits. Stops when both tolerances hold
/// (kConverged) or after max_iterations updates (kMaxIterations: q_out is the last iterate, finite,
/// the best effort toward an unreachable goal). kNonFinite (non-finite seed, goal or iterate):
/// q_out = q_seed if that is finite, else zeros.
/// Realtime context: noexcept, allocation-free, bounded time; uses the model's scratch (one model
/// instance per thread).
IkResult solve_dls_ik(const ArmModel& model, const Eigen::Isometry3d& T_root_hand_goal, const JointVec& q_seed,
                      const DlsIkParams& params, JointVec& q_out) noexcept TELEMAND_NONBLOCKING;

/// tau_O = J_O^T (J_A^T)^+ tau_A (paper: tau_la = J_O^T (J_A^T)^+ tau_la_model).
/// W = (J_A J_A^T + lambda^2 I)^-1 J_A tau_A is the hand wrench (force; torque about the hand-frame
/// origin) that best explains the avatar joint torque tau_A (J_A^T W = tau_A when tau_A lies in the
/// range of J_A^T, up to the damping); tau_O = J_O^T W applies that wrench at the operator's hand.
/// Frames: both Jacobians must map joint velocities to the twist of the SAME common hand frame,
/// expressed in that hand frame, i.e. ArmModel::jacobian_hand of the avatar and operator models
/// (the hand frames correspond one to one in teleoperation). Do not mix with jacobian_root: the
/// root frames of the two sides differ.
/// Realtime context: noexcept, allocation-free. tau_O is resized to J_O_hand.cols().
void map_avatar_torque_to_operator(const Jacobian& J_O_hand, const Jacobian& J_A_hand, const JointVec& tau_A,
                                   double lambda, JointVec& tau_O) noexcept TELEMAND_NONBLOCKING;

}  // namespace telemand::rt
