#include "telemand/rt/joint_motion.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "telemand/rt/control_common.hpp"

namespace telemand::rt {

double MinJerk::s(double tau) noexcept {
  const double t = std::clamp(tau, 0.0, 1.0);
  return t * t * t * (10.0 + t * (-15.0 + 6.0 * t));
}
double MinJerk::ds(double tau) noexcept {
  const double t = std::clamp(tau, 0.0, 1.0);
  return t * t * (30.0 + t * (-60.0 + 30.0 * t));
}
double MinJerk::dds(double tau) noexcept {
  const double t = std::clamp(tau, 0.0, 1.0);
  return t * (60.0 + t * (-180.0 + 120.0 * t));
}

double min_jerk_duration(const JointVec& q_from, const JointVec& q_to, const JointVec& dq_peak_rad_s,
                         const JointVec& ddq_peak_rad_s2, double min_duration_s) noexcept {
  double T = std::max(min_duration_s, 0.0);
  for (Eigen::Index i = 0; i < q_from.size(); ++i) {
    const double d = std::abs(q_to[i] - q_from[i]);
    // peak velocity 1.875 d / T, peak acceleration 5.7735 d / T^2
    if (dq_peak_rad_s[i] > 0.0) T = std::max(T, MinJerk::kPeakVelocity * d / dq_peak_rad_s[i]);
    if (ddq_peak_rad_s2[i] > 0.0) T = std::max(T, std::sqrt(MinJerk::kPeakAcceleration * d / ddq_peak_rad_s2[i]));
  }
  return T;
}

void MinJerkJointMove::start(const JointVec& q_from, const JointVec& q_to, double duration_s) noexcept {
  q_from_ = q_from;
  q_to_ = q_to;
  duration_s_ = std::max(duration_s, 0.0);
}

void MinJerkJointMove::sample(double t_s, JointVec& q, JointVec& dq, JointVec& ddq) const noexcept {
  const JointVec delta = q_to_ - q_from_;
  if (duration_s_ <= 0.0 || t_s >= duration_s_) {
    q = q_to_;
    dq.setZero(q_to_.size());
    ddq.setZero(q_to_.size());
    return;
  }
  const double tau = std::max(t_s, 0.0) / duration_s_;
  q = q_from_ + MinJerk::s(tau) * delta;
  dq = (MinJerk::ds(tau) / duration_s_) * delta;
  ddq = (MinJerk::dds(tau) / (duration_s_ * duration_s_)) * delta;
}

JointMotionParams default_joint_motion_params(const ArmModel& model) {
  const int n = model.n_joints();
  JointMotionParams p;
  // franka_example_controllers joint_impedance: k = {600, 600, 600, 600, 250, 150, 50}; damping
  // lower than its {50, 50, 50, 50, 30, 25, 15}: the last joint carries only the hand about its
  // axis (~0.007 kg m^2), where 15 Nms/rad at 1 kHz would exceed the explicit-damping limit 2 I/dt.
  constexpr double kK[kMaxJoints] = {600, 600, 600, 600, 250, 150, 50, 50};
  constexpr double kD[kMaxJoints] = {30, 30, 30, 30, 10, 6, 2, 2};
  p.stiffness_Nm_rad.resize(n);
  p.damping_Nms_rad.resize(n);
  for (int i = 0; i < n; ++i) {
    // Shorter arms (6 joints): the wrist gains stay on the last three joints.
    const int k = i < n - 3 ? std::min(i, 3) : 4 + (i - (n - 3));
    p.stiffness_Nm_rad[i] = kK[k];
    p.damping_Nms_rad[i] = kD[k];
  }
  p.dq_peak_rad_s = model.limits().dq_max_rad_s.cwiseMin(JointVec::Constant(n, 2.0)) * 0.4;
  p.ddq_peak_rad_s2 = JointVec::Constant(n, 1.0);
  p.tau_max_Nm = model.limits().tau_max_Nm;
  p.dtau_max_Nm_s = JointVec::Constant(n, 1000.0);
  return p;
}

void JointMotionController::configure(const ArmModel& model, const JointMotionParams& p, double dt_s) {
  const int n = model.n_joints();
  for (const JointVec* v : {&p.stiffness_Nm_rad, &p.damping_Nms_rad, &p.dq_peak_rad_s, &p.ddq_peak_rad_s2,
                            &p.tau_max_Nm, &p.dtau_max_Nm_s}) {
    if (v->size() != n) {
      throw std::invalid_argument("JointMotionController: a parameter vector has " + std::to_string(v->size()) +
                                  " entries, the arm " + std::to_string(n) + " joints");
    }
  }
  if (!(dt_s > 0.0)) throw std::invalid_argument("JointMotionController: dt_s must be positive");
  model_ = &model;
  p_ = p;
  dt_s_ = dt_s;
  q_ref_.setZero(n);
  dq_ref_.setZero(n);
  ddq_ref_.setZero(n);
  tau_prev_.setZero(n);
  tau_c_.setZero(n);
  move_.start(q_ref_, q_ref_, 0.0);
}

void JointMotionController::reset(const JointVec& q_now, const JointVec& tau_prev, std::uint64_t now_ns) noexcept {
  q_ref_ = q_now;
  dq_ref_.setZero(q_now.size());
  ddq_ref_.setZero(q_now.size());
  tau_prev_ = tau_prev;
  move_.start(q_now, q_now, 0.0);
  move_start_ns_ = now_ns;
  slow_ = false;
}

void JointMotionController::move_to(const JointVec& q_goal, std::uint64_t now_ns) noexcept {
  const JointLimits& lim = model_->limits();
  const JointVec goal = q_goal.cwiseMax(lim.q_min_rad).cwiseMin(lim.q_max_rad);
  // From the current reference, so a new move while one is running stays continuous in position
  // (a move is only issued once the previous one has ended, when the reference rests).
  const double T = min_jerk_duration(q_ref_, goal, p_.dq_peak_rad_s, p_.ddq_peak_rad_s2, p_.min_duration_s);
  move_.start(q_ref_, goal, T);
  move_start_ns_ = now_ns;
  slow_ = false;
}

bool JointMotionController::arrived(std::uint64_t now_ns) const noexcept {
  return now_ns >= move_start_ns_ && static_cast<double>(now_ns - move_start_ns_) * 1e-9 >= move_.duration_s() - 1e-12;
}

bool JointMotionController::settled(std::uint64_t now_ns) const noexcept {
  return arrived(now_ns) && slow_ && now_ns >= slow_since_ns_ &&
         static_cast<double>(now_ns - slow_since_ns_) * 1e-9 >= p_.settled_window_s - 1e-12 &&
         static_cast<double>(now_ns - move_start_ns_) * 1e-9 >= move_.duration_s() + p_.settle_s - 1e-12;
}

bool JointMotionController::update(std::uint64_t now_ns, const JointVec& q, const JointVec& dq,
                                   JointVec& tau_Nm) noexcept {
  const double t = now_ns >= move_start_ns_ ? static_cast<double>(now_ns - move_start_ns_) * 1e-9 : 0.0;
  move_.sample(t, q_ref_, dq_ref_, ddq_ref_);
  tau_Nm = p_.stiffness_Nm_rad.cwiseProduct(q_ref_ - q) + p_.damping_Nms_rad.cwiseProduct(dq_ref_ - dq);
  if (p_.coriolis) {
    model_->coriolis(q, dq, tau_c_);
    tau_Nm += tau_c_;
  }
  const bool slow = dq.cwiseAbs().maxCoeff() < p_.settled_velocity_rad_s;
  if (slow && !slow_) slow_since_ns_ = now_ns;
  slow_ = slow;
  const bool finite = limit_torque(tau_Nm, tau_prev_, p_.tau_max_Nm, p_.dtau_max_Nm_s, dt_s_);
  tau_prev_ = tau_Nm;
  return finite;
}

}  // namespace telemand::rt
