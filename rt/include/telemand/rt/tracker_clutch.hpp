// Tracker mode (docs/modes.md, the user study's third control mode): a hand-pose input device
// (tracker) with a clutch and a button replaces the exoskeleton as the source of the avatar's goal.
// The avatar follows the tracker's motion only while the clutch is held, relative to where the
// avatar hand was when the clutch was pressed (a "clutched" teleoperation: the operator may
// re-grip the tracker anywhere without moving the robot); the button toggles the hand between a
// defined open and closed pose.
//
// Relative motion, with (p_t0, R_t0) the tracker pose and (p_a0, R_a0) the avatar hand pose at the
// press, both in the common frame:
//   p_goal = p_a0 + (p_t - p_t0),   R_goal = (R_t R_t0^T) R_a0
// i.e. the tracker's displacement and its rotation increment, both expressed in the common frame,
// applied to the avatar's pose at the press. Released: the goal stays where it was.
//
// TrackerHold is the operator arm's share of tracker mode: the exoskeleton is not in use, so the arm
// holds itself. Its torque blends over fade_s from the exoskeleton controller's to a joint-damping
// hold weighted by the arm's inertia,
//   tau_hold = -M(q) dq / hold_time_s,
// so every joint's velocity decays with the same time constant (a uniform joint damping gain would
// be 100 times too stiff for the light wrist joints at a 1 kHz period); the blended torque then
// passes the arm's torque and torque-rate limits (gravity compensation is the arm's own).
//
// Everything except configure() is realtime context: fixed size, noexcept, no allocation.
#pragma once

#include <Eigen/Geometry>

#include "telemand/rt/arm_model.hpp"
#include "telemand/shm/realtime.hpp"

namespace telemand::rt {

class TrackerClutch {
 public:
  /// Clutch released, hand open, goal = T_common_hand (the avatar hand now). Realtime context.
  void reset(const Eigen::Isometry3d& T_common_hand) noexcept TELEMAND_NONBLOCKING;
  /// One cycle: tracker pose (common frame), clutch and button levels, the avatar hand's measured
  /// pose. A non-finite tracker pose counts as a released clutch (the goal holds). Returns the goal.
  /// The button toggles the hand on its rising edge. Realtime context.
  const Eigen::Isometry3d& update(const Eigen::Isometry3d& T_common_tracker, bool clutch, bool button,
                                  const Eigen::Isometry3d& T_common_hand) noexcept TELEMAND_NONBLOCKING;
  const Eigen::Isometry3d& goal() const noexcept { return T_goal_; }
  bool engaged() const noexcept { return engaged_; }
  /// false: the open hand pose, true: the closed one.
  bool hand_closed() const noexcept { return closed_; }

 private:
  Eigen::Isometry3d T_goal_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_tracker_press_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_hand_press_ = Eigen::Isometry3d::Identity();
  bool engaged_ = false;
  bool button_prev_ = false;
  bool closed_ = false;
};

class TrackerHold {
 public:
  /// Tracker mode's hold: joint velocities decay with this time constant.
  static constexpr double kHoldTimeS = 0.1;
  /// Setup: the model must outlive the hold; fade_s the blend's time from 0 to 1, dt_s the cycle.
  /// held: the blend starts at 1 (an arm started in tracker mode holds from its first cycle).
  void configure(const ArmModel& model, double fade_s, double dt_s, bool held);
  /// One cycle. The blend moves toward 1 while `hold`, else toward 0, by dt_s / fade_s. While it is
  /// above 0 and the arm is tracking, tau_Nm (the exoskeleton controller's torque) becomes
  /// (1 - blend) tau_Nm + blend tau_hold, limited to tau_max_Nm and, from the torque of the last
  /// cycle, dtau_max_Nm_s. tau_Nm is the next cycle's rate-limit reference. Realtime context.
  void update(bool hold, bool tracking, const JointVec& q, const JointVec& dq, const JointVec& tau_max_Nm,
              const JointVec& dtau_max_Nm_s, JointVec& tau_Nm) noexcept TELEMAND_NONBLOCKING;
  /// The torque actually sent when update() did not run (a fault's safe torque): the next rate
  /// limit starts from it. Realtime context.
  void sent(const JointVec& tau_Nm) noexcept TELEMAND_NONBLOCKING { tau_prev_ = tau_Nm; }
  /// 0: the exoskeleton controller's torque, 1: the damping hold.
  double blend() const noexcept { return blend_; }

 private:
  const ArmModel* model_ = nullptr;
  double step_ = 1.0;
  double dt_s_ = 1e-3;
  double blend_ = 0.0;
  JointMat M_;
  JointVec tau_hold_, tau_prev_;
};

}  // namespace telemand::rt
