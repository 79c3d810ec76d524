// A 10 s scripted workout of the two full controllers of one side (operator left arm on the
// operator station, avatar left arm on the avatar torso), built so that every branch of the
// cycle code runs: limit avoidance near the position and velocity limits, the predictive model
// (IK seeded with "received" avatar joints), tau_diff, the oscillation observer driven by an
// oscillating avatar force, stale feedback and its fade, the link gain, a hot-reload ramp; on the
// avatar: tracking a moving goal, a safety stop on force, the acknowledgement, the 3 s
// initialisation, a command timeout into the hold and back, a hot-reload ramp.
//
// Used by the RealtimeSanitizer run (tests/rtsan/rtsan_cycles.cpp) and the allocation count
// (tests/rt/test_controllers_alloc.cpp): step() is the realtime part, everything else is setup.
// The coverage counters let both prove that the workout reached what it claims to exercise.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>

#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/controllers.hpp"

namespace telemand::test {

struct ControllerCoverage {
  int operator_beta_below_half = 0;     // observer removed most of the feedback
  int operator_alpha_below_one = 0;     // limit avoidance scaled the command
  int operator_limit_torque = 0;        // tau_lo non-zero
  int operator_ik_run = 0;              // predictive model solved (ik_status != 3)
  int operator_model_torque = 0;        // tau_la non-zero
  int operator_diff_torque = 0;         // tau_diff non-zero
  int operator_stale = 0;               // feedback not fresh
  int avatar_tracking = 0, avatar_initialising = 0, avatar_holding = 0, avatar_stopped = 0;
};

class ControllerWorkout {
 public:
  static constexpr int kCycles = 10'000;  // 10 s at 1 kHz

  explicit ControllerWorkout(const std::string& source_dir) {
    rt::ArmModelSpec o;
    o.urdf_path = source_dir + "/config/urdf/operator_station.urdf";
    o.root_link = "operator_station";
    o.base_link = "left_panda_link0";
    o.tip_link = "left_palm";
    o.ft_link = "left_ft_sensor";
    rt::ArmModelSpec a = o;
    a.urdf_path = source_dir + "/config/urdf/avatar.urdf";
    a.root_link = "avatar_torso";
    op_model_ = rt::ArmModel::load(o);
    av_model_ = rt::ArmModel::load(a);
    predict_model_ = rt::ArmModel::load(a);  // the operator's own instance (scratch memory)
    n_ = op_model_->n_joints();

    op_params_.limits.tau_max_Nm = op_model_->limits().tau_max_Nm;
    op_params_.limits.dtau_max_Nm_s = rt::JointVec::Constant(n_, 1000.0);
    op_params_.null_space.q_null_rad = mid_range(*op_model_);
    op_params_.null_space.stiffness_Nm_rad = 1.0;
    op_params_.null_space.damping_Nms_rad = 0.5;
    op_params_.limit_avoidance.gamma_p_Nm_rad = 2.0;
    op_params_.limit_avoidance.gamma_v_Nm_rad_s = 2.0;
    op_params_.predictive.limit_avoidance.gamma_p_Nm_rad = 2.0;
    op_params_.predictive.limit_avoidance.gamma_v_Nm_rad_s = 2.0;
    op_.configure(*op_model_, predict_model_.get(), op_params_, 1e-3);

    av_params_.stiffness = rt::Matrix6::Identity() * 1000.0;
    av_params_.stiffness.diagonal().tail<3>().setConstant(50.0);
    av_params_.damping = rt::Matrix6::Identity() * 80.0;
    av_params_.damping.diagonal().tail<3>().setConstant(5.0);
    av_params_.limits.tau_max_Nm = av_model_->limits().tau_max_Nm;
    av_params_.limits.dtau_max_Nm_s = rt::JointVec::Constant(n_, 1000.0);
    av_params_.null_space.q_null_rad = mid_range(*av_model_);
    av_params_.null_space.stiffness_Nm_rad = 2.0;
    av_params_.null_space.damping_Nms_rad = 1.0;
    av_.configure(*av_model_, av_params_, 1e-3);

    q0_ = mid_range(*av_model_);
    q0_[0] = 0.4 * av_model_->limits().q_max_rad[0];
    q0_[1] = 0.3 * av_model_->limits().q_min_rad[1] + 0.7 * q0_[1];
    q0_[3] = 0.5 * (av_model_->limits().q_min_rad[3] + q0_[3]);
    op_.reset(q0_);
    av_.reset(q0_);
    av_model_->fk(q0_, T0_);

    // The parameter sets a hot reload hands over at cycles 8000 (stiffer avatar, other gains).
    op_params_reload_ = op_params_;
    op_params_reload_.feedback_gain = 1.5;
    op_params_reload_.null_space.stiffness_Nm_rad = 2.0;
    av_params_reload_ = av_params_;
    av_params_reload_.stiffness *= 1.5;

    op_in_.q_rad = q0_;
    op_in_.dq_rad_s = rt::JointVec::Zero(n_);
    op_in_.q_avatar_rad = q0_;
    av_in_.q_rad = q0_;
    av_in_.dq_rad_s = rt::JointVec::Zero(n_);
    av_in_.tau_ext_Nm = rt::JointVec::Zero(n_);
  }

  /// One cycle of both controllers at cycle index i in [0, kCycles). Realtime context.
  void step(int i) noexcept {
    const std::uint64_t now_ns = static_cast<std::uint64_t>(i + 1) * 1'000'000;
    const double t = 1e-3 * i;
    const rt::JointLimits& lim = op_model_->limits();

    // Operator arm: the human's motion around q0, joint 0 swept into its position limit region
    // (t_p = 10 deg) and joint 6 moved fast (velocity limit region) during 1-3 s.
    for (int j = 0; j < n_; ++j) {
      op_in_.q_rad[j] = q0_[j] + 0.1 * std::sin(0.7 * t * (j + 1));
      op_in_.dq_rad_s[j] = 0.07 * (j + 1) * std::cos(0.7 * t * (j + 1));
    }
    if (t > 1.0 && t < 5.0) {
      // A smooth excursion over 4 s (no step: the avatar's plant below follows within its
      // velocity limits, peak (q_near - q0) pi / 4 = 1.3 rad/s for joint 1).
      const double s = std::pow(std::sin(M_PI * (t - 1.0) / 4.0), 2);
      const double q_near = lim.q_max_rad[0] - 0.06;  // 3.4 deg from the limit, inside t_p
      op_in_.q_rad[0] += s * (q_near - op_in_.q_rad[0]);
      op_in_.dq_rad_s[n_ - 1] = s * 0.9 * lim.dq_max_rad_s[n_ - 1];
    }
    op_in_.now_ns = now_ns;
    op_in_.F_sensor_raw << 2.0 * std::sin(t), 1.0, -3.0, 0.05, 0.0, 0.02;
    // Feedback: received every cycle except during 5.0-5.5 s (stale: fades out, then back in).
    const bool feedback_arrives = !(t >= 5.0 && t < 5.5);
    if (feedback_arrives) {
      op_in_.feedback_valid = true;
      op_in_.feedback_rx_ns = now_ns;
      // An oscillation at the observer's bin (3 of 512 at 1 kHz: 5.86 Hz) during 0.5-4 s drives beta down; steady force else.
      const double osc = (t > 0.5 && t < 4.0) ? 15.0 * std::sin(2.0 * M_PI * 5.859375 * t) : 0.0;
      op_in_.F_avatar_hand << 5.0 + osc, 1.0, -2.0, 0.1, 0.0, 0.0;
      op_in_.F_ext_avatar_hand = op_in_.F_avatar_hand;
      op_in_.F_ext_avatar_hand[1] += 6.0;  // contact on the lower arm the wrist sensor misses
      op_in_.avatar_q_valid = true;
      op_in_.q_avatar_rad = av_in_.q_rad;
      op_in_.avatar_state = av_.state();
    }
    op_in_.link_gain = 0.75 + 0.25 * std::cos(0.3 * t);

    // Avatar arm: its measured joints lag the operator's by a low-pass (the plant), the goal is the
    // FK of the operator's joints on the avatar model (same kinematics), force on the hand at 2 s.
    for (int j = 0; j < n_; ++j) {
      const double q_new = av_in_.q_rad[j] + 0.05 * (op_in_.q_rad[j] - av_in_.q_rad[j]);
      av_in_.dq_rad_s[j] = (q_new - av_in_.q_rad[j]) / 1e-3;
      av_in_.q_rad[j] = q_new;
    }
    av_in_.now_ns = now_ns;
    const bool command_arrives = !(t >= 7.0 && t < 7.4);  // 400 ms gap: the 100 ms hold
    if (command_arrives) {
      av_in_.command_valid = true;
      av_in_.command_rx_ns = now_ns;
      av_model_->fk(op_in_.q_rad, av_in_.T_common_goal);
      av_in_.V_common_goal.setZero();
    }
    av_in_.F_ext_root.setZero();
    if (t >= 2.0 && t < 2.3) av_in_.F_ext_root << 0.0, 0.0, -150.0, 0.0, 0.0, 0.0;  // over 80 N
    av_in_.F_sensor_raw = av_in_.F_ext_root;
    if (i == 2600) av_.acknowledge();
    if (i == 8000) {
      op_.set_params(op_params_reload_, 0.5);
      av_.set_params(av_params_reload_, 0.5);
    }

    op_.update(op_in_, op_out_);
    av_.update(av_in_, av_out_);

    if (av_out_.state == shm::ArmState::kStopped && first_stop_[0] == '\0' && av_out_.reason[0] != '\0') {
      std::strncpy(first_stop_, av_out_.reason, sizeof(first_stop_) - 1);
      first_stop_cycle_ = i;
    }
    cov_.operator_beta_below_half += op_out_.beta < 0.5;
    cov_.operator_alpha_below_one += op_out_.alpha.minCoeff() < 0.999;
    cov_.operator_limit_torque += op_out_.terms[shm::kTermLimitOp].norm() > 0.0;
    cov_.operator_ik_run += op_out_.ik_status != 3u;
    cov_.operator_model_torque += op_out_.terms[shm::kTermLimitAvatar].norm() > 0.0;
    cov_.operator_diff_torque += op_out_.terms[shm::kTermDiff].norm() > 0.0;
    cov_.operator_stale += !op_out_.fresh;
    cov_.avatar_tracking += av_out_.state == shm::ArmState::kTracking;
    cov_.avatar_initialising += av_out_.state == shm::ArmState::kInitialising;
    cov_.avatar_holding += av_out_.state == shm::ArmState::kHolding;
    cov_.avatar_stopped += av_out_.state == shm::ArmState::kStopped;
    checksum_ += op_out_.tau_Nm.sum() + av_out_.tau_Nm.sum();
  }

  const ControllerCoverage& coverage() const { return cov_; }
  const rt::ControllerOutput& operator_out() const { return op_out_; }
  const rt::ControllerOutput& avatar_out() const { return av_out_; }
  double checksum() const { return checksum_; }
  /// The avatar's first safety stop: its reason text and cycle (-1: none).
  const char* first_stop_reason() const { return first_stop_; }
  int first_stop_cycle() const { return first_stop_cycle_; }

 private:
  static rt::JointVec mid_range(const rt::ArmModel& m) {
    return 0.5 * (m.limits().q_min_rad + m.limits().q_max_rad);
  }

  std::unique_ptr<rt::ArmModel> op_model_, av_model_, predict_model_;
  int n_ = 0;
  rt::OperatorParams op_params_, op_params_reload_;
  rt::AvatarParams av_params_, av_params_reload_;
  rt::OperatorController op_;
  rt::AvatarController av_;
  rt::JointVec q0_;
  Eigen::Isometry3d T0_ = Eigen::Isometry3d::Identity();
  rt::OperatorInput op_in_;
  rt::AvatarInput av_in_;
  rt::ControllerOutput op_out_, av_out_;
  ControllerCoverage cov_;
  double checksum_ = 0.0;
  char first_stop_[128] = {};
  int first_stop_cycle_ = -1;
};

}  // namespace telemand::test
