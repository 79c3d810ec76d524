// Tracker mode (issue 4 item 4, the user study's third control mode): a hand-pose input device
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
// Everything is realtime context: fixed size, noexcept, no allocation.
#pragma once

#include <Eigen/Geometry>

namespace telemand::rt {

class TrackerClutch {
 public:
  /// Clutch released, hand open, goal = T_common_hand (the avatar hand now). Realtime context.
  void reset(const Eigen::Isometry3d& T_common_hand) noexcept;
  /// One cycle: tracker pose (common frame), clutch and button levels, the avatar hand's measured
  /// pose. A non-finite tracker pose counts as a released clutch (the goal holds). Returns the goal.
  /// The button toggles the hand on its rising edge. Realtime context.
  const Eigen::Isometry3d& update(const Eigen::Isometry3d& T_common_tracker, bool clutch, bool button,
                                  const Eigen::Isometry3d& T_common_hand) noexcept;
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

}  // namespace telemand::rt
