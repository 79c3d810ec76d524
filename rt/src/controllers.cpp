#include "telemand/rt/controllers.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace telemand::rt {

namespace {

constexpr double kNsToS = 1e-9;

void zero_terms(ControllerOutput& out, Eigen::Index n) noexcept {
  for (auto& t : out.terms) t.setZero(n);
  out.alpha.setOnes(n);
  out.beta = 1.0;
  out.reason = "";
  out.d_p_rad.setZero(n);
  out.d_v_rad_s.setZero(n);
  out.q_model_rad.setZero(0);
  out.dq_model_rad_s.setZero(0);
  out.ik_iterations = 0;
  out.ik_status = static_cast<std::uint32_t>(IkStatus::kNotRun);
  out.F_diff_hand.setZero();
  out.observer_amplitude.setZero();
  out.observer_v = 0.0;
  out.push_budget_scale = 1.0;
  out.feedforward_gate = 1.0;
  out.avatar_stopped = false;
}

// Appends text to buf (NUL-terminated, capacity cap) at *pos. Realtime context (no printf).
void append(char* buf, std::size_t cap, std::size_t& pos, const char* text) noexcept {
  for (; *text != '\0' && pos + 1 < cap; ++text) buf[pos++] = *text;
  buf[pos] = '\0';
}

// Appends a number with two decimals. Realtime context.
void append_number(char* buf, std::size_t cap, std::size_t& pos, double v) noexcept {
  if (!std::isfinite(v)) {
    append(buf, cap, pos, "nan");
    return;
  }
  if (v < 0.0) {
    append(buf, cap, pos, "-");
    v = -v;
  }
  v = std::min(v, 1e15);
  const auto hundredths = static_cast<std::uint64_t>(std::llround(v * 100.0));
  char digits[24];
  int k = 0;
  std::uint64_t whole = hundredths / 100;
  do {
    digits[k++] = static_cast<char>('0' + whole % 10);
    whole /= 10;
  } while (whole > 0 && k < 20);
  char out[32];
  int o = 0;
  while (k > 0) out[o++] = digits[--k];
  out[o++] = '.';
  out[o++] = static_cast<char>('0' + hundredths / 10 % 10);
  out[o++] = static_cast<char>('0' + hundredths % 10);
  out[o] = '\0';
  append(buf, cap, pos, out);
}

double age_s(std::uint64_t now_ns, std::uint64_t then_ns) noexcept {
  return now_ns >= then_ns ? static_cast<double>(now_ns - then_ns) * kNsToS : 0.0;
}

// tau_no / tau_na: spring-damper toward q_null, then projected into the Jacobian's null space.
// Its damping -d P dq is bounded by the arm's inertia M (bound_joint_damping, kNullDampingShareMax;
// P and B are scratch).
void null_space_term(const NullSpaceParams& p, const Jacobian& J, const JointVec& q, const JointVec& dq,
                     const JointMat& M, double dt_s, JointMat& P, JointMat& B, JointVec& tau) noexcept {
  JointVec tau0 = p.stiffness_Nm_rad * (p.q_null_rad - q) - p.damping_Nms_rad * dq;
  project_null_space(J, tau0, p.lambda, tau);
  if (!(p.damping_Nms_rad > 0.0)) return;
  null_space_projector(J, p.lambda, P);
  B = p.damping_Nms_rad * P;
  if (!bound_joint_damping(B, M, dt_s, kNullDampingShareMax)) return;
  const JointVec spring = p.stiffness_Nm_rad * (p.q_null_rad - q);
  project_null_space(J, spring, p.lambda, tau);
  tau.noalias() -= B * dq;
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

void OperatorController::configure(const ArmModel& model, const ArmModel* avatar_model, const OperatorParams& params,
                                   double dt_s) {
  model_ = &model;
  avatar_model_ = avatar_model;
  params_ = params;
  params_.observer.sample_period_s = dt_s;
  ramp_.reset(params_);
  dt_s_ = dt_s;
  observer_.configure(params_.observer);
  const int n = model.n_joints();
  tau_prev_.setZero(n);
  J_hand_.setZero(6, n);
  J_root_.setZero(6, n);
  M_.setZero(n, n);
  P_.setZero(n, n);
  B_.setZero(n, n);
  const int na = avatar_model != nullptr ? avatar_model->n_joints() : 0;
  J_avatar_hand_.setZero(6, na);
  q_model_prev_.setZero(na);
  dq_model_.setZero(na);
  dq_model_alpha_ = 1.0 - std::exp(-2.0 * M_PI * params_.predictive.velocity_cutoff_hz * dt_s);
  lp_f_panda_.configure(params_.force_difference.cutoff_hz, dt_s);
  lp_f_sensor_.configure(params_.force_difference.cutoff_hz, dt_s);
}

void OperatorController::set_params(const OperatorParams& params, double ramp_s) noexcept {
  OperatorParams target = params;
  // Set up once in configure(): the observer's window and the filters' coefficients.
  target.observer = params_.observer;
  target.predictive.velocity_cutoff_hz = params_.predictive.velocity_cutoff_hz;
  target.force_difference.cutoff_hz = params_.force_difference.cutoff_hz;
  ramp_.start(target, ramp_s);
  params_ = ramp_.current();
}

void OperatorController::reset(const JointVec& /*q_rad*/) noexcept {
  tau_prev_.setZero(model_->n_joints());
  feedback_scale_ = 0.0;
  hold_requested_ = false;
  model_primed_ = false;
  observer_.reset();
  lp_f_panda_ = LowPass<3>();
  lp_f_sensor_ = LowPass<3>();
  lp_f_panda_.configure(params_.force_difference.cutoff_hz, dt_s_);
  lp_f_sensor_.configure(params_.force_difference.cutoff_hz, dt_s_);
}

// tau_la: the avatar arm's joint configuration for the operator's current hand pose (IK seeded with
// the latest received avatar joints, so the redundancy resolves as the real avatar's does), its
// velocity from low-pass filtered differences, the avoidance law on the avatar's joints, mapped to
// the operator through the hand wrench that explains it: tau_la = J_O^T (J_A^T)^+ tau_la_model.
// It runs before the network: the operator feels the avatar's limits without the link's latency.
void OperatorController::predictive_term(const OperatorInput& in, ControllerOutput& out) noexcept {
  const ArmModel& a = *avatar_model_;
  const Eigen::Index na = a.n_joints();
  out.q_model_rad.setZero(na);
  out.dq_model_rad_s.setZero(na);
  if (!params_.predictive.enabled || !in.avatar_q_valid || in.q_avatar_rad.size() != na) {
    model_primed_ = false;
    out.ik_status = static_cast<std::uint32_t>(IkStatus::kNotRun);
    return;
  }
  // The hand poses correspond one to one in the two common frames (docs/control.md).
  const IkResult ik = solve_dls_ik(a, out.T_common_hand, in.q_avatar_rad, params_.predictive.ik, out.q_model_rad);
  out.ik_iterations = static_cast<std::uint32_t>(ik.iterations);
  out.ik_status = static_cast<std::uint32_t>(ik.status);
  if (ik.status == IkStatus::kNonFinite) {
    model_primed_ = false;
    return;
  }
  if (model_primed_) {
    dq_model_ += dq_model_alpha_ * ((out.q_model_rad - q_model_prev_) / dt_s_ - dq_model_);
  } else {
    dq_model_.setZero(na);
    model_primed_ = true;
  }
  q_model_prev_ = out.q_model_rad;
  out.dq_model_rad_s = dq_model_;
  limit_avoidance(a.limits(), out.q_model_rad, dq_model_, params_.predictive.limit_avoidance, limit_model_);
  a.jacobian_hand(out.q_model_rad, J_avatar_hand_);
  map_avatar_torque_to_operator(J_hand_, J_avatar_hand_, limit_model_.tau_Nm, params_.predictive.map_lambda,
                                out.terms[shm::kTermLimitAvatar]);
}

void OperatorController::update(const OperatorInput& in, ControllerOutput& out) noexcept {
  if (ramp_.active()) {
    ramp_.step(dt_s_);
    params_ = ramp_.current();
  }
  const ArmModel& m = *model_;
  const Eigen::Index n = m.n_joints();
  zero_terms(out, n);

  measure_hand(m, in.q_rad, in.dq_rad_s, in.F_sensor_raw, params_.ft, J_root_, out);
  m.jacobian_hand(in.q_rad, J_hand_);
  m.mass(in.q_rad, M_);  // the damping bounds
  out.T_common_goal = out.T_common_hand;
  out.avatar_stopped = in.avatar_state == ArmState::kStopped;

  // Feedback channel: fresh feedback fades in, stale feedback fades out (never a step).
  out.fresh = in.feedback_valid && age_s(in.now_ns, in.feedback_rx_ns) <= params_.feedback_timeout_s;
  const double fade_step = params_.feedback_fade_s > 0.0 ? dt_s_ / params_.feedback_fade_s : 1.0;
  feedback_scale_ = std::clamp(feedback_scale_ + (out.fresh ? fade_step : -fade_step), 0.0, 1.0);
  // The link gain (docs/link.md) scales the displayed force only: the observer below keeps seeing
  // the avatar force at full size, so a reduced gain cannot mask an oscillation from it.
  const double link_gain = std::isfinite(in.link_gain) ? std::clamp(in.link_gain, 0.0, 1.0) : 0.0;
  const double k_feedback = params_.feedback_gain * feedback_scale_ * link_gain;

  // Oscillation observer on the avatar force as displayed (before beta): beta in [0, 1].
  const Eigen::Vector3d F_avatar = feedback_scale_ * in.F_avatar_hand.head<3>();
  out.beta = observer_.update(F_avatar);
  out.observer_v = observer_.v();
  out.observer_amplitude = observer_.amplitude();

  // f_diff: what the avatar arm feels (f_panda) but its wrist sensor does not (lower-arm contact).
  if (params_.force_difference.enabled) {
    out.F_diff_hand =
        lp_f_panda_.update(in.F_ext_avatar_hand.head<3>()) - lp_f_sensor_.update(in.F_avatar_hand.head<3>());
  }

  // tau_lo and alpha on the operator's own joints.
  // (The distances are published even with the avoidance switched off.)
  limit_avoidance(m.limits(), in.q_rad, in.dq_rad_s, params_.limit_avoidance, limit_op_);
  if (params_.limit_avoidance_enabled) {
    out.alpha = limit_op_.alpha;
  } else {
    limit_op_.tau_Nm.setZero(n);
  }
  out.d_p_rad = limit_op_.d_p_rad;
  out.d_v_rad_s = limit_op_.d_v_rad_s;

  JointVec tau(n);
  if (hold_requested_) {
    // Safe hold: the human stays attached, so the arm only brakes (gravity is compensated by the arm).
    if (out.state != ArmState::kHolding) out.reason = "shutdown: safe hold requested";
    out.state = ArmState::kHolding;
    out.alpha.setOnes(n);
    out.beta = 1.0;
    // Joint damping, bounded per mode by the arm's inertia (a light wrist would chatter).
    B_ = params_.hold_damping_Nms_rad * JointMat::Identity(n, n);
    bound_joint_damping(B_, M_, dt_s_, kDampingShareMax);
    tau.noalias() = -B_ * in.dq_rad_s;
    out.terms[shm::kTermNull] = tau;
    out.ik_status = static_cast<std::uint32_t>(IkStatus::kNotRun);
  } else {
    out.state = ArmState::kTracking;
    // tau_cmd = J^T F: the arm follows the operator's push ("weightless").
    out.terms[shm::kTermCmd] = J_hand_.transpose() * out.F_hand;
    // tau_f = J^T F_avatar + tau_diff: what the avatar feels, displayed at the operator's hand.
    out.F_feedback_hand = k_feedback * in.F_avatar_hand;
    if (in.F_passivity_hand.allFinite()) out.F_feedback_hand += 2.0 * in.F_passivity_hand;
    out.terms[shm::kTermFeedback] = J_hand_.transpose() * out.F_feedback_hand;
    out.terms[shm::kTermDiff] = J_hand_.topRows<3>().transpose() * (k_feedback * out.F_diff_hand);
    out.terms[shm::kTermLimitOp] = limit_op_.tau_Nm;
    if (avatar_model_ != nullptr) predictive_term(in, out);
    null_space_term(params_.null_space, J_hand_, in.q_rad, in.dq_rad_s, M_, dt_s_, P_, B_, out.terms[shm::kTermNull]);
    m.coriolis(in.q_rad, in.dq_rad_s, out.terms[shm::kTermCoriolis]);
    tau = out.alpha.cwiseProduct(out.terms[shm::kTermCmd]) +
          out.beta * (out.terms[shm::kTermFeedback] + out.terms[shm::kTermDiff]) + out.terms[shm::kTermLimitOp] +
          out.terms[shm::kTermLimitAvatar] + out.terms[shm::kTermNull] + out.terms[shm::kTermCoriolis];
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
  ramp_.reset(params_);
  dt_s_ = dt_s;
  const int n = model.n_joints();
  tau_prev_.setZero(n);
  J_root_.setZero(6, n);
  M_.setZero(n, n);
  P_.setZero(n, n);
  B_.setZero(n, n);
}

void AvatarController::set_params(const AvatarParams& params, double ramp_s) noexcept {
  AvatarParams target = params;
  target.safety.filter_hz = params_.safety.filter_hz;  // its coefficient is set in reset()
  ramp_.start(target, ramp_s);
  params_ = ramp_.current();
}

void AvatarController::reset(const JointVec& q_rad) noexcept {
  tau_prev_.setZero(model_->n_joints());
  safety_alpha_ = 1.0 - std::exp(-2.0 * M_PI * params_.safety.filter_hz * dt_s_);
  safety_primed_ = false;
  tau_ext_filtered_.setZero(model_->n_joints());
  model_->fk(q_rad, T_hold_);
  T_init_from_ = T_hold_;
  T_goal_prev_ = T_hold_;
  V_goal_prev_.setZero();
  coast_ = false;
  feedforward_gate_ = 1.0;
  reinit_requested_ = false;
  state_ = ArmState::kIdle;
  state_since_ns_ = 0;
  hold_requested_ = false;
  ack_requested_ = false;
  stop_reason_ = shm::StopReason::kNone;
  reason_ = "";
}

void AvatarController::enter(ArmState s, std::uint64_t now_ns, const Eigen::Isometry3d& T_current,
                             const char* reason) noexcept {
  if (s == ArmState::kHolding || s == ArmState::kIdle || s == ArmState::kStopped) T_hold_ = T_current;
  if (s == ArmState::kInitialising) T_init_from_ = T_current;
  coast_ = false;
  state_ = s;
  state_since_ns_ = now_ns;
  reason_ = reason;
}

// SafetyParams::push_budget: the factor in (0, 1] that keeps the spring wrench within the budget of
// the safety thresholds (hand force and every joint's torque).
double AvatarController::push_budget_scale(const Vector6& F_spring) const noexcept {
  const SafetyParams& p = params_.safety;
  if (!p.enabled || !(p.push_budget > 0.0) || !F_spring.allFinite()) return 1.0;
  double s = 1.0;
  const double f = F_spring.head<3>().norm();
  const double f_max = p.push_budget * p.force_N;
  if (f > f_max) s = f_max / f;
  const JointLimits& lim = model_->limits();
  const Eigen::Index n = model_->n_joints();
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = std::abs(J_root_.col(i).dot(F_spring));
    const double t_max = p.push_budget * p.torque_fraction * lim.tau_max_Nm[i];
    if (t > t_max) s = std::min(s, t_max / t);
  }
  return s;
}

// The Panda's reflexes, in software: the external force at the hand (the arm's estimate, which
// sees contact anywhere on the arm, or the wrist sensor), any external joint torque, any joint
// velocity over its threshold. Returns true and records the reason when one is exceeded.
bool AvatarController::safety_check(const AvatarInput& in, const ControllerOutput& out) noexcept {
  const SafetyParams& p = params_.safety;
  if (!p.enabled) return false;
  const JointLimits& lim = model_->limits();
  const Eigen::Index n = model_->n_joints();
  std::size_t pos = 0;
  // Filtered estimates (finite inputs only; a non-finite sample leaves the filter as it was).
  const bool tau_ok = in.tau_ext_Nm.size() == n && in.tau_ext_Nm.allFinite();
  if (!safety_primed_) {
    f_ext_filtered_ =
        in.F_ext_root.head<3>().allFinite() ? Eigen::Vector3d(in.F_ext_root.head<3>()) : Eigen::Vector3d::Zero();
    tau_ext_filtered_ = tau_ok ? in.tau_ext_Nm : JointVec::Zero(n);
    safety_primed_ = true;
  } else {
    if (in.F_ext_root.head<3>().allFinite())
      f_ext_filtered_ += safety_alpha_ * (in.F_ext_root.head<3>() - f_ext_filtered_);
    if (tau_ok) tau_ext_filtered_ += safety_alpha_ * (in.tau_ext_Nm - tau_ext_filtered_);
  }
  const double f_ext = f_ext_filtered_.norm();
  const double f_sensor = out.F_hand.head<3>().norm();
  if (f_ext > p.force_N || f_sensor > p.force_N) {
    stop_reason_ = shm::StopReason::kForce;
    append(stop_text_, sizeof(stop_text_), pos, "safety stop: hand force ");
    append_number(stop_text_, sizeof(stop_text_), pos, std::max(f_ext, f_sensor));
    append(stop_text_, sizeof(stop_text_), pos, f_ext >= f_sensor ? " N (arm estimate) > " : " N (wrist sensor) > ");
    append_number(stop_text_, sizeof(stop_text_), pos, p.force_N);
    append(stop_text_, sizeof(stop_text_), pos, " N");
    return true;
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    const double tau_limit = p.torque_fraction * lim.tau_max_Nm[i];
    const double tau_ext = std::abs(tau_ext_filtered_[i]);
    const double dq_limit = p.velocity_fraction * lim.dq_max_rad_s[i];
    const double dq = std::abs(in.dq_rad_s[i]);
    const bool torque = tau_ext > tau_limit;
    if (!torque && !(dq > dq_limit)) continue;
    stop_reason_ = torque ? shm::StopReason::kTorque : shm::StopReason::kVelocity;
    const char digit[2] = {static_cast<char>('1' + i), '\0'};
    append(stop_text_, sizeof(stop_text_), pos,
           torque ? "safety stop: external torque joint " : "safety stop: velocity joint ");
    append(stop_text_, sizeof(stop_text_), pos, digit);
    append(stop_text_, sizeof(stop_text_), pos, " ");
    append_number(stop_text_, sizeof(stop_text_), pos, torque ? tau_ext : dq);
    append(stop_text_, sizeof(stop_text_), pos, torque ? " Nm > " : " rad/s > ");
    append_number(stop_text_, sizeof(stop_text_), pos, torque ? tau_limit : dq_limit);
    append(stop_text_, sizeof(stop_text_), pos, torque ? " Nm" : " rad/s");
    return true;
  }
  return false;
}

void AvatarController::update(const AvatarInput& in, ControllerOutput& out) noexcept {
  if (ramp_.active()) {
    ramp_.step(dt_s_);
    params_ = ramp_.current();
  }
  const ArmModel& m = *model_;
  const Eigen::Index n = m.n_joints();
  zero_terms(out, n);
  const ArmState state_before = state_;

  measure_hand(m, in.q_rad, in.dq_rad_s, in.F_sensor_raw, params_.ft, J_root_, out);
  // f_panda in the hand frame (the wrench is already about the hand origin; rotate only).
  const Eigen::Matrix3d R_hand_root = out.T_common_hand.linear().transpose();
  out.F_feedback_hand.head<3>() = R_hand_root * in.F_ext_root.head<3>();
  out.F_feedback_hand.tail<3>() = R_hand_root * in.F_ext_root.tail<3>();

  // State machine (docs/control.md): idle/holding -> initialising (3 s fade) -> tracking ->
  // holding (no command for 100 ms); any moving state -> stopped (safety) -> holding (ack or auto
  // restart) -> initialising; shutdown -> holding for good.
  out.fresh = in.command_valid && age_s(in.now_ns, in.command_rx_ns) <= params_.command_timeout_s;
  if (hold_requested_) {
    if (state_ != ArmState::kHolding)
      enter(ArmState::kHolding, in.now_ns, out.T_common_hand, "shutdown: safe hold requested");
  } else if (state_ == ArmState::kStopped) {
    const bool auto_restart =
        params_.safety.auto_restart_s > 0.0 && age_s(in.now_ns, state_since_ns_) >= params_.safety.auto_restart_s;
    if (ack_requested_ || auto_restart) {
      enter(ArmState::kHolding, in.now_ns, out.T_common_hand,
            ack_requested_ ? "safety stop acknowledged" : "safety stop: automatic restart");
    }
  } else if ((state_ == ArmState::kInitialising || state_ == ArmState::kTracking || state_ == ArmState::kHolding) &&
             safety_check(in, out)) {
    enter(ArmState::kStopped, in.now_ns, out.T_common_hand, stop_text_);
  }
  ack_requested_ = false;
  // (Leaving the stop ends this cycle in holding, so the event ring shows stopped -> holding with
  // its reason, and holding -> initialising one cycle later.)
  if (!hold_requested_ && state_ != ArmState::kStopped && state_before != ArmState::kStopped) {
    if (!out.fresh) {
      if (state_ == ArmState::kInitialising || state_ == ArmState::kTracking) {
        enter(ArmState::kHolding, in.now_ns, out.T_common_hand, "no command for 100 ms: holding the current pose");
      }
    } else if (state_ == ArmState::kIdle || state_ == ArmState::kHolding) {
      enter(ArmState::kInitialising, in.now_ns, out.T_common_hand,
            state_ == ArmState::kIdle ? "first command: initialisation fade" : "command again: initialisation fade");
    }
  }

  // A new goal source (control mode, docs/modes.md): fade again, from the goal in use, never a jump.
  if (reinit_requested_) {
    reinit_requested_ = false;
    if (!hold_requested_ && (state_ == ArmState::kTracking || state_ == ArmState::kInitialising)) {
      enter(ArmState::kInitialising, in.now_ns, T_goal_prev_, "goal source changed: initialisation fade");
      coast_ = true;
      V_coast_ = V_goal_prev_;
    }
  }

  Vector6 V_goal = Vector6::Zero();
  Eigen::Isometry3d T_goal = T_hold_;
  int term = shm::kTermCmd;
  if (state_ == ArmState::kInitialising) {
    const double s = params_.init_duration_s > 0.0 ? age_s(in.now_ns, state_since_ns_) / params_.init_duration_s : 1.0;
    if (s >= 1.0) {
      enter(ArmState::kTracking, in.now_ns, out.T_common_hand, "initialisation complete");
    } else {
      if (coast_) {
        // Re-initialisation: the old goal keeps its velocity, falling linearly to rest over
        // kReinitCoastS, and the goal velocity blends from it to the new source's with the fade.
        const double c = std::max(0.0, 1.0 - age_s(in.now_ns, state_since_ns_) / kReinitCoastS);
        const Vector6 V_from = c * V_coast_;
        T_init_from_.translation() += dt_s_ * V_from.head<3>();
        const double w_rad_s = V_from.tail<3>().norm();
        if (w_rad_s > 1e-12) {
          const Eigen::Matrix3d dR(Eigen::AngleAxisd(w_rad_s * dt_s_, V_from.tail<3>() / w_rad_s));
          const Eigen::Matrix3d R_from = dR * T_init_from_.linear();
          T_init_from_.linear() = R_from;
        }
        V_goal = (1.0 - s) * V_from + s * params_.velocity_feedforward * in.V_common_goal;
      } else {
        // The goal velocity blends in with the fade (the goal's own velocity is s V plus the
        // fade's drift), so the damping force does not step by D V when tracking begins.
        V_goal = s * params_.velocity_feedforward * in.V_common_goal;
      }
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
  T_goal_prev_ = T_goal;
  V_goal_prev_ = V_goal;
  out.stop_reason = stop_reason_;
  out.reason = state_ != state_before ? reason_ : "";

  // Cartesian impedance: tau = J^T (-S dp - D (J dq - V_goal)), J the zero (root) Jacobian.
  const Vector6 dp = pose_error(out.T_common_hand, T_goal);
  Vector6 F_spring = -params_.stiffness * dp;
  out.push_budget_scale = push_budget_scale(F_spring);
  F_spring *= out.push_budget_scale;
  // Contact gate of the feedforward (AvatarParams::feedforward_fade_*).
  double ff_target = 1.0;
  if (params_.feedforward_fade_end_N > params_.feedforward_fade_start_N) {
    const double f_ext = in.F_ext_root.head<3>().allFinite() ? in.F_ext_root.head<3>().norm() : 0.0;
    const double f_contact = std::max(f_ext, out.F_hand.head<3>().allFinite() ? out.F_hand.head<3>().norm() : 0.0);
    ff_target = std::clamp((params_.feedforward_fade_end_N - f_contact) /
                               (params_.feedforward_fade_end_N - params_.feedforward_fade_start_N),
                           0.0, 1.0);
  }
  feedforward_gate_ = std::clamp(ff_target, feedforward_gate_ - dt_s_ / kFeedforwardDropS,
                                 feedforward_gate_ + dt_s_ / kFeedforwardRestoreS);
  out.feedforward_gate = feedforward_gate_;
  // The damping, bounded by the arm's inertia at the hand (docs/control.md "Damping and the control
  // period"): D itself for the Panda, less in the directions of a light wrist.
  m.mass(in.q_rad, M_);
  bound_cartesian_damping(params_.damping, J_root_, M_, dt_s_, kDampingShareMax, D_);
  const Vector6 F = F_spring - D_ * (out.V_common_hand - feedforward_gate_ * V_goal);
  out.terms[term] = J_root_.transpose() * F;
  null_space_term(params_.null_space, J_root_, in.q_rad, in.dq_rad_s, M_, dt_s_, P_, B_, out.terms[shm::kTermNull]);
  m.coriolis(in.q_rad, in.dq_rad_s, out.terms[shm::kTermCoriolis]);

  JointVec tau =
      out.terms[shm::kTermCmd] + out.terms[shm::kTermInit] + out.terms[shm::kTermNull] + out.terms[shm::kTermCoriolis];
  out.torque_was_nonfinite =
      !limit_torque(tau, tau_prev_, params_.limits.tau_max_Nm, params_.limits.dtau_max_Nm_s, dt_s_);
  tau_prev_ = tau;
  out.tau_Nm = tau;
}

}  // namespace telemand::rt
