#include "telemand/daemon/avatar_arm.hpp"
#include "telemand/shm/clock.hpp"
#include "telemand/shm/ring_names.hpp"

#include <algorithm>
#include <cmath>
#include <span>
#include <stdexcept>
#include <string>

#include "pose_record.hpp"

namespace telemand::daemon {

AvatarArm::AvatarArm(ArmContext& arm, const shm::Segment& segment) : arm_(arm), tracking_error_(arm.setup().dt_s) {
  const ArmSetup& setup = arm.setup();
  const std::uint32_t side = shm::side_of(setup.id);
  fb_w_ = shm::RingWriter<shm::AvatarFeedback>(
      segment.ring(shm::feedback_ring_name(side), shm::record_fingerprint<shm::AvatarFeedback>()));
  cmd_r_ = shm::RingReader<shm::TeleopCommand>(
      segment.ring(shm::command_ring_name(side), shm::record_fingerprint<shm::TeleopCommand>()));
  const int n = setup.model->n_joints();
  for (auto* v : {&in_.q_rad, &in_.dq_rad_s, &in_.tau_ext_Nm}) v->setZero(n);
  cmd_link_.configure(setup.command_link, rt::flow_seed(setup.link_seed, 2 * std::uint64_t{side}),
                      static_cast<std::uint64_t>(setup.dt_s * 1e9));
}

void AvatarArm::configure(const rt::AvatarParams& p) {
  av_.configure(arm_.model(), p, arm_.dt_s());
  passivity_.configure(p.passivity, arm_.dt_s());
}

void AvatarArm::configure_hands(const rt::HandMapConfig& c) {
  const SlotDevice& hand = arm_.device(TM_SLOT_HAND);
  hands_on_ = false;
  if (!hand.present()) return;
  check_hand_channel_count(arm_.id(), c.n_channels);
  hand_map_.configure(c, arm_.dt_s());
  tm_hand_state h{};
  if (hand.backend->read_hand(hand.index, h) == TM_FAULT || h.n_channels != static_cast<std::uint32_t>(c.n_channels)) {
    throw std::invalid_argument(std::string("hands.") + shm::arm_name(arm_.id()) + ": the map has " +
                                std::to_string(c.n_channels) + " channels, the backend's hand " +
                                std::to_string(h.n_channels) + " (hands.types / the hand map)");
  }
  hand_channels_ = c.n_channels;
  hand_primed_ = false;
  hands_on_ = true;
}

void AvatarArm::configure_tracker_hand(const rt::HandMapConfig& c, const std::vector<double>& open_rad,
                                       const std::vector<double>& closed_rad) {
  tracker_poses_ = false;
  if (!hands_on_) return;
  const auto n = static_cast<std::size_t>(c.n_channels);
  if (open_rad.size() != n || closed_rad.size() != n) {
    throw std::invalid_argument(std::string("tracker.") + shm::arm_name(arm_.id()) + ": open_rad/closed_rad have " +
                                std::to_string(open_rad.size()) + "/" + std::to_string(closed_rad.size()) +
                                " values, the hand " + std::to_string(n) + " channels");
  }
  hand_pose_.configure(c, open_rad, closed_rad, arm_.dt_s());
  tracker_poses_ = true;
}

void AvatarArm::set_params(const ArmParams& p) noexcept TELEMAND_NONBLOCKING {
  av_.set_params(p.av, p.ramp_s);
}
void AvatarArm::reset(const rt::JointVec& q) noexcept TELEMAND_NONBLOCKING {
  av_.reset(q);
}
void AvatarArm::request_hold() noexcept TELEMAND_NONBLOCKING {
  av_.request_hold();
}
void AvatarArm::acknowledge() noexcept TELEMAND_NONBLOCKING {
  av_.acknowledge();
}

void AvatarArm::read(std::uint64_t now) noexcept TELEMAND_NONBLOCKING {
  const auto n = static_cast<Eigen::Index>(arm_.model().n_joints());
  in_.now_ns = now;
  arm_.read_measurement(in_.q_rad, in_.dq_rad_s, in_.F_sensor_raw);
  for (int i = 0; i < 6; ++i) in_.F_ext_root[i] = arm_.arm_state().F_ext_root[i];
  for (Eigen::Index i = 0; i < n; ++i) in_.tau_ext_Nm[i] = arm_.arm_state().tau_ext_Nm[i];
  read_command(now);
}

void AvatarArm::control(bool calibrating) noexcept TELEMAND_NONBLOCKING {
  rt::ControllerOutput& out = arm_.out();
  passivity_.set_params(av_.params().passivity);  // ramped by a reload with the controller's set
  // The port (docs/control.md "Passivity") flows while the arm tracks the operator's commands:
  // the PC's goal twist and the offset goal; otherwise the goal is the command's (the
  // controller's own fade or hold takes it) and the offset is cleared.
  const bool port = !calibrating && av_.state() == shm::ArmState::kTracking && in_.command_valid;
  if (port) {
    in_.V_common_goal = passivity_.avatar_goal_twist(V_cmd_goal_);
    in_.T_common_goal = passivity_.offset_goal(T_cmd_goal_);
  } else {
    passivity_.avatar_idle();
    in_.V_common_goal = V_cmd_goal_;
    in_.T_common_goal = T_cmd_goal_;
  }
  if (!calibrating) av_.update(in_, out);
  if (port && out.state == shm::ArmState::kTracking) {
    // The measured wrist wrench into the common frame (torque about the palm either way).
    const Eigen::Matrix3d R = out.T_common_hand.linear();
    rt::Vector6 F;
    F << R * out.F_hand.head<3>(), R * out.F_hand.tail<3>();
    passivity_.avatar_update(F, V_cmd_goal_);
  }
  for (int i = 0; i < 2; ++i) {
    out.passivity[i] = passivity_.part(i);
    out.drift[i] = passivity_.drift(i).norm();
  }
}

void AvatarArm::write(std::uint64_t now, bool drop, bool calibrating) noexcept TELEMAND_NONBLOCKING {
  const rt::ControllerOutput& out = arm_.out();
  const bool hand_allowed = !calibrating && out.state != shm::ArmState::kStopped && out.state != shm::ArmState::kFault;
  if (hand_pose_mode_ && tracker_poses_) {
    write_hand_pose(hand_allowed);
  } else {
    write_hand_map(command_fresh_ && (cmd_.flags & shm::kCmdGloveValid) != 0, hand_allowed);
  }
  if (!drop) send_feedback(now, calibrating);
  // Tracking error between the operator's command and the avatar hand (report, paper's 6.6 mm; the
  // command's goal, before the passivity layer's offset),
  // split by the corrected wrist force into free motion and contact (docs/report.md).
  const bool tracking = out.state == shm::ArmState::kTracking;
  double e_mm = 0.0, e_deg = 0.0;
  if (tracking) {
    e_mm = (out.T_common_hand.translation() - T_cmd_goal_.translation()).norm() * 1e3;
    const Eigen::Quaterniond q_rel(T_cmd_goal_.linear().transpose() * out.T_common_hand.linear());
    e_deg = 2.0 * std::atan2(q_rel.vec().norm(), std::abs(q_rel.w())) * 180.0 / M_PI;
  }
  tracking_error_.record(tracking, e_mm, e_deg, out.F_hand.head<3>().norm());
}

void AvatarArm::write_fault_record(std::uint64_t now) noexcept TELEMAND_NONBLOCKING {
  shm::AvatarFeedback& f = fb_;
  f = shm::AvatarFeedback{};
  f.stamp_ns = now;
  f.seq = ++tx_seq_;
  f.state = static_cast<std::uint32_t>(shm::ArmState::kFault);
  f.stop_reason = static_cast<std::uint32_t>(arm_.out().stop_reason);
  fb_w_.publish(f);
}

void AvatarArm::resume() noexcept TELEMAND_NONBLOCKING {
  arm_.read_measurement(in_.q_rad, in_.dq_rad_s, in_.F_sensor_raw);
  last_rx_seq_ = 0;
}

void AvatarArm::read_command(std::uint64_t now) noexcept TELEMAND_NONBLOCKING {
  bool got = cmd_r_.read_latest(rx_cmd_) && rx_cmd_.seq != last_rx_seq_;
  if (got) last_rx_seq_ = rx_cmd_.seq;
  if (got && !check_command_record(rx_cmd_, arm_.slot_verdict())) {
    arm_.report_slot(now, arm_.slot_verdict());  // dropped: as if it never came (the hold follows its timeout)
    got = false;
  }
  // The operator arm in fault sends commands without a pose (the avatar holds after its command
  // timeout); stalled, it sends none.
  if (got) partner_faulted_ = (rx_cmd_.flags & shm::kCmdOperatorFault) != 0;
  const bool partner_stalled = arm_.partner_stalled();
  arm_.report_partner(now, partner_faulted_ || partner_stalled,
                      partner_stalled    ? "operator arm of this side stalled: holding after command_timeout_s"
                      : partner_faulted_ ? "operator arm of this side in fault: holding after command_timeout_s"
                                         : "operator arm of this side is back from its fault or stall");
  // The link emulation (config `emulation`): the newest command the link has delivered by now.
  if (cmd_link_.active()) {
    if (got) cmd_link_.push(rx_cmd_);
    got = cmd_link_.pop(now, cmd_);
  } else if (got) {
    cmd_ = rx_cmd_;
  }
  command_fresh_ = got;
  if (!got || (cmd_.flags & shm::kCmdPoseValid) == 0) return;
  in_.command_valid = true;
  in_.command_rx_ns = now;
  T_cmd_goal_ = load_pose(cmd_.p_common_hand, cmd_.quat_common_hand);
  for (int i = 0; i < 6; ++i) V_cmd_goal_[i] = std::isfinite(cmd_.V_common_hand[i]) ? cmd_.V_common_hand[i] : 0.0;
  passivity_.receive(cmd_.energy_in_J, cmd_.energy_out_J);
  // Control mode (docs/modes.md): a new goal source (into or out of tracker mode) fades in over
  // the initialisation time instead of stepping the goal.
  const bool from_tracker = (cmd_.flags & shm::kCmdGoalFromTracker) != 0;
  if (cmd_source_known_ && from_tracker != goal_from_tracker_) av_.request_reinitialise();
  cmd_source_known_ = true;
  goal_from_tracker_ = from_tracker;
  const bool pose_mode = (cmd_.flags & shm::kCmdHandPose) != 0;
  hand_pose_closed_ = (cmd_.flags & shm::kCmdHandClosed) != 0;
  if (pose_mode != hand_pose_mode_) {
    // Back to the glove map: its rate limit starts where the pose command left the fingers.
    if (!pose_mode && hand_pose_.started()) {
      hand_map_.reset(std::span<const double>(hand_pose_.q_cmd().data(), static_cast<std::size_t>(hand_channels_)));
      hand_primed_ = true;
    }
    hand_pose_.stop();
    hand_pose_mode_ = pose_mode;
  }
}

// An invalid hand keeps its last command and reports no currents (the operator's brakes release).
bool AvatarArm::read_hand_state() noexcept TELEMAND_NONBLOCKING {
  const std::uint64_t t0 = shm::monotonic_ns();
  const tm_status st = hand().backend->read_hand(hand().index, hand_);
  hand_state_valid_ =
      DeviceChecker::check_hand(st, hand_, static_cast<std::uint32_t>(hand_channels_), arm_.slot_verdict()) &&
      arm_.within_budget(DeviceSlot::kHand, "read_hand", t0, arm_.slot_verdict());
  if (!hand_state_valid_) arm_.report_slot(in_.now_ns, arm_.slot_verdict());
  if (hand_state_valid_ && !hand_primed_) {
    // The rate limit starts where the fingers are: no jump on the first command.
    hand_map_.reset(std::span<const double>(hand_.q_rad, static_cast<std::size_t>(hand_channels_)));
    hand_primed_ = true;
  }
  return hand_state_valid_;
}

// Glove joints of the newest command -> channel targets (linear map, limits, rate limits) ->
// write_hand; the hand state is read every cycle for the feedback's currents. Without a fresh hand
// command the hand keeps its last target.
void AvatarArm::write_hand_map(bool command_fresh, bool allow_motion) noexcept TELEMAND_NONBLOCKING {
  if (!hands_on_ || !read_hand_state()) return;
  if (!command_fresh || !allow_motion) return;
  const auto n = static_cast<std::size_t>(hand_channels_);
  if (hand_map_.update(std::span<const double, rt::kGloveJointCount>(cmd_.glove_q_rad, rt::kGloveJointCount),
                       std::span<double>(hand_cmd_.q_rad, n))) {
    hand_cmd_.n_channels = static_cast<std::uint32_t>(n);
    hand().backend->write_hand(hand().index, hand_cmd_);
  }
}

// Tracker mode: the hand moves to the configured open or closed pose (the operator's button toggles
// it), each channel at its rate limit, starting from the last command (no jump). The hand state is
// read every cycle for the feedback's currents.
void AvatarArm::write_hand_pose(bool allow_motion) noexcept TELEMAND_NONBLOCKING {
  if (!hands_on_ || !read_hand_state()) return;
  if (!hand_pose_.started()) hand_pose_.start(hand_map_.q_cmd());
  if (!allow_motion) return;
  const auto n = static_cast<std::size_t>(hand_channels_);
  hand_pose_.update(hand_pose_closed_, std::span<double>(hand_cmd_.q_rad, n));
  hand_cmd_.n_channels = static_cast<std::uint32_t>(n);
  hand().backend->write_hand(hand().index, hand_cmd_);
}

void AvatarArm::send_feedback(std::uint64_t now, bool calibrating) noexcept TELEMAND_NONBLOCKING {
  const rt::ControllerOutput& out = arm_.out();
  const auto n = static_cast<Eigen::Index>(arm_.model().n_joints());
  shm::AvatarFeedback& f = fb_;
  f = shm::AvatarFeedback{};
  f.stamp_ns = now;
  f.seq = ++tx_seq_;
  f.state = static_cast<std::uint32_t>(out.state);
  f.stop_reason = static_cast<std::uint32_t>(out.stop_reason);
  f.n_joints = static_cast<std::uint32_t>(n);
  // The F/T hold (docs/safety.md "Safe state per slot"): the force share fades out over kFtFadeS
  // (and back in after it), never a step at the operator's hand.
  const double fade_step = arm_.dt_s() / kFtFadeS;
  fb_fade_ = arm_.ft_hold() ? std::max(0.0, fb_fade_ - fade_step) : std::min(1.0, fb_fade_ + fade_step);
  // A calibrating arm moves on its own: no force feedback from it.
  for (int i = 0; i < 6 && !calibrating; ++i) {
    f.F_hand[i] = fb_fade_ * out.F_hand[i];
    f.F_ext_hand[i] = fb_fade_ * out.F_feedback_hand[i];
  }
  for (Eigen::Index i = 0; i < n; ++i) f.q_avatar_rad[i] = in_.q_rad[i];
  for (int i = 0; i < 2; ++i) {
    f.energy_in_J[i] = passivity_.part(i).in_J;
    f.energy_out_J[i] = passivity_.part(i).out_J;
  }
  if (hands_on_ && hand_state_valid_) {
    f.n_hand_channels = static_cast<std::uint32_t>(hand_channels_);
    for (int i = 0; i < hand_channels_; ++i) f.finger_current_mA[i] = hand_.current_mA[i];
  }
  fb_w_.publish(f);
}

}  // namespace telemand::daemon
