#include "telemand/rt/controllers.hpp"

#include <algorithm>

namespace telemand::rt {

namespace {

constexpr double kNsToS = 1e-9;

void zero_terms(ControllerOutput& out, Eigen::Index n) noexcept {
  for (auto& t : out.terms) t.setZero(n);
  out.alpha.setOnes(n);
  out.beta = 1.0;
}

double age_s(std::uint64_t now_ns, std::uint64_t then_ns) noexcept {
  return now_ns >= then_ns ? static_cast<double>(now_ns - then_ns) * kNsToS : 0.0;
}

// tau_no / tau_na: spring-damper toward q_null, then projected into the Jacobian's null space.
void null_space_term(const NullSpaceParams& p, const Jacobian& J, const JointVec& q, const JointVec& dq,
                     JointVec& tau) noexcept {
  JointVec tau0 = p.stiffness_Nm_rad * (p.q_null_rad - q) - p.damping_Nms_rad * dq;
  project_null_space(J, tau0, p.lambda, tau);
}

}  // namespace

Eigen::Vector3d gravity_in_sensor(const ArmModel& model, const Eigen::Isometry3d& T_root_hand) noexcept {
  const Eigen::Matrix3d R_root_sensor = T_root_hand.linear() * model.T_hand_sensor().linear();
  return R_root_sensor.transpose() * model.spec().gravity_root;
}

namespace {
// What both controllers measure first: hand pose and twist in the common frame, the root Jacobian,
// and the corrected wrist wrench in the hand frame.
void measure_hand(const ArmModel& m, const JointVec& q, const JointVec& dq, const Vector6& F_sensor_raw,
                  const FtCalibration& ft, Jacobian& J_root, ControllerOutput& out) noexcept {
  m.fk(q, out.T_common_hand);
  m.jacobian_root(q, J_root);
  out.V_common_hand = J_root * dq;
  out.F_hand = correct_wrench(F_sensor_raw, ft, gravity_in_sensor(m, out.T_common_hand), m.T_hand_sensor());
}
}  // namespace

// ---------------------------------------------------------------- operator ----

void OperatorController::configure(const ArmModel& model, const OperatorParams& params, double dt_s) {
  model_ = &model;
  params_ = params;
  dt_s_ = dt_s;
  const int n = model.n_joints();
  tau_prev_.setZero(n);
  J_hand_.setZero(6, n);
  J_root_.setZero(6, n);
}

void OperatorController::reset(const JointVec& /*q_rad*/) noexcept {
  tau_prev_.setZero(model_->n_joints());
  feedback_scale_ = 0.0;
  hold_requested_ = false;
}

void OperatorController::update(const OperatorInput& in, ControllerOutput& out) noexcept {
  const ArmModel& m = *model_;
  const Eigen::Index n = m.n_joints();
  zero_terms(out, n);

  measure_hand(m, in.q_rad, in.dq_rad_s, in.F_sensor_raw, params_.ft, J_root_, out);
  m.jacobian_hand(in.q_rad, J_hand_);
  out.T_common_goal = out.T_common_hand;

  // Feedback channel: fresh feedback fades in, stale feedback fades out (never a step).
  out.fresh = in.feedback_valid && age_s(in.now_ns, in.feedback_rx_ns) <= params_.feedback_timeout_s;
  const double fade_step = params_.feedback_fade_s > 0.0 ? dt_s_ / params_.feedback_fade_s : 1.0;
  feedback_scale_ = std::clamp(feedback_scale_ + (out.fresh ? fade_step : -fade_step), 0.0, 1.0);

  JointVec tau(n);
  if (hold_requested_) {
    // Safe hold: the human stays attached, so the arm only brakes (gravity is compensated by the arm).
    out.state = ArmState::kHolding;
    tau = -params_.hold_damping_Nms_rad * in.dq_rad_s;
    out.terms[shm::kTermNull] = tau;
  } else {
    out.state = ArmState::kTracking;
    // tau_cmd = J^T F: the arm follows the operator's push ("weightless").
    out.terms[shm::kTermCmd] = J_hand_.transpose() * out.F_hand;
    // tau_f = J^T F_avatar: what the avatar's hand feels, displayed at the operator's hand.
    out.F_feedback_hand = (params_.feedback_gain * feedback_scale_) * in.F_avatar_hand;
    out.terms[shm::kTermFeedback] = J_hand_.transpose() * out.F_feedback_hand;
    null_space_term(params_.null_space, J_hand_, in.q_rad, in.dq_rad_s, out.terms[shm::kTermNull]);
    m.coriolis(in.q_rad, in.dq_rad_s, out.terms[shm::kTermCoriolis]);
    tau = out.alpha.cwiseProduct(out.terms[shm::kTermCmd]) + out.beta * out.terms[shm::kTermFeedback] +
          out.terms[shm::kTermLimitOp] + out.terms[shm::kTermLimitAvatar] + out.terms[shm::kTermNull] +
          out.terms[shm::kTermCoriolis];
  }
  out.torque_was_nonfinite =
      !limit_torque(tau, tau_prev_, params_.limits.tau_max_Nm, params_.limits.dtau_max_Nm_s, dt_s_);
  tau_prev_ = tau;
  out.tau_Nm = tau;
}

// ------------------------------------------------------------------ avatar ----

void AvatarController::configure(const ArmModel& model, const AvatarParams& params, double dt_s) {
  model_ = &model;
  params_ = params;
  dt_s_ = dt_s;
  const int n = model.n_joints();
  tau_prev_.setZero(n);
  J_root_.setZero(6, n);
}

void AvatarController::reset(const JointVec& q_rad) noexcept {
  tau_prev_.setZero(model_->n_joints());
  model_->fk(q_rad, T_hold_);
  T_init_from_ = T_hold_;
  state_ = ArmState::kIdle;
  state_since_ns_ = 0;
  hold_requested_ = false;
}

void AvatarController::enter(ArmState s, std::uint64_t now_ns, const Eigen::Isometry3d& T_current) noexcept {
  if (s == ArmState::kHolding || s == ArmState::kIdle) T_hold_ = T_current;
  if (s == ArmState::kInitialising) T_init_from_ = T_current;
  state_ = s;
  state_since_ns_ = now_ns;
}

void AvatarController::update(const AvatarInput& in, ControllerOutput& out) noexcept {
  const ArmModel& m = *model_;
  const Eigen::Index n = m.n_joints();
  zero_terms(out, n);

  measure_hand(m, in.q_rad, in.dq_rad_s, in.F_sensor_raw, params_.ft, J_root_, out);
  // f_panda in the hand frame (the wrench is already about the hand origin; rotate only).
  const Eigen::Matrix3d R_hand_root = out.T_common_hand.linear().transpose();
  out.F_feedback_hand.head<3>() = R_hand_root * in.F_ext_root.head<3>();
  out.F_feedback_hand.tail<3>() = R_hand_root * in.F_ext_root.tail<3>();

  // State machine: idle/holding -> initialising (3 s fade) -> tracking -> holding (no command 100 ms).
  out.fresh = in.command_valid && age_s(in.now_ns, in.command_rx_ns) <= params_.command_timeout_s;
  if (hold_requested_) {
    if (state_ != ArmState::kHolding) enter(ArmState::kHolding, in.now_ns, out.T_common_hand);
  } else if (!out.fresh) {
    if (state_ == ArmState::kInitialising || state_ == ArmState::kTracking) {
      enter(ArmState::kHolding, in.now_ns, out.T_common_hand);
    }
  } else if (state_ == ArmState::kIdle || state_ == ArmState::kHolding) {
    enter(ArmState::kInitialising, in.now_ns, out.T_common_hand);
  }

  Vector6 V_goal = Vector6::Zero();
  Eigen::Isometry3d T_goal = T_hold_;
  int term = shm::kTermCmd;
  if (state_ == ArmState::kInitialising) {
    const double s = params_.init_duration_s > 0.0 ? age_s(in.now_ns, state_since_ns_) / params_.init_duration_s : 1.0;
    if (s >= 1.0) {
      state_ = ArmState::kTracking;
      state_since_ns_ = in.now_ns;
    } else {
      T_goal = interpolate_pose(T_init_from_, in.T_common_goal, s);
      term = shm::kTermInit;
    }
  }
  if (state_ == ArmState::kTracking) {
    T_goal = in.T_common_goal;
    V_goal = params_.velocity_feedforward * in.V_common_goal;
  }
  out.state = state_;
  out.T_common_goal = T_goal;

  // Cartesian impedance: tau = J^T (-S dp - D (J dq - V_goal)), J the zero (root) Jacobian.
  const Vector6 dp = pose_error(out.T_common_hand, T_goal);
  const Vector6 F = -params_.stiffness * dp - params_.damping * (out.V_common_hand - V_goal);
  out.terms[term] = J_root_.transpose() * F;
  null_space_term(params_.null_space, J_root_, in.q_rad, in.dq_rad_s, out.terms[shm::kTermNull]);
  m.coriolis(in.q_rad, in.dq_rad_s, out.terms[shm::kTermCoriolis]);

  JointVec tau = out.terms[shm::kTermCmd] + out.terms[shm::kTermInit] + out.terms[shm::kTermNull] +
                 out.terms[shm::kTermCoriolis];
  out.torque_was_nonfinite =
      !limit_torque(tau, tau_prev_, params_.limits.tau_max_Nm, params_.limits.dtau_max_Nm_s, dt_s_);
  tau_prev_ = tau;
  out.tau_Nm = tau;
}

}  // namespace telemand::rt
