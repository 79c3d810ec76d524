#include "telemand/rt/tracker_clutch.hpp"

#include <algorithm>

#include "telemand/rt/control_common.hpp"

namespace telemand::rt {

namespace {
bool finite(const Eigen::Isometry3d& T) noexcept {
  return T.matrix().allFinite();
}
}  // namespace

void TrackerClutch::reset(const Eigen::Isometry3d& T_common_hand) noexcept TELEMAND_NONBLOCKING {
  T_goal_ = T_common_hand;
  engaged_ = false;
  button_prev_ = false;
  closed_ = false;
}

const Eigen::Isometry3d& TrackerClutch::update(const Eigen::Isometry3d& T_common_tracker, bool clutch, bool button,
                                               const Eigen::Isometry3d& T_common_hand) noexcept TELEMAND_NONBLOCKING {
  if (button && !button_prev_) closed_ = !closed_;
  button_prev_ = button;
  const bool held = clutch && finite(T_common_tracker);
  if (held && !engaged_) {
    // The press: motion counts from here, applied to where the avatar hand is (not where the last
    // goal was: a hand that lagged or was pushed does not jump back on the next press).
    T_tracker_press_ = T_common_tracker;
    T_hand_press_ = finite(T_common_hand) ? T_common_hand : T_goal_;
  }
  engaged_ = held;
  if (engaged_) {
    T_goal_.translation() =
        T_hand_press_.translation() + (T_common_tracker.translation() - T_tracker_press_.translation());
    T_goal_.linear() = T_common_tracker.linear() * T_tracker_press_.linear().transpose() * T_hand_press_.linear();
  }
  return T_goal_;
}

void TrackerHold::configure(const ArmModel& model, double fade_s, double dt_s, bool held) {
  model_ = &model;
  const int n = model.n_joints();
  step_ = dt_s / fade_s;
  dt_s_ = dt_s;
  blend_ = held ? 1.0 : 0.0;
  M_.setZero(n, n);
  tau_hold_.setZero(n);
  tau_prev_.setZero(n);
}

void TrackerHold::update(bool hold, bool tracking, const JointVec& q, const JointVec& dq, const JointVec& tau_max_Nm,
                         const JointVec& dtau_max_Nm_s, JointVec& tau_Nm) noexcept TELEMAND_NONBLOCKING {
  blend_ = std::clamp(blend_ + (hold ? step_ : -step_), 0.0, 1.0);
  if (blend_ > 0.0 && tracking) {
    model_->mass(q, M_);
    tau_hold_.noalias() = M_ * dq;
    tau_hold_ *= -1.0 / kHoldTimeS;
    tau_Nm = (1.0 - blend_) * tau_Nm + blend_ * tau_hold_;
    limit_torque(tau_Nm, tau_prev_, tau_max_Nm, dtau_max_Nm_s, dt_s_);
  }
  tau_prev_ = tau_Nm;
}

}  // namespace telemand::rt
