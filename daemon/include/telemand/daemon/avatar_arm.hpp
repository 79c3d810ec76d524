// The avatar arm's role in the cycle (arm_cycle.hpp): the robot arm's controller
// (rt::AvatarController) fed with the operator's commands (delayed by the link emulation), the goal
// source of tracker mode, the hand (the glove map, or tracker mode's open/closed poses) and the
// tracking error statistics. It sends this side's AvatarFeedback. Realtime members: noexcept
// TELEMAND_NONBLOCKING.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "telemand/daemon/arm_role.hpp"
#include "telemand/daemon/link_emulator.hpp"
#include "telemand/daemon/tracking_error.hpp"
#include "telemand/rt/controllers.hpp"
#include "telemand/rt/hand_control.hpp"
#include "telemand/shm/realtime.hpp"
#include "telemand/shm/records.hpp"

namespace telemand::daemon {

class AvatarArm final : public ArmRole {
 public:
  /// Setup: the rings fb.<side> and cmd.<side>.
  AvatarArm(ArmContext& arm, const shm::Segment& segment);

  /// Setup: the controller's parameters.
  void configure(const rt::AvatarParams& p);
  /// The controller's parameters in use (the thread running the cycle only, or while it is stopped).
  const rt::AvatarParams& params() const noexcept { return av_.params(); }
  const rt::AvatarInput& input() const noexcept { return in_; }
  /// Tracking error between the operator's command and the avatar hand, while tracking, whole-run
  /// and split into free motion and contact (report, paper's 6.6 mm; docs/report.md).
  const TrackingErrorSplit& tracking_error() const noexcept { return tracking_error_; }
  /// The link emulation's operator -> avatar direction of this side (inactive without `emulation`).
  const LinkEmulator<shm::TeleopCommand>& command_link() const noexcept { return cmd_link_; }

  // ArmRole.
  /// The backend's hand of this arm (when it has one) maps the operator's glove and reports its
  /// currents in the feedback.
  void configure_hands(const rt::HandMapConfig& c) override;
  /// Tracker mode's open and closed hand poses (c.n_channels values each, docs/modes.md); the hand
  /// moves to them at the channels' rate limits. Throws std::invalid_argument for a wrong count.
  void configure_tracker_hand(const rt::HandMapConfig& c, const std::vector<double>& open_rad,
                              const std::vector<double>& closed_rad) override;
  void set_params(const ArmParams& p) noexcept TELEMAND_NONBLOCKING override;
  const rt::TorqueLimits& limits() const noexcept TELEMAND_NONBLOCKING override { return av_.params().limits; }
  const rt::FtCalibration& ft_calibration() const noexcept TELEMAND_NONBLOCKING override { return av_.params().ft; }
  void reset(const rt::JointVec& q) noexcept TELEMAND_NONBLOCKING override;
  void request_hold() noexcept TELEMAND_NONBLOCKING override;
  /// Acknowledges a safety stop.
  void acknowledge() noexcept TELEMAND_NONBLOCKING override;
  void read(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING override;
  const rt::JointVec& q() const noexcept TELEMAND_NONBLOCKING override { return in_.q_rad; }
  const rt::JointVec& dq() const noexcept TELEMAND_NONBLOCKING override { return in_.dq_rad_s; }
  const rt::Vector6& F_sensor_raw() const noexcept TELEMAND_NONBLOCKING override { return in_.F_sensor_raw; }
  void control(bool calibrating) noexcept TELEMAND_NONBLOCKING override;
  void write(std::uint64_t now_ns, bool drop, bool calibrating) noexcept TELEMAND_NONBLOCKING override;
  void write_fault_devices(const rt::JointVec&) noexcept TELEMAND_NONBLOCKING override {}
  void write_fault_record(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING override;
  void resume() noexcept TELEMAND_NONBLOCKING override;

 private:
  const SlotDevice& hand() const noexcept { return arm_.device(TM_SLOT_HAND); }
  /// The operator's newest command (checked, delayed by the link emulation) into the input: goal,
  /// goal source, hand mode.
  void read_command(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING;
  /// Reads the hand into hand_ (hand_state_valid_) and, the first time, starts the glove map's rate
  /// limit at the measured fingers.
  bool read_hand_state() noexcept TELEMAND_NONBLOCKING;
  /// The glove map: glove joints of the newest command -> channel targets -> write_hand.
  void write_hand_map(bool command_fresh, bool allow_motion) noexcept TELEMAND_NONBLOCKING;
  /// Tracker mode: the open or closed hand pose.
  void write_hand_pose(bool allow_motion) noexcept TELEMAND_NONBLOCKING;
  void send_feedback(std::uint64_t now_ns, bool calibrating) noexcept TELEMAND_NONBLOCKING;

  ArmContext& arm_;
  rt::AvatarController av_;
  rt::AvatarInput in_;
  rt::PassivityLayer passivity_;  // the avatar port's observer and controller (docs/control.md "Passivity")
  Eigen::Isometry3d T_cmd_goal_ = Eigen::Isometry3d::Identity();  // the command's goal (before the offset)
  rt::Vector6 V_cmd_goal_ = rt::Vector6::Zero();                  // its twist (before the PC)

  // The operator's commands.
  shm::RingWriter<shm::AvatarFeedback> fb_w_;
  shm::RingReader<shm::TeleopCommand> cmd_r_;
  shm::TeleopCommand rx_cmd_{};  // the ring's newest record
  shm::TeleopCommand cmd_{};     // the newest delivered one (through the link emulation when it is on)
  shm::AvatarFeedback fb_{};
  LinkEmulator<shm::TeleopCommand> cmd_link_;
  std::uint64_t last_rx_seq_ = 0, tx_seq_ = 0;
  bool command_fresh_ = false;                                 // a command record was taken this cycle
  bool partner_faulted_ = false;                               // the operator's last record said fault
  bool cmd_source_known_ = false, goal_from_tracker_ = false;  // the goal source of the latest command

  // The hand (docs/hands.md): the glove map, tracker mode's poses.
  bool hands_on_ = false;     // configure_hands() found the hand of this arm
  bool hand_primed_ = false;  // the map's rate limit starts from a measured hand state
  bool hand_state_valid_ = false;
  double fb_fade_ = 1.0;  // the feedback's force share: falls to 0 over kFtFadeS in the F/T hold
  static constexpr double kFtFadeS = 0.3;
  int hand_channels_ = 0;
  tm_hand_state hand_{};
  tm_hand_command hand_cmd_{};
  rt::HandMapper hand_map_;
  bool tracker_poses_ = false;  // configure_tracker_hand() gave the poses
  bool hand_pose_mode_ = false, hand_pose_closed_ = false;
  rt::HandPoseSlew hand_pose_;

  TrackingErrorSplit tracking_error_;
};

}  // namespace telemand::daemon
