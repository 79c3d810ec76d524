#include "telemand/rt/calibration_driver.hpp"

#include <algorithm>

namespace telemand::rt {

void CalibrationDriver::configure(const ArmModel& model, const JointMotionParams& motion, double dt_s,
                                  double move_timeout_s) {
  model_ = &model;
  motion_.configure(model, motion, dt_s);
  acc_.start(1, model.n_joints());
  move_timeout_s_ = move_timeout_s;
  phase_ = Phase::kIdle;
  release_pending_ = false;
  status_ = CalibrationStatus{};
  status_.n_joints = static_cast<std::uint32_t>(model.n_joints());
}

void CalibrationDriver::report(CalibrationStatus::Result r, CalibrationStatus::Failure f,
                               const JointVec& q) noexcept TELEMAND_NONBLOCKING {
  status_.id = command_id_;
  status_.result = r;
  status_.failure = f;
  for (Eigen::Index i = 0; i < q.size() && i < kMaxJoints; ++i) status_.q_rad[static_cast<std::size_t>(i)] = q[i];
  statuses_.post(status_);
}

void CalibrationDriver::start(const CalibrationCommand& c, std::uint64_t now_ns, const JointVec& q,
                              const JointVec& tau_prev) noexcept TELEMAND_NONBLOCKING {
  command_id_ = c.id;
  phase_since_ns_ = now_ns;
  status_.samples = 0;
  status_.t_begin_ns = status_.t_end_ns = 0;
  const auto n = static_cast<Eigen::Index>(model_->n_joints());
  switch (c.kind) {
    case CalibrationCommand::kBegin:
      motion_.reset(q, tau_prev, now_ns);
      phase_ = Phase::kHolding;
      report(CalibrationStatus::kDone, CalibrationStatus::kNoFailure, q);
      return;
    case CalibrationCommand::kMove: {
      if (phase_ == Phase::kIdle) {
        report(CalibrationStatus::kFailed, CalibrationStatus::kNotActive, q);
        return;
      }
      JointVec goal(n);
      for (Eigen::Index i = 0; i < n; ++i) goal[i] = c.q_goal_rad[static_cast<std::size_t>(i)];
      motion_.move_to(goal, now_ns);
      phase_ = Phase::kMoving;
      return;
    }
    case CalibrationCommand::kMeasure:
      if (phase_ == Phase::kIdle) {
        report(CalibrationStatus::kFailed, CalibrationStatus::kNotActive, q);
        return;
      }
      acc_.start(static_cast<int>(c.n_samples), static_cast<int>(n));
      max_speed_ = 0.0;
      last_sample_ns_ = now_ns;
      status_.t_begin_ns = now_ns;
      phase_ = Phase::kMeasuring;
      return;
    case CalibrationCommand::kEnd:
      phase_ = Phase::kIdle;
      report(CalibrationStatus::kDone, CalibrationStatus::kNoFailure, q);
      return;
    case CalibrationCommand::kNone:
      return;
  }
}

CalibrationDriver::Cycle CalibrationDriver::cycle(std::uint64_t now_ns, const JointVec& q, const JointVec& dq,
                                                  std::uint64_t ft_seq, const Vector6& F_sensor_raw,
                                                  const JointVec& tau_prev,
                                                  JointVec& tau_Nm) noexcept TELEMAND_NONBLOCKING {
  now_ns_ = now_ns;
  if (release_pending_) {
    release_pending_ = false;
    return Cycle::kReleased;
  }
  if (const CalibrationCommand* c = commands_.take(); c != nullptr && c->id != command_id_) {
    const bool was_active = active();
    start(*c, now_ns, q, tau_prev);
    if (was_active && !active()) return Cycle::kReleased;
  }
  if (!active()) return Cycle::kInactive;

  if (!motion_.update(now_ns, q, dq, tau_Nm) && phase_ != Phase::kHolding) {
    report(CalibrationStatus::kFailed, CalibrationStatus::kArmFault, q);
    phase_ = Phase::kHolding;
  }
  const double elapsed_s = static_cast<double>(now_ns - std::min(now_ns, phase_since_ns_)) * 1e-9;
  if (phase_ == Phase::kMoving) {
    if (motion_.settled(now_ns)) {
      report(CalibrationStatus::kDone, CalibrationStatus::kNoFailure, q);
      phase_ = Phase::kHolding;
    } else if (elapsed_s > move_timeout_s_) {
      report(CalibrationStatus::kFailed, CalibrationStatus::kSettleTimeout, q);
      phase_ = Phase::kHolding;
    }
  } else if (phase_ == Phase::kMeasuring) {
    max_speed_ = std::max(max_speed_, dq.cwiseAbs().maxCoeff());
    const int before = acc_.count();
    const bool full = acc_.add(ft_seq, F_sensor_raw, q);
    if (acc_.count() != before) last_sample_ns_ = now_ns;
    if (full) {
      const Vector6 mean = acc_.mean(), sd = acc_.std_dev();
      for (int k = 0; k < 6; ++k) {
        status_.F_mean[static_cast<std::size_t>(k)] = mean[k];
        status_.F_std[static_cast<std::size_t>(k)] = sd[k];
      }
      status_.samples = static_cast<std::uint32_t>(acc_.count());
      status_.t_end_ns = now_ns;
      status_.max_speed_rad_s = max_speed_;
      report(CalibrationStatus::kDone, CalibrationStatus::kNoFailure, acc_.q_mean());
      phase_ = Phase::kHolding;
    } else if (now_ns - last_sample_ns_ > 50'000'000ull) {
      report(CalibrationStatus::kFailed, CalibrationStatus::kSensorStale, q);
      phase_ = Phase::kHolding;
    }
  }
  return Cycle::kActive;
}

void CalibrationDriver::stop(CalibrationStatus::Failure why) noexcept TELEMAND_NONBLOCKING {
  if (!active()) return;
  phase_ = Phase::kIdle;
  release_pending_ = true;
  status_.id = command_id_;
  status_.result = CalibrationStatus::kFailed;
  status_.failure = why;
  statuses_.post(status_);
}

bool CalibrationDriver::take_status(CalibrationStatus& out) {
  const CalibrationStatus* s = statuses_.take();
  if (s == nullptr) return false;
  out = *s;
  return true;
}

void calibration_output(const ArmModel& model, const FtCalibration& ft, const JointVec& q, const JointVec& dq,
                        const Vector6& F_sensor_raw, const JointVec& tau_Nm, Jacobian& J,
                        ControllerOutput& out) noexcept TELEMAND_NONBLOCKING {
  out.tau_Nm = tau_Nm;
  for (auto& t : out.terms) t.setZero(tau_Nm.size());
  out.terms[shm::kTermCmd] = tau_Nm;
  out.alpha.setOnes(tau_Nm.size());
  out.beta = 1.0;
  model.fk(q, out.T_common_hand);
  model.jacobian_root(q, J);
  out.V_common_hand = J * dq;
  out.T_common_goal = out.T_common_hand;
  out.F_hand = correct_wrench(F_sensor_raw, ft, gravity_in_sensor(model, out.T_common_hand), model.T_hand_sensor());
  out.F_feedback_hand.setZero();
  out.fresh = false;
  out.torque_was_nonfinite = false;
  out.state = shm::ArmState::kHolding;
  out.reason = "F/T calibration: the arm visits the calibration poses, teleoperation paused";
}

}  // namespace telemand::rt
