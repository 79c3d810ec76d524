#include "telemand/daemon/operator_arm.hpp"
#include "telemand/shm/clock.hpp"
#include "telemand/shm/ring_names.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <span>
#include <string>

#include "pose_record.hpp"

namespace telemand::daemon {

OperatorArm::OperatorArm(ArmContext& arm, const shm::Segment& segment) : arm_(arm) {
  const ArmSetup& setup = arm.setup();
  const std::uint32_t side = shm::side_of(setup.id);
  cmd_w_ = shm::RingWriter<shm::TeleopCommand>(
      segment.ring(shm::command_ring_name(side), shm::record_fingerprint<shm::TeleopCommand>()));
  fb_r_ = shm::RingReader<shm::AvatarFeedback>(
      segment.ring(shm::feedback_ring_name(side), shm::record_fingerprint<shm::AvatarFeedback>()));
  has_glove_ = setup.device(TM_SLOT_GLOVE).present();
  has_tracker_ = setup.device(TM_SLOT_TRACKER).present();
  for (const auto& e : segment.directory()) {
    if (std::string(e.name) == kLinkRing) has_link_ring_ = true;
  }
  if (has_link_ring_) {
    link_r_ = shm::RingReader<LinkQuality>(segment.ring(kLinkRing, shm::record_fingerprint<LinkQuality>()));
    link_gain_ = link_gain_target_ = 0.0;  // no link figures yet: no feedback to display either
  }
  const int n = setup.model->n_joints();
  in_.q_rad.setZero(n);
  in_.dq_rad_s.setZero(n);
  in_.q_avatar_rad.setZero(setup.avatar_model != nullptr ? setup.avatar_model->n_joints() : 0);
  fb_link_.configure(setup.feedback_link, rt::flow_seed(setup.link_seed, 2 * std::uint64_t{side} + 1),
                     static_cast<std::uint64_t>(setup.dt_s * 1e9));
}

void OperatorArm::configure(const rt::OperatorParams& p) {
  op_.configure(arm_.model(), arm_.setup().avatar_model, p, arm_.dt_s());
  passivity_.configure(p.passivity, arm_.dt_s());
  feedback_gate_.configure(rt::kModeFadeS, arm_.dt_s(), mode());
  // A daemon started in tracker mode holds the operator arms from the first cycle.
  hold_.configure(arm_.model(), rt::kModeFadeS, arm_.dt_s(), mode() == rt::ControlMode::kTracker);
}

void OperatorArm::configure_hands(const rt::HandMapConfig& c) {
  hands_on_ = false;
  if (!arm_.device(TM_SLOT_GLOVE).present()) return;
  check_hand_channel_count(arm_.id(), c.n_channels);
  brakes_.configure(c);
  brakes_.reset();
  hand_channels_ = c.n_channels;
  fb_stale_cycles_ = 0;
  hands_on_ = true;
}

void OperatorArm::set_params(const ArmParams& p) noexcept TELEMAND_NONBLOCKING {
  op_.set_params(p.op, p.ramp_s);
}
void OperatorArm::reset(const rt::JointVec& q) noexcept TELEMAND_NONBLOCKING {
  op_.reset(q);
}
void OperatorArm::request_hold() noexcept TELEMAND_NONBLOCKING {
  op_.request_hold();
}

void OperatorArm::read(std::uint64_t now) noexcept TELEMAND_NONBLOCKING {
  in_.now_ns = now;
  arm_.read_measurement(in_.q_rad, in_.dq_rad_s, in_.F_sensor_raw);
  if (has_link_ring_) update_link_gain();
  // Control mode: exo-noff and tracker display no avatar force (feedback term and tau_diff both
  // scale with link_gain), ramped over kModeFadeS: a switch never steps the torque.
  mode_now_ = mode();
  feedback_gate_.set_mode(mode_now_);
  in_.link_gain = link_gain_ * feedback_gate_.update();
  read_feedback(now);
}

void OperatorArm::control(bool calibrating) noexcept TELEMAND_NONBLOCKING {
  rt::ControllerOutput& out = arm_.out();
  passivity_.set_params(op_.params().passivity);  // ramped by a reload with the controller's set
  in_.F_passivity_hand = passivity_.operator_damping();
  if (!calibrating) op_.update(in_, out);
  control_tracker();
  // The port (docs/control.md "Passivity"): the wrench felt at the hand is half the displayed
  // feedback wrench, times beta; the PC's share of it is beta F_pc. The hand twist into the hand frame.
  const bool displayed = !calibrating && out.state == shm::ArmState::kTracking;
  const rt::Vector6 F_felt = displayed ? rt::Vector6(0.5 * out.beta * out.F_feedback_hand) : rt::Vector6::Zero();
  const double pc_share = displayed ? out.beta : 0.0;
  const Eigen::Matrix3d Rt = out.T_common_hand.linear().transpose();
  rt::Vector6 V_hand;
  V_hand << Rt * out.V_common_hand.head<3>(), Rt * out.V_common_hand.tail<3>();
  passivity_.operator_update(F_felt, F_felt - pc_share * in_.F_passivity_hand, V_hand, pc_share);
  for (int i = 0; i < 2; ++i) out.passivity[i] = passivity_.part(i);
}

void OperatorArm::write(std::uint64_t now, bool drop, bool /*calibrating*/) noexcept TELEMAND_NONBLOCKING {
  write_glove();
  // Tracker mode before the avatar hand's pose is known (no feedback yet): no goal to send.
  const bool send = mode_now_ != rt::ControlMode::kTracker || clutch_armed_;
  if (arm_.out().state == shm::ArmState::kTracking && !drop && send) send_command(now);
}

void OperatorArm::write_fault_devices(const rt::JointVec& tau_safe) noexcept TELEMAND_NONBLOCKING {
  hold_.sent(tau_safe);  // the tracker hold's rate limit starts from what was sent
  if (hands_on_) {
    for (double& b : glove_cmd_.brake) b = 0.0;  // brakes released: the operator's fingers are free
    brakes_.reset();
    glove().backend->write_glove(glove().index, glove_cmd_);
  }
}

void OperatorArm::write_fault_record(std::uint64_t now) noexcept TELEMAND_NONBLOCKING {
  shm::TeleopCommand& c = cmd_;
  c = shm::TeleopCommand{};
  c.stamp_ns = now;
  c.seq = ++tx_seq_;
  c.flags = shm::kCmdOperatorFault;
  cmd_w_.publish(c);
}

void OperatorArm::resume() noexcept TELEMAND_NONBLOCKING {
  arm_.read_measurement(in_.q_rad, in_.dq_rad_s, in_.F_sensor_raw);
}

// The link publishes its gain about 10 times a second, itself rate limited (link.ff_gain.fall_s,
// rise_s). Applied record by record that would step the displayed force every 100 ms, so each new
// value is approached over the interval between the last two records: a ramp one record late.
void OperatorArm::update_link_gain() noexcept TELEMAND_NONBLOCKING {
  const double dt_s = arm_.dt_s();
  if (link_r_.read_latest(link_q_) && link_q_.stamp_ns != link_stamp_ns_) {
    const double g = link_q_.ff_gain[arm_.left() ? 0 : 1];
    link_gain_target_ = std::isfinite(g) ? std::clamp(g, 0.0, 1.0) : 0.0;
    const double change = std::abs(link_gain_target_ - link_gain_);
    if (link_stamp_ns_ != 0 && link_q_.stamp_ns > link_stamp_ns_) {
      const double interval_s = std::clamp(static_cast<double>(link_q_.stamp_ns - link_stamp_ns_) * 1e-9, dt_s, 1.0);
      link_gain_step_ = change * dt_s / interval_s;
    } else {
      link_gain_step_ = change;  // the first record is taken as it is
    }
    link_stamp_ns_ = link_q_.stamp_ns;
  }
  link_gain_ = link_gain_target_ > link_gain_ ? std::min(link_gain_target_, link_gain_ + link_gain_step_)
                                              : std::max(link_gain_target_, link_gain_ - link_gain_step_);
}

void OperatorArm::read_feedback(std::uint64_t now) noexcept TELEMAND_NONBLOCKING {
  bool got = fb_r_.read_latest(rx_fb_) && rx_fb_.seq != last_rx_seq_;
  if (got) last_rx_seq_ = rx_fb_.seq;
  if (got && !check_feedback_record(rx_fb_, arm_.slot_verdict())) {
    arm_.report_slot(now, arm_.slot_verdict());  // dropped: as if it never came
    got = false;
  }
  // The link emulation (config `emulation`): the newest feedback the link has delivered by now.
  if (fb_link_.active()) {
    if (got) fb_link_.push(rx_fb_);
    got = fb_link_.pop(now, fb_);
  } else if (got) {
    fb_ = rx_fb_;
  }
  // The avatar arm in fault (its record says so) or stalled (the supervisor says so): its
  // feedback is not displayed (the channel fades out as stale feedback does) and the glove brakes
  // are released.
  if (got) partner_faulted_ = fb_.state == static_cast<std::uint32_t>(shm::ArmState::kFault);
  const bool partner_stalled = arm_.partner_stalled();
  arm_.report_partner(
      now, partner_faulted_ || partner_stalled,
      partner_stalled    ? "avatar arm of this side stalled: force feedback fades out, glove brakes released"
      : partner_faulted_ ? "avatar arm of this side in fault: force feedback fades out, glove brakes released"
                         : "avatar arm of this side is back from its fault or stall");
  if (partner_faulted_ || partner_stalled) got = false;
  feedback_fresh_ = got;
  if (!got) return;
  in_.feedback_valid = true;
  in_.feedback_rx_ns = now;
  for (int i = 0; i < 6; ++i) {
    in_.F_avatar_hand[i] = fb_.F_hand[i];
    in_.F_ext_avatar_hand[i] = fb_.F_ext_hand[i];
  }
  in_.avatar_state = static_cast<shm::ArmState>(fb_.state);
  passivity_.receive(fb_.energy_in_J, fb_.energy_out_J);
  const auto na = static_cast<Eigen::Index>(fb_.n_joints);
  const rt::ArmModel* avatar_model = arm_.setup().avatar_model;
  if (avatar_model != nullptr && na == avatar_model->n_joints()) {
    in_.q_avatar_rad.resize(na);
    bool finite = true;
    for (Eigen::Index i = 0; i < na; ++i) {
      in_.q_avatar_rad[i] = fb_.q_avatar_rad[i];
      finite = finite && std::isfinite(fb_.q_avatar_rad[i]);
    }
    in_.avatar_q_valid = finite;
  }
}

// Tracker mode (docs/modes.md): the arm holds itself (rt::TrackerHold: its torque blends over
// kModeFadeS from the exoskeleton controller's to an inertia-weighted joint damping, never a step)
// and the goal is TrackerClutch's: the tracker's motion while the clutch is held, relative to the
// avatar hand's pose at the press (FK of the received avatar joints through the predictive model's
// avatar arm model). On entering the mode the clutch starts released with its goal at the avatar
// hand.
void OperatorArm::control_tracker() noexcept TELEMAND_NONBLOCKING {
  rt::ControllerOutput& out = arm_.out();
  const bool tracker = mode_now_ == rt::ControlMode::kTracker && tracker_available();
  const rt::TorqueLimits& lim = op_.params().limits;
  hold_.update(tracker, out.state == shm::ArmState::kTracking, in_.q_rad, in_.dq_rad_s, lim.tau_max_Nm,
               lim.dtau_max_Nm_s, out.tau_Nm);
  if (!tracker) {
    clutch_armed_ = false;
    return;
  }
  if (in_.avatar_q_valid) {
    arm_.setup().avatar_model->fk(in_.q_avatar_rad, T_avatar_hand_);
    avatar_hand_known_ = T_avatar_hand_.matrix().allFinite();
  }
  if (!clutch_armed_ && avatar_hand_known_) {
    clutch_.reset(T_avatar_hand_);
    clutch_armed_ = true;
  }
  if (!clutch_armed_) return;
  bool clutch = false, button = false;
  Eigen::Isometry3d T_tracker = clutch_.goal();
  const std::uint64_t t0 = shm::monotonic_ns();
  const tm_status tracker_status =
      arm_.device(TM_SLOT_TRACKER).backend->read_tracker(arm_.device(TM_SLOT_TRACKER).index, tracker_);
  const bool tracker_ok =
      DeviceChecker::check_tracker(tracker_status, tracker_, arm_.slot_verdict()) &&
      DeviceChecker::check_fresh(DeviceSlot::kTracker, tracker_.stamp_ns, tracker_stamp_, arm_.stale_readings(),
                                 arm_.stale_timeout_s(), arm_.slot_verdict()) &&
      arm_.within_budget(DeviceSlot::kTracker, "read_tracker", t0, arm_.slot_verdict());
  if (!tracker_ok) arm_.report_slot(in_.now_ns, arm_.slot_verdict());  // tracking lost
  if (tracker_ok && tracker_.valid != 0) {
    T_tracker = load_pose(tracker_.p_common_hand, tracker_.quat_common_hand);
    clutch = tracker_.clutch != 0;
    button = tracker_.button != 0;
  }
  clutch_.update(T_tracker, clutch, button, T_avatar_hand_);
}

// The avatar hand's currents -> per-finger thresholds with hysteresis -> glove brakes ("The
// SenseGlove brake system is switched on or off depending on a pre-defined current threshold").
// Brakes are released while the arm is not tracking and when the feedback has been missing for
// 100 ms (the avatar's state is unknown then: a blocked finger must not stay blocked).
void OperatorArm::write_glove() noexcept TELEMAND_NONBLOCKING {
  if (!hands_on_) return;
  std::span<double, rt::kFingerCount> brake(glove_cmd_.brake, rt::kFingerCount);
  if (feedback_fresh_) {
    fb_stale_cycles_ = 0;
    if (fb_.n_hand_channels == static_cast<std::uint32_t>(hand_channels_)) {
      brakes_.update(std::span<const double>(fb_.finger_current_mA, static_cast<std::size_t>(hand_channels_)), brake);
    } else {
      brakes_.reset();
    }
  } else if (fb_stale_cycles_ < 1000) {
    ++fb_stale_cycles_;
  }
  if (fb_stale_cycles_ > 100 || arm_.out().state != shm::ArmState::kTracking || !feedback_gate_.brakes_allowed() ||
      !glove_ok_ || partner_faulted_ || arm_.partner_stalled()) {
    brakes_.reset();
  }
  if (brakes_.mask() == 0) {
    for (double& b : brake) b = 0.0;
  }
  glove().backend->write_glove(glove().index, glove_cmd_);
}

void OperatorArm::send_command(std::uint64_t now) noexcept TELEMAND_NONBLOCKING {
  const rt::ControllerOutput& out = arm_.out();
  shm::TeleopCommand& c = cmd_;
  c.stamp_ns = now;
  c.seq = ++tx_seq_;
  c.flags = shm::kCmdPoseValid;
  for (int i = 0; i < 2; ++i) {
    c.energy_in_J[i] = passivity_.part(i).in_J;
    c.energy_out_J[i] = passivity_.part(i).out_J;
  }
  if (mode_now_ == rt::ControlMode::kTracker) {
    // The clutch's goal; the hand's open/closed pose is the avatar's (configured there).
    store_pose(clutch_.goal(), c.p_common_hand, c.quat_common_hand);
    for (double& v : c.V_common_hand) v = 0.0;
    c.flags |= shm::kCmdGoalFromTracker | shm::kCmdHandPose | (clutch_.hand_closed() ? shm::kCmdHandClosed : 0u);
    cmd_w_.publish(c);
    return;
  }
  store_pose(out.T_common_hand, c.p_common_hand, c.quat_common_hand);
  for (int i = 0; i < 6; ++i) c.V_common_hand[i] = out.V_common_hand[i];
  if (has_glove_) {
    const std::uint64_t t0 = shm::monotonic_ns();
    glove_ok_ =
        DeviceChecker::check_glove(glove().backend->read_glove(glove().index, glove_), glove_, arm_.slot_verdict()) &&
        DeviceChecker::check_fresh(DeviceSlot::kGlove, glove_.stamp_ns, glove_stamp_, arm_.stale_readings(),
                                   arm_.stale_timeout_s(), arm_.slot_verdict()) &&
        arm_.within_budget(DeviceSlot::kGlove, "read_glove", t0, arm_.slot_verdict());
    if (glove_ok_) {
      std::memcpy(c.glove_q_rad, glove_.q_rad, sizeof(c.glove_q_rad));
      c.flags |= shm::kCmdGloveValid;
    } else {
      arm_.report_slot(now, arm_.slot_verdict());  // no hand command this cycle; the brakes release
    }
  }
  cmd_w_.publish(c);
}

}  // namespace telemand::daemon
