// The operator arm's role in the cycle (arm_cycle.hpp): the exoskeleton's controller
// (rt::OperatorController) fed with the avatar's feedback, the link's force-feedback factor, the
// control mode's feedback gate, the glove and its brakes, and tracker mode (the tracker, its clutch
// and the arm's hold). It sends this side's TeleopCommand. Realtime members: noexcept
// TELEMAND_NONBLOCKING.
#pragma once

#include <atomic>
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "telemand/daemon/arm_role.hpp"
#include "telemand/daemon/link_emulator.hpp"
#include "telemand/link/link_quality.hpp"
#include "telemand/rt/control_mode.hpp"
#include "telemand/rt/controllers.hpp"
#include "telemand/rt/hand_control.hpp"
#include "telemand/rt/tracker_clutch.hpp"
#include "telemand/shm/realtime.hpp"
#include "telemand/shm/records.hpp"

namespace telemand::daemon {

class OperatorArm final : public ArmRole {
 public:
  /// Setup: the rings cmd.<side>, fb.<side> and, when the segment has it, "link"; the glove and
  /// tracker as the backend has them.
  OperatorArm(ArmContext& arm, const shm::Segment& segment);

  /// Setup: the controller's parameters; the feedback gate and the tracker hold start in mode().
  void configure(const rt::OperatorParams& p);
  /// Control mode (telemandctl mode, docs/modes.md): taken at the next cycle, where the force
  /// feedback (feedback term and tau_diff) ramps over rt::kModeFadeS and the glove brakes are
  /// allowed in exo-ff only; in tracker mode the goal comes from the tracker and the clutch, and the
  /// arm's torque blends over rt::kModeFadeS to a joint-damping hold (rt::TrackerHold). Any thread.
  void request_mode(rt::ControlMode m) noexcept {
    mode_request_.store(static_cast<std::uint32_t>(m), std::memory_order_relaxed);
  }
  rt::ControlMode mode() const noexcept {
    return static_cast<rt::ControlMode>(mode_request_.load(std::memory_order_relaxed));
  }
  /// The backend has this side's tracker (TM_SLOT_TRACKER) and the predictive model's avatar arm
  /// model (the clutch needs the avatar hand pose): tracker mode is available.
  bool tracker_available() const noexcept { return has_tracker_ && arm_.setup().avatar_model != nullptr; }
  /// The controller's parameters in use (the thread running the cycle only, or while it is stopped).
  const rt::OperatorParams& params() const noexcept { return op_.params(); }
  const rt::OperatorInput& input() const noexcept { return in_; }
  /// The link emulation's avatar -> operator direction of this side (inactive without `emulation`).
  const LinkEmulator<shm::AvatarFeedback>& feedback_link() const noexcept { return fb_link_; }

  // ArmRole.
  void configure_hands(const rt::HandMapConfig& c) override;
  void configure_tracker_hand(const rt::HandMapConfig&, const std::vector<double>&,
                              const std::vector<double>&) override {}
  void set_params(const ArmParams& p) noexcept TELEMAND_NONBLOCKING override;
  const rt::TorqueLimits& limits() const noexcept TELEMAND_NONBLOCKING override { return op_.params().limits; }
  const rt::FtCalibration& ft_calibration() const noexcept TELEMAND_NONBLOCKING override { return op_.params().ft; }
  void reset(const rt::JointVec& q) noexcept TELEMAND_NONBLOCKING override;
  void request_hold() noexcept TELEMAND_NONBLOCKING override;
  void acknowledge() noexcept TELEMAND_NONBLOCKING override {}
  void read(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING override;
  const rt::JointVec& q() const noexcept TELEMAND_NONBLOCKING override { return in_.q_rad; }
  const rt::JointVec& dq() const noexcept TELEMAND_NONBLOCKING override { return in_.dq_rad_s; }
  const rt::Vector6& F_sensor_raw() const noexcept TELEMAND_NONBLOCKING override { return in_.F_sensor_raw; }
  void control(bool calibrating) noexcept TELEMAND_NONBLOCKING override;
  void write(std::uint64_t now_ns, bool drop, bool calibrating) noexcept TELEMAND_NONBLOCKING override;
  void write_fault_devices(const rt::JointVec& tau_safe) noexcept TELEMAND_NONBLOCKING override;
  void write_fault_record(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING override;
  void resume() noexcept TELEMAND_NONBLOCKING override;

 private:
  const SlotDevice& glove() const noexcept { return arm_.device(TM_SLOT_GLOVE); }
  /// Operator arms of a split deployment: the link's force-feedback factor from the "link" ring,
  /// slewed between records.
  void update_link_gain() noexcept TELEMAND_NONBLOCKING;
  /// The avatar's newest feedback record (checked, delayed by the link emulation) into the input.
  void read_feedback(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING;
  /// Tracker mode: the hold blend, the avatar hand pose and the clutch.
  void control_tracker() noexcept TELEMAND_NONBLOCKING;
  /// The glove brakes from the avatar hand's currents.
  void write_glove() noexcept TELEMAND_NONBLOCKING;
  void send_command(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING;

  ArmContext& arm_;
  rt::OperatorController op_;
  rt::OperatorInput in_;
  rt::PassivityLayer passivity_;  // the operator port's observer and controller (docs/control.md "Passivity")
  std::atomic<std::uint32_t> mode_request_{0};          // rt::ControlMode
  rt::ControlMode mode_now_ = rt::ControlMode::kExoFf;  // taken at this cycle's read()
  rt::FeedbackGate feedback_gate_;

  // The avatar's feedback.
  shm::RingWriter<shm::TeleopCommand> cmd_w_;
  shm::RingReader<shm::AvatarFeedback> fb_r_;
  shm::TeleopCommand cmd_{};
  shm::AvatarFeedback rx_fb_{};  // the ring's newest record
  shm::AvatarFeedback fb_{};     // the newest delivered one (through the link emulation when it is on)
  LinkEmulator<shm::AvatarFeedback> fb_link_;
  std::uint64_t last_rx_seq_ = 0, tx_seq_ = 0;
  bool feedback_fresh_ = false;   // a valid feedback record was taken this cycle
  bool partner_faulted_ = false;  // the avatar's last record said fault

  // The link's force-feedback factor (segment with a "link" ring; docs/link.md).
  bool has_link_ring_ = false;
  shm::RingReader<LinkQuality> link_r_;
  LinkQuality link_q_{};
  std::uint64_t link_stamp_ns_ = 0;                                         // stamp of the newest record taken
  double link_gain_ = 1.0, link_gain_target_ = 1.0, link_gain_step_ = 0.0;  // step: per cycle

  // Glove and brakes (docs/hands.md).
  bool has_glove_ = false;
  bool hands_on_ = false;  // configure_hands() found the glove of this arm
  bool glove_ok_ = true;   // this cycle's glove reading passed its check
  int hand_channels_ = 0;
  std::uint32_t fb_stale_cycles_ = 0;
  tm_glove_state glove_{};
  tm_glove_command glove_cmd_{};
  rt::BrakeSwitch brakes_;

  // Tracker mode (docs/modes.md): the tracker device, the clutch, the hold.
  bool has_tracker_ = false;
  tm_tracker_state tracker_{};
  DeviceChecker::Repeats glove_stamp_, tracker_stamp_;  // stamp_ns repeats (stale rule)
  rt::TrackerClutch clutch_;
  rt::TrackerHold hold_;
  Eigen::Isometry3d T_avatar_hand_ = Eigen::Isometry3d::Identity();  // FK of the received avatar joints
  bool avatar_hand_known_ = false;
  bool clutch_armed_ = false;  // the clutch was reset to the avatar hand since entering tracker mode
};

}  // namespace telemand::daemon
