#include "arm_task.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>

#include <kdl/tree.hpp>
#include <span>

#include "telemand/daemon/config.hpp"
#include "telemand/shm/events.hpp"

namespace telemand::daemon {

using namespace shm::events;  // the kEvent* codes (shm/events.hpp)

namespace {

bool is_left(shm::ArmId id) { return id == shm::ArmId::kOperatorLeft || id == shm::ArmId::kAvatarLeft; }

void copy_text(char* dst, std::size_t cap, const char* src) noexcept {
  std::size_t i = 0;
  for (; src[i] != '\0' && i + 1 < cap; ++i) dst[i] = src[i];
  dst[i] = '\0';
}

void store_pose(const Eigen::Isometry3d& T, double* p, double* quat) noexcept {
  const Eigen::Quaterniond q(T.linear());
  for (int i = 0; i < 3; ++i) p[i] = T.translation()[i];
  quat[0] = q.w();
  quat[1] = q.x();
  quat[2] = q.y();
  quat[3] = q.z();
}

Eigen::Isometry3d load_pose(const double* p, const double* quat) noexcept {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  Eigen::Quaterniond q(quat[0], quat[1], quat[2], quat[3]);
  const double norm = q.norm();
  if (std::isfinite(norm) && norm > 1e-9) {
    q.coeffs() /= norm;
  } else {
    q = Eigen::Quaterniond::Identity();
  }
  T.linear() = q.toRotationMatrix();
  T.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  return T;
}

// Why an arm changed state, in words for the event ring (when the controller gave no reason).
const char* transition_reason(shm::ArmState from, shm::ArmState to, bool hold_requested) noexcept {
  using S = shm::ArmState;
  if (hold_requested && to == S::kHolding) return "shutdown: safe hold requested";
  if (to == S::kInitialising) return from == S::kIdle ? "first command: 3 s initialisation fade" : "command again: 3 s initialisation fade";
  if (to == S::kTracking) return from == S::kInitialising ? "initialisation complete" : "tracking";
  if (to == S::kHolding) return "no command for 100 ms: holding the current pose";
  if (to == S::kFault) return "backend fault: arm to safe state";
  return "state change";
}

}  // namespace

void LinkFaults::active(std::uint64_t now_ns, std::uint32_t side_bit, bool& drop_cmd, bool& drop_fb) const noexcept {
  drop_cmd = drop_fb = false;
  if (count == 0 || now_ns < start_ns) return;
  std::uint64_t t = now_ns - start_ns;
  if (period_ns > 0) t %= period_ns;
  for (int i = 0; i < count; ++i) {
    const Window& w = windows[static_cast<std::size_t>(i)];
    if ((w.side_mask & side_bit) == 0 || t < w.start_ns || t >= w.end_ns) continue;
    drop_cmd = drop_cmd || w.drop_commands;
    drop_fb = drop_fb || w.drop_feedback;
  }
}

void ErrorStats::record(double mm) noexcept {
  if (!std::isfinite(mm)) return;
  const auto b = static_cast<std::size_t>(std::min(mm / kBucketMm, static_cast<double>(kBuckets)));
  ++counts[b];
  ++n;
  sum_mm += mm;
  max_mm = std::max(max_mm, mm);
}

double ErrorStats::quantile_mm(double q) const noexcept {
  if (n == 0) return 0.0;
  const auto target = static_cast<std::uint64_t>(std::ceil(std::clamp(q, 0.0, 1.0) * static_cast<double>(n)));
  std::uint64_t acc = 0;
  for (std::size_t b = 0; b < counts.size(); ++b) {
    acc += counts[b];
    if (acc >= std::max<std::uint64_t>(target, 1)) return std::min((static_cast<double>(b) + 1.0) * kBucketMm, max_mm);
  }
  return max_mm;
}

ArmTask::ArmTask(const Setup& setup, const shm::Segment& segment)
    : setup_(setup),
      is_operator_(setup.id == shm::ArmId::kOperatorLeft || setup.id == shm::ArmId::kOperatorRight),
      side_bit_(is_left(setup.id) ? 1u : 2u) {
  const std::string name = shm::arm_name(setup.id);
  const std::string side = is_left(setup.id) ? "left" : "right";
  sample_w_ = shm::RingWriter<shm::ArmSample>(segment.ring("sample." + name, shm::record_fingerprint<shm::ArmSample>()));
  event_w_ = shm::RingWriter<shm::Event>(segment.ring("events", shm::record_fingerprint<shm::Event>()));
  for (const auto& e : segment.directory()) {
    if (std::string(e.name) == "sim." + name) has_probe_ring_ = setup.backend->has_probe();
  }
  if (has_probe_ring_) {
    probe_w_ = shm::RingWriter<shm::SimProbe>(segment.ring("sim." + name, shm::record_fingerprint<shm::SimProbe>()));
  }
  if (is_operator_) {
    cmd_w_ = shm::RingWriter<shm::TeleopCommand>(segment.ring("cmd." + side, shm::record_fingerprint<shm::TeleopCommand>()));
    fb_r_ = shm::RingReader<shm::AvatarFeedback>(segment.ring("fb." + side, shm::record_fingerprint<shm::AvatarFeedback>()));
    has_glove_ = setup.backend->has_device(setup.backend_index, TM_SLOT_GLOVE);
    has_tracker_ = setup.backend->has_device(setup.backend_index, TM_SLOT_TRACKER);
    for (const auto& e : segment.directory()) {
      if (std::string(e.name) == kLinkRing) has_link_ring_ = true;
    }
    if (has_link_ring_) {
      link_r_ = shm::RingReader<LinkQuality>(segment.ring(kLinkRing, shm::record_fingerprint<LinkQuality>()));
      link_gain_ = link_gain_target_ = 0.0;  // no link figures yet: no feedback to display either
    }
  } else {
    fb_w_ = shm::RingWriter<shm::AvatarFeedback>(segment.ring("fb." + side, shm::record_fingerprint<shm::AvatarFeedback>()));
    cmd_r_ = shm::RingReader<shm::TeleopCommand>(segment.ring("cmd." + side, shm::record_fingerprint<shm::TeleopCommand>()));
  }
  const int n = setup.model->n_joints();
  for (auto* in : {&op_in_.q_rad, &op_in_.dq_rad_s, &av_in_.q_rad, &av_in_.dq_rad_s, &av_in_.tau_ext_Nm}) in->setZero(n);
  op_in_.q_avatar_rad.setZero(setup.avatar_model != nullptr ? setup.avatar_model->n_joints() : 0);
  const auto period_ns = static_cast<std::uint64_t>(setup.dt_s * 1e9);
  if (setup.command_delay_ns > kMaxDelayNs || setup.feedback_delay_ns > kMaxDelayNs) {
    throw std::invalid_argument("link emulation delay over 1 s");
  }
  cmd_delay_.reserve(setup.command_delay_ns, period_ns);
  fb_delay_.reserve(setup.feedback_delay_ns, period_ns);
  out_.tau_Nm.setZero(n);
  tau_sent_.setZero(n);
  tau_safe_.setZero(n);
  has_ft_ = setup.backend->has_device(setup.backend_index, TM_SLOT_FT_SENSOR);
  checks_.configure(*setup.model, DeviceLimits{}, setup.dt_s);
  tau_sent_prev_.setZero(n);
  tau_hold_.setZero(n);
  M_hold_.setZero(n, n);
  for (auto& t : out_.terms) t.setZero(n);
  out_.alpha.setOnes(n);
}

void ArmTask::configure_operator(const rt::OperatorParams& p) {
  op_.configure(*setup_.model, setup_.avatar_model, p, setup_.dt_s);
  feedback_gate_.configure(kModeFadeS, setup_.dt_s, mode());
  // A daemon started in tracker mode holds the operator arms from the first cycle.
  hold_blend_ = mode() == rt::ControlMode::kTracker ? 1.0 : 0.0;
}

template <class Record>
void ArmTask::DelayLine<Record>::reserve(std::uint64_t delay_ns, std::uint64_t period_ns) {
  // One record per cycle arrives; twice the delay in cycles plus slack covers late cycles.
  slots.assign(delay_ns > 0 ? static_cast<std::size_t>(2 * delay_ns / std::max<std::uint64_t>(period_ns, 1) + 16) : 0,
               Record{});
  head = size = 0;
}

template <class Record>
void ArmTask::DelayLine<Record>::push(const Record& r) noexcept {
  if (slots.empty()) return;
  if (size == slots.size()) {
    head = (head + 1) % slots.size();
    --size;
  }
  slots[(head + size) % slots.size()] = r;
  ++size;
}

template <class Record>
bool ArmTask::DelayLine<Record>::pop_due(std::uint64_t now_ns, std::uint64_t delay_ns, Record& out) noexcept {
  bool found = false;
  while (size > 0 && slots[head].stamp_ns + delay_ns <= now_ns) {
    out = slots[head];
    found = true;
    head = (head + 1) % slots.size();
    --size;
  }
  return found;
}
void ArmTask::configure_avatar(const rt::AvatarParams& p) { av_.configure(*setup_.model, p, setup_.dt_s); }

void ArmTask::reset(const rt::JointVec& q_initial) {
  if (is_operator_) {
    op_.reset(q_initial);
  } else {
    av_.reset(q_initial);
  }
}

void ArmTask::publish_event(std::uint64_t now_ns, shm::EventSeverity sev, std::uint32_t code, shm::ArmState from,
                            shm::ArmState to, const char* text) noexcept {
  shm::Event e{};
  e.stamp_ns = now_ns;
  e.arm = static_cast<std::uint32_t>(setup_.id);
  e.severity = static_cast<std::uint32_t>(sev);
  e.code = code;
  e.from_state = static_cast<std::uint32_t>(from);
  e.to_state = static_cast<std::uint32_t>(to);
  copy_text(e.text, sizeof(e.text), text);
  event_w_.publish(e);
}

void ArmTask::cycle(const rt::CycleInfo& info) noexcept {
  const std::uint64_t t_start = rt::monotonic_ns();
  const std::uint64_t now = info.now_ns;
  plugins::Backend& be = *setup_.backend;
  const auto n = static_cast<Eigen::Index>(setup_.model->n_joints());

  // Hot reload: a whole new parameter set at the cycle boundary (docs/config.md "Hot reload").
  if (const ArmParams* p = params_box_.take()) {
    if (arm_params_checksum(*p) != p->checksum) {
      params_refused_.fetch_add(1, std::memory_order_relaxed);
    } else {
      if (is_operator_) {
        op_.set_params(p->op, p->ramp_s);
      } else {
        av_.set_params(p->av, p->ramp_s);
      }
      params_generation_.store(p->generation, std::memory_order_relaxed);
      params_taken_.fetch_add(1, std::memory_order_relaxed);
    }
  }
  const bool ack = ack_requested_.exchange(false, std::memory_order_relaxed);
  if (ack && !fault_latched_ && !is_operator_) av_.acknowledge();
  if (hold_requested_.load(std::memory_order_relaxed) && !hold_applied_) {
    if (is_operator_) {
      op_.request_hold();
    } else {
      av_.request_hold();
    }
    hold_applied_ = true;
    calib_.abort();  // a running F/T calibration ends here: the controller holds where the arm is
  }

  const tm_status arm_status = be.read_arm(setup_.backend_index, arm_state_);
  const tm_status ft_status = has_ft_ ? be.read_ft(setup_.backend_index, ft_) : TM_OK;
  const shm::ArmState prev_state = state_.load(std::memory_order_relaxed);

  // The boundary (docs/safety.md): no device value reaches a controller unchecked. A bad one
  // latches the arm's fault: its torque ramps to zero, then it reports.
  verdict_ = DeviceVerdict{};
  const bool healthy = checks_.check_arm(arm_status, arm_state_, verdict_) &&
                       (!has_ft_ || checks_.check_ft(ft_status, ft_, verdict_));
  report_degraded(now, arm_status, ft_status);
  if (!healthy) {
    enter_fault(arm_status == TM_FAULT || (has_ft_ && ft_status == TM_FAULT) ? kEventBackendFault : kEventDeviceInvalid,
                verdict_.text);
  } else if (prev_cycle_ns_ != 0 && now > prev_cycle_ns_ && now - prev_cycle_ns_ > stall_timeout_ns_) {
    // The thread came back from a stall (a device call that blocked): what it computed before is
    // stale, and the partner was told it stalled.
    DeviceVerdict v;
    v.fail(DeviceSlot::kArm, "cycle stalled %.1f ms (expected at most %.1f ms)",
           static_cast<double>(now - prev_cycle_ns_) * 1e-6, static_cast<double>(stall_timeout_ns_) * 1e-6);
    enter_fault(kEventArmStalled, v.text);
  }
  prev_cycle_ns_ = now;
  if (fault_latched_) {
    cycle_fault(now, prev_state, healthy, ack, info, t_start);
    ++cycle_count_;
    return;
  }

  bool drop_cmd = false, drop_fb = false;
  if (setup_.faults != nullptr) setup_.faults->active(now, side_bit_, drop_cmd, drop_fb);

  if (is_operator_) {
    cycle_operator(now, drop_cmd);
  } else {
    cycle_avatar(now, drop_fb);
  }

  tm_arm_command cmd{};
  cmd.stamp_ns = now;
  cmd.n_joints = static_cast<std::uint32_t>(n);
  for (Eigen::Index i = 0; i < n; ++i) cmd.tau_Nm[i] = out_.tau_Nm[i];
  be.write_arm(setup_.backend_index, cmd);
  tau_sent_ = out_.tau_Nm;

  if (out_.torque_was_nonfinite && !nonfinite_reported_) {
    nonfinite_reported_ = true;
    publish_event(now, shm::EventSeverity::kError, kEventNonFiniteTorque, prev_state, out_.state,
                  "non-finite torque computed: previous command kept, fault latched");
  }
  if (out_.state != prev_state) {
    state_.store(out_.state, std::memory_order_relaxed);
    const bool stop = out_.state == shm::ArmState::kStopped;
    publish_event(now, stop ? shm::EventSeverity::kError : shm::EventSeverity::kInfo,
                  stop ? kEventSafetyStop : kEventStateChange, prev_state, out_.state,
                  out_.reason[0] != '\0' ? out_.reason : transition_reason(prev_state, out_.state, hold_applied_));
  }
  // The operator is told when its avatar arm stops (and when it runs again).
  if (is_operator_ && out_.avatar_stopped != avatar_stop_reported_) {
    avatar_stop_reported_ = out_.avatar_stopped;
    publish_event(now, out_.avatar_stopped ? shm::EventSeverity::kWarning : shm::EventSeverity::kInfo,
                  kEventAvatarStopped, out_.state, out_.state,
                  out_.avatar_stopped ? "avatar arm of this side is in a safety stop: telemandctl ack <arm>"
                                      : "avatar arm of this side left its safety stop");
  }

  // Tracking error between the operator's command and the avatar hand (report, paper's 6.6 mm).
  if (!is_operator_ && out_.state == shm::ArmState::kTracking) {
    tracking_error_.record((out_.T_common_hand.translation() - av_in_.T_common_goal.translation()).norm() * 1e3);
  }
  publish_sample(now, info, t_start);
  publish_probe(now);
  // A torque the controller could not compute is a fault from the next cycle on (this one sent
  // the previous command).
  if (out_.torque_was_nonfinite) enter_fault(kEventNonFiniteTorque, "controller torque non-finite");
  ++cycle_count_;
}

void ArmTask::publish_sample(std::uint64_t now, const rt::CycleInfo& info, std::uint64_t t_start) noexcept {
  const auto n = static_cast<Eigen::Index>(setup_.model->n_joints());
  shm::ArmSample& s = sample_;
  s.stamp_ns = now;
  s.cycle = cycle_count_;
  s.arm = static_cast<std::uint32_t>(setup_.id);
  s.state = static_cast<std::uint32_t>(out_.state);
  s.n_joints = static_cast<std::uint32_t>(n);
  s.flags = (out_.fresh ? 1u : 0u) | (out_.avatar_stopped ? 2u : 0u);
  const rt::JointVec& q = is_operator_ ? op_in_.q_rad : av_in_.q_rad;
  const rt::JointVec& dq = is_operator_ ? op_in_.dq_rad_s : av_in_.dq_rad_s;
  const rt::JointLimits& lim = setup_.model->limits();
  for (Eigen::Index i = 0; i < n; ++i) {
    s.q_rad[i] = q[i];
    s.dq_rad_s[i] = dq[i];
    s.tau_Nm[i] = out_.tau_Nm[i];
    for (int t = 0; t < rt::kNumTerms; ++t) s.tau_terms_Nm[t][i] = out_.terms[static_cast<std::size_t>(t)][i];
    s.alpha[i] = out_.alpha[i];
    s.d_pos_rad[i] = std::min(q[i] - lim.q_min_rad[i], lim.q_max_rad[i] - q[i]);
    s.d_vel_rad_s[i] = lim.dq_max_rad_s[i] - std::abs(dq[i]);
  }
  s.beta = out_.beta;
  for (std::size_t i = 0; i < shm::kMaxJoints; ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    const bool valid = k < out_.q_model_rad.size();
    s.q_model_rad[i] = valid ? out_.q_model_rad[k] : 0.0;
    s.dq_model_rad_s[i] = valid && k < out_.dq_model_rad_s.size() ? out_.dq_model_rad_s[k] : 0.0;
  }
  for (int i = 0; i < 3; ++i) {
    s.F_diff_hand[i] = out_.F_diff_hand[i];
    s.observer_amplitude[i] = out_.observer_amplitude[i];
  }
  s.observer_v = out_.observer_v;
  s.push_budget_scale = out_.push_budget_scale;
  s.feedforward_gate = out_.feedforward_gate;
  s.ik_iterations = out_.ik_iterations;
  s.ik_status = out_.ik_status;
  s.stop_reason = static_cast<std::uint32_t>(out_.stop_reason);
  store_pose(out_.T_common_hand, s.p_common_hand, s.quat_common_hand);
  store_pose(out_.T_common_goal, s.p_common_goal, s.quat_common_goal);
  for (int i = 0; i < 6; ++i) {
    s.F_hand[i] = out_.F_hand[i];
    s.F_feedback_hand[i] = out_.F_feedback_hand[i];
  }
  s.wake_latency_ns = info.wake_latency_ns;
  s.overruns = stats_ ? stats_->overruns.load(std::memory_order_relaxed) : 0;
  s.compute_ns = rt::monotonic_ns() - t_start;
  sample_w_.publish(s);
}

void ArmTask::publish_probe(std::uint64_t now) noexcept {
  if (!has_probe_ring_ || setup_.backend->read_probe(setup_.backend_index, probe_) == TM_FAULT) return;
  shm::SimProbe p{};
  p.stamp_ns = now;
  p.arm = static_cast<std::uint32_t>(setup_.id);
  std::memcpy(p.F_human_common, probe_.F_human_common, sizeof(p.F_human_common));
  std::memcpy(p.p_common_target, probe_.p_common_target, sizeof(p.p_common_target));
  std::memcpy(p.quat_common_target, probe_.quat_common_target, sizeof(p.quat_common_target));
  std::memcpy(p.F_contact_common, probe_.F_contact_common, sizeof(p.F_contact_common));
  std::memcpy(p.F_sensor_true_hand, probe_.F_sensor_true_hand, sizeof(p.F_sensor_true_hand));
  probe_w_.publish(p);
}

void ArmTask::configure_devices(const DeviceLimits& limits, double stall_timeout_s) {
  checks_.configure(*setup_.model, limits, setup_.dt_s);
  stall_timeout_ns_ = static_cast<std::uint64_t>(stall_timeout_s * 1e9);
}

void ArmTask::enter_fault(std::uint32_t code, const char* text) noexcept {
  if (fault_latched_) return;  // the first reason stands until the fault is cleared
  fault_latched_ = true;
  fault_report_pending_ = true;
  fault_latched_flag_.store(true, std::memory_order_relaxed);
  faulted_.store(true, std::memory_order_relaxed);
  fault_code_ = code;
  fault_healthy_since_ns_ = 0;
  copy_text(fault_text_, sizeof fault_text_, text);
  calib_.fault();
}

// A latched fault (docs/safety.md): safe state first — the torque of the last command falls to
// zero at the arm's torque-rate limit, so the arm's own gravity compensation holds it without a
// step — then the report; the arm publishes its sample (state fault) and tells its partner
// (avatar: feedback with state fault and no forces; operator: a command with shm::kCmdOperatorFault and
// no pose). The fault clears on acknowledge() or after devices.fault_recover_s, and only while
// every device of the arm is valid.
void ArmTask::cycle_fault(std::uint64_t now, shm::ArmState prev_state, bool healthy, bool ack,
                          const rt::CycleInfo& info, std::uint64_t t_start) noexcept {
  plugins::Backend& be = *setup_.backend;
  const auto n = static_cast<Eigen::Index>(setup_.model->n_joints());
  const rt::TorqueLimits& lim = is_operator_ ? op_.params().limits : av_.params().limits;
  tau_safe_.setZero(n);
  rt::limit_torque(tau_safe_, tau_sent_, lim.tau_max_Nm, lim.dtau_max_Nm_s, setup_.dt_s);
  tm_arm_command cmd{};
  cmd.stamp_ns = now;
  cmd.n_joints = static_cast<std::uint32_t>(n);
  for (Eigen::Index i = 0; i < n; ++i) cmd.tau_Nm[i] = tau_safe_[i];
  be.write_arm(setup_.backend_index, cmd);
  tau_sent_ = tau_safe_;
  tau_sent_prev_ = tau_safe_;  // the tracker hold's rate limit starts from what was sent
  if (is_operator_ && hands_on_) {
    for (double& b : glove_cmd_.brake) b = 0.0;  // brakes released: the operator's fingers are free
    brakes_.reset();
    be.write_glove(setup_.backend_index, glove_cmd_);
  }

  if (fault_report_pending_) {
    fault_report_pending_ = false;
    state_.store(shm::ArmState::kFault, std::memory_order_relaxed);
    publish_event(now, shm::EventSeverity::kError, fault_code_, prev_state, shm::ArmState::kFault, fault_text_);
    if (prev_state != shm::ArmState::kFault) {
      publish_event(now, shm::EventSeverity::kError, kEventStateChange, prev_state, shm::ArmState::kFault,
                    "fault latched: torque ramps to zero; telemandctl ack <arm> when the device is valid");
    }
  }

  // Partner record.
  if (is_operator_) {
    shm::TeleopCommand& c = cmd_;
    c = shm::TeleopCommand{};
    c.stamp_ns = now;
    c.seq = ++tx_seq_;
    c.flags = shm::kCmdOperatorFault;
    cmd_w_.publish(c);
  } else {
    shm::AvatarFeedback& f = fb_;
    f = shm::AvatarFeedback{};
    f.stamp_ns = now;
    f.seq = ++tx_seq_;
    f.state = static_cast<std::uint32_t>(shm::ArmState::kFault);
    f.stop_reason = static_cast<std::uint32_t>(out_.stop_reason);
    fb_w_.publish(f);
  }

  // The sample: state fault, the safe torque, the last valid measurement.
  out_.state = shm::ArmState::kFault;
  out_.tau_Nm = tau_safe_;
  for (auto& t : out_.terms) t.setZero(n);
  out_.alpha.setOnes(n);
  out_.fresh = false;
  out_.F_feedback_hand.setZero();
  publish_sample(now, info, t_start);
  publish_probe(now);  // the simulation's ground truth goes on: how the arm moves in its fault

  if (healthy) {
    if (fault_healthy_since_ns_ == 0) fault_healthy_since_ns_ = now;
  } else {
    fault_healthy_since_ns_ = 0;
  }
  const double recover_s = checks_.limits().fault_recover_s;
  const bool auto_recover = recover_s > 0.0 && fault_healthy_since_ns_ != 0 &&
                            static_cast<double>(now - fault_healthy_since_ns_) * 1e-9 >= recover_s;
  if (ack && !healthy) {
    char text[96];
    std::snprintf(text, sizeof text, "ack refused: %.80s", verdict_.text);
    publish_event(now, shm::EventSeverity::kWarning, kEventFaultAck, shm::ArmState::kFault, shm::ArmState::kFault, text);
  } else if ((ack || auto_recover) && healthy) {
    leave_fault(now, ack ? "fault acknowledged: re-engaging through the start fade"
                         : "devices valid for devices.fault_recover_s: re-engaging through the start fade");
  }
}

void ArmTask::leave_fault(std::uint64_t now, const char* how) noexcept {
  fault_latched_ = false;
  fault_latched_flag_.store(false, std::memory_order_relaxed);
  nonfinite_reported_ = false;
  // The controller starts again from the measured (checked) state: the avatar waits for a
  // command, then fades in over init_duration_s; the operator's feedback fades in and its torque
  // rises from zero at the rate limit.
  if (is_operator_) {
    read_measurement(op_in_.q_rad, op_in_.dq_rad_s, op_in_.F_sensor_raw);
    op_.reset(op_in_.q_rad);
    if (hold_applied_) op_.request_hold();
  } else {
    read_measurement(av_in_.q_rad, av_in_.dq_rad_s, av_in_.F_sensor_raw);
    av_.reset(av_in_.q_rad);
    if (hold_applied_) av_.request_hold();
    last_rx_seq_ = 0;
  }
  publish_event(now, shm::EventSeverity::kInfo, kEventFaultAck, shm::ArmState::kFault, shm::ArmState::kFault, how);
}

void ArmTask::report_slot(std::uint64_t now, const DeviceVerdict& v) noexcept {
  SlotReport& r = slot_reports_[static_cast<std::size_t>(v.slot)];
  ++r.unreported;
  if (r.last_ns != 0 && now - r.last_ns < 1'000'000'000ull) return;
  char text[96];
  if (r.unreported == 1) {
    std::snprintf(text, sizeof text, "%s", v.text);
  } else {
    std::snprintf(text, sizeof text, "%u invalid in 1 s, latest: %.60s", r.unreported, v.text);
  }
  const shm::ArmState st = state_.load(std::memory_order_relaxed);
  publish_event(now, shm::EventSeverity::kWarning, kEventDeviceInvalid, st, st, text);
  r.last_ns = now;
  r.unreported = 0;
}

void ArmTask::report_degraded(std::uint64_t now, tm_status arm_status, tm_status ft_status) noexcept {
  const bool arm = arm_status == TM_DEGRADED, ft = has_ft_ && ft_status == TM_DEGRADED;
  if (!arm && !ft) return;
  degraded_cycles_.fetch_add(1, std::memory_order_relaxed);
  ++degraded_unreported_;
  if (degraded_report_ns_ != 0 && now - degraded_report_ns_ < 1'000'000'000ull) return;
  char text[96];
  std::snprintf(text, sizeof text, "%s%s%s TM_DEGRADED: %llu cycles (%llu in total)", arm ? "arm" : "",
                arm && ft ? " and " : "", ft ? "ft_sensor" : "", static_cast<unsigned long long>(degraded_unreported_),
                static_cast<unsigned long long>(degraded_cycles_.load(std::memory_order_relaxed)));
  const shm::ArmState st = state_.load(std::memory_order_relaxed);
  publish_event(now, shm::EventSeverity::kWarning, kEventDeviceDegraded, st, st, text);
  degraded_report_ns_ = now;
  degraded_unreported_ = 0;
}

void ArmTask::report_partner(std::uint64_t now, bool faulted, const char* text) noexcept {
  if (faulted == partner_reported_) return;
  partner_reported_ = faulted;
  const shm::ArmState st = state_.load(std::memory_order_relaxed);
  publish_event(now, faulted ? shm::EventSeverity::kWarning : shm::EventSeverity::kInfo, kEventPartnerFault, st, st, text);
}

void ArmTask::read_measurement(rt::JointVec& q, rt::JointVec& dq, rt::Vector6& F_sensor_raw) const noexcept {
  const auto n = static_cast<Eigen::Index>(setup_.model->n_joints());
  for (Eigen::Index i = 0; i < n; ++i) {
    q[i] = arm_state_.q_rad[i];
    dq[i] = arm_state_.dq_rad_s[i];
  }
  for (int i = 0; i < 6; ++i) F_sensor_raw[i] = ft_.F_sensor[i];
}

// The link publishes its gain about 10 times a second, itself rate limited (link.ff_gain.fall_s,
// rise_s). Applied record by record that would step the displayed force every 100 ms, so each new
// value is approached over the interval between the last two records: a ramp one record late.
void ArmTask::update_link_gain() noexcept {
  if (link_r_.read_latest(link_q_) && link_q_.stamp_ns != link_stamp_ns_) {
    const double g = link_q_.ff_gain[is_left(setup_.id) ? 0 : 1];
    link_gain_target_ = std::isfinite(g) ? std::clamp(g, 0.0, 1.0) : 0.0;
    const double change = std::abs(link_gain_target_ - link_gain_);
    if (link_stamp_ns_ != 0 && link_q_.stamp_ns > link_stamp_ns_) {
      const double interval_s = std::clamp(static_cast<double>(link_q_.stamp_ns - link_stamp_ns_) * 1e-9, setup_.dt_s, 1.0);
      link_gain_step_ = change * setup_.dt_s / interval_s;
    } else {
      link_gain_step_ = change;  // the first record is taken as it is
    }
    link_stamp_ns_ = link_q_.stamp_ns;
  }
  link_gain_ = link_gain_target_ > link_gain_ ? std::min(link_gain_target_, link_gain_ + link_gain_step_)
                                              : std::max(link_gain_target_, link_gain_ - link_gain_step_);
}

void ArmTask::cycle_operator(std::uint64_t now, bool drop_cmd) noexcept {
  rt::OperatorInput& in = op_in_;
  in.now_ns = now;
  read_measurement(in.q_rad, in.dq_rad_s, in.F_sensor_raw);
  if (has_link_ring_) update_link_gain();
  in.link_gain = link_gain_;
  // Control mode: exo-noff and tracker display no avatar force (feedback term and tau_diff both
  // scale with link_gain), ramped over kModeFadeS: a switch never steps the torque.
  const rt::ControlMode mode_now = mode();
  feedback_gate_.set_mode(mode_now);
  in.link_gain = link_gain_ * feedback_gate_.update();

  bool got = fb_r_.read_latest(fb_) && fb_.seq != last_rx_seq_;
  if (got) last_rx_seq_ = fb_.seq;
  if (got && !check_feedback_record(fb_, slot_verdict_)) {
    report_slot(now, slot_verdict_);  // dropped: as if it never came
    got = false;
  }
  if (setup_.feedback_delay_ns > 0) {
    if (got) fb_delay_.push(fb_);
    got = fb_delay_.pop_due(now, setup_.feedback_delay_ns, fb_);
  }
  // The avatar arm in fault (its record says so) or stalled (the supervisor says so): its
  // feedback is not displayed (the channel fades out as stale feedback does) and the glove brakes
  // are released.
  if (got) partner_faulted_ = fb_.state == static_cast<std::uint32_t>(shm::ArmState::kFault);
  const bool partner_stalled = partner_stalled_.load(std::memory_order_relaxed);
  report_partner(now, partner_faulted_ || partner_stalled,
                 partner_stalled ? "avatar arm of this side stalled: force feedback fades out, glove brakes released"
                 : partner_faulted_ ? "avatar arm of this side in fault: force feedback fades out, glove brakes released"
                                    : "avatar arm of this side is back from its fault or stall");
  if (partner_faulted_ || partner_stalled) got = false;
  if (got) {
    in.feedback_valid = true;
    in.feedback_rx_ns = now;
    for (int i = 0; i < 6; ++i) {
      in.F_avatar_hand[i] = fb_.F_hand[i];
      in.F_ext_avatar_hand[i] = fb_.F_ext_hand[i];
    }
    in.avatar_state = static_cast<shm::ArmState>(fb_.state);
    const auto na = static_cast<Eigen::Index>(fb_.n_joints);
    if (setup_.avatar_model != nullptr && na == setup_.avatar_model->n_joints()) {
      in.q_avatar_rad.resize(na);
      bool finite = true;
      for (Eigen::Index i = 0; i < na; ++i) {
        in.q_avatar_rad[i] = fb_.q_avatar_rad[i];
        finite = finite && std::isfinite(fb_.q_avatar_rad[i]);
      }
      in.avatar_q_valid = finite;
    }
  }
  if (cycle_calibration(now, in.q_rad, in.dq_rad_s, in.F_sensor_raw) != CalibrationDriver::Cycle::kActive) {
    op_.update(in, out_);
  }
  cycle_glove_operator(got);
  cycle_tracker_operator(mode_now);
  const bool tracker_goal = mode_now == rt::ControlMode::kTracker && clutch_armed_;
  // Tracker mode before the avatar hand's pose is known (no feedback yet): no goal to send.
  const bool send = mode_now != rt::ControlMode::kTracker || tracker_goal;

  if (out_.state == shm::ArmState::kTracking && !drop_cmd && send) {
    shm::TeleopCommand& c = cmd_;
    c.stamp_ns = now;
    c.seq = ++tx_seq_;
    c.flags = shm::kCmdPoseValid;
    if (tracker_goal) {
      // The clutch's goal; the hand's open/closed pose is the avatar's (configured there).
      store_pose(clutch_.goal(), c.p_common_hand, c.quat_common_hand);
      for (double& v : c.V_common_hand) v = 0.0;
      c.flags |= shm::kCmdGoalFromTracker | shm::kCmdHandPose | (clutch_.hand_closed() ? shm::kCmdHandClosed : 0u);
      cmd_w_.publish(c);
      return;
    }
    store_pose(out_.T_common_hand, c.p_common_hand, c.quat_common_hand);
    for (int i = 0; i < 6; ++i) c.V_common_hand[i] = out_.V_common_hand[i];
    if (has_glove_) {
      glove_ok_ = DeviceChecker::check_glove(setup_.backend->read_glove(setup_.backend_index, glove_), glove_, slot_verdict_);
      if (glove_ok_) {
        std::memcpy(c.glove_q_rad, glove_.q_rad, sizeof(c.glove_q_rad));
        c.flags |= shm::kCmdGloveValid;
      } else {
        report_slot(now, slot_verdict_);  // no hand command this cycle; the brakes release
      }
    }
    cmd_w_.publish(c);
  }
}

void ArmTask::cycle_avatar(std::uint64_t now, bool drop_fb) noexcept {
  const auto n = static_cast<Eigen::Index>(setup_.model->n_joints());
  rt::AvatarInput& in = av_in_;
  in.now_ns = now;
  read_measurement(in.q_rad, in.dq_rad_s, in.F_sensor_raw);
  for (int i = 0; i < 6; ++i) in.F_ext_root[i] = arm_state_.F_ext_root[i];
  for (Eigen::Index i = 0; i < n; ++i) in.tau_ext_Nm[i] = arm_state_.tau_ext_Nm[i];
  bool got = cmd_r_.read_latest(cmd_) && cmd_.seq != last_rx_seq_;
  if (got) last_rx_seq_ = cmd_.seq;
  if (got && !check_command_record(cmd_, slot_verdict_)) {
    report_slot(now, slot_verdict_);  // dropped: as if it never came (the hold follows its timeout)
    got = false;
  }
  // The operator arm in fault sends commands without a pose (the avatar holds after its command
  // timeout); stalled, it sends none.
  if (got) partner_faulted_ = (cmd_.flags & shm::kCmdOperatorFault) != 0;
  const bool partner_stalled = partner_stalled_.load(std::memory_order_relaxed);
  report_partner(now, partner_faulted_ || partner_stalled,
                 partner_stalled ? "operator arm of this side stalled: holding after command_timeout_s"
                 : partner_faulted_ ? "operator arm of this side in fault: holding after command_timeout_s"
                                    : "operator arm of this side is back from its fault or stall");
  if (setup_.command_delay_ns > 0) {
    if (got) cmd_delay_.push(cmd_);
    got = cmd_delay_.pop_due(now, setup_.command_delay_ns, cmd_);
  }
  if (got && (cmd_.flags & shm::kCmdPoseValid) != 0) {
    in.command_valid = true;
    in.command_rx_ns = now;
    in.T_common_goal = load_pose(cmd_.p_common_hand, cmd_.quat_common_hand);
    for (int i = 0; i < 6; ++i) in.V_common_goal[i] = std::isfinite(cmd_.V_common_hand[i]) ? cmd_.V_common_hand[i] : 0.0;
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
      if (!pose_mode && hand_pose_primed_) {
        hand_map_.reset(std::span<const double>(pose_cmd_rad_.data(), static_cast<std::size_t>(hand_channels_)));
        hand_primed_ = true;
      }
      hand_pose_primed_ = false;
      hand_pose_mode_ = pose_mode;
    }
  }
  const CalibrationDriver::Cycle cal = cycle_calibration(now, in.q_rad, in.dq_rad_s, in.F_sensor_raw);
  if (cal != CalibrationDriver::Cycle::kActive) av_.update(in, out_);
  const bool hand_allowed = cal != CalibrationDriver::Cycle::kActive && out_.state != shm::ArmState::kStopped &&
                            out_.state != shm::ArmState::kFault;
  if (hand_pose_mode_ && tracker_poses_) {
    cycle_hand_pose_avatar(hand_allowed);
  } else {
    cycle_hand_avatar(got && (cmd_.flags & shm::kCmdGloveValid) != 0, hand_allowed);
  }

  if (!drop_fb) {
    shm::AvatarFeedback& f = fb_;
    f = shm::AvatarFeedback{};
    f.stamp_ns = now;
    f.seq = ++tx_seq_;
    f.state = static_cast<std::uint32_t>(out_.state);
    f.stop_reason = static_cast<std::uint32_t>(out_.stop_reason);
    f.n_joints = static_cast<std::uint32_t>(n);
    // A calibrating arm moves on its own: no force feedback from it.
    for (int i = 0; i < 6 && cal != CalibrationDriver::Cycle::kActive; ++i) {
      f.F_hand[i] = out_.F_hand[i];
      f.F_ext_hand[i] = out_.F_feedback_hand[i];
    }
    for (Eigen::Index i = 0; i < n; ++i) f.q_avatar_rad[i] = in.q_rad[i];
    if (hands_on_ && hand_state_valid_) {
      f.n_hand_channels = static_cast<std::uint32_t>(hand_channels_);
      for (int i = 0; i < hand_channels_; ++i) f.finger_current_mA[i] = hand_.current_mA[i];
    }
    fb_w_.publish(f);
  }
}

void ArmTask::configure_hands(const rt::HandMapConfig& c) {
  plugins::Backend& be = *setup_.backend;
  hands_on_ = false;
  if (!be.has_device(setup_.backend_index, is_operator_ ? TM_SLOT_GLOVE : TM_SLOT_HAND)) return;
  if (c.n_channels <= 0 || c.n_channels > static_cast<int>(shm::kMaxHandChannels)) {
    throw std::invalid_argument(std::string("hands: ") + shm::arm_name(setup_.id) + ": " +
                                std::to_string(c.n_channels) + " channels, expected 1.." +
                                std::to_string(shm::kMaxHandChannels));
  }
  if (is_operator_) {
    brakes_.configure(c);
    brakes_.reset();
  } else {
    hand_map_.configure(c, setup_.dt_s);
    tm_hand_state h{};
    if (be.read_hand(setup_.backend_index, h) == TM_FAULT || h.n_channels != static_cast<std::uint32_t>(c.n_channels)) {
      throw std::invalid_argument(std::string("hands.") + shm::arm_name(setup_.id) + ": the map has " +
                                  std::to_string(c.n_channels) + " channels, the backend's hand " +
                                  std::to_string(h.n_channels) + " (hands.types / the hand map)");
    }
  }
  hand_channels_ = c.n_channels;
  hand_primed_ = false;
  fb_stale_cycles_ = 0;
  hands_on_ = true;
}

// Avatar arm: glove joints of the newest command -> channel targets (linear map, limits, rate
// limits) -> write_hand; the hand state is read every cycle for the feedback's currents. Without a
// fresh hand command the hand keeps its last target. Realtime context.
bool ArmTask::read_hand_state() noexcept {
  const tm_status st = setup_.backend->read_hand(setup_.backend_index, hand_);
  hand_state_valid_ = DeviceChecker::check_hand(st, hand_, static_cast<std::uint32_t>(hand_channels_), slot_verdict_);
  // An invalid hand keeps its last command and reports no currents (the operator's brakes release).
  if (!hand_state_valid_) report_slot(av_in_.now_ns, slot_verdict_);
  if (hand_state_valid_ && !hand_primed_) {
    // The rate limit starts where the fingers are: no jump on the first command.
    hand_map_.reset(std::span<const double>(hand_.q_rad, static_cast<std::size_t>(hand_channels_)));
    hand_primed_ = true;
  }
  return hand_state_valid_;
}

void ArmTask::cycle_hand_avatar(bool command_fresh, bool allow_motion) noexcept {
  if (!hands_on_ || !read_hand_state()) return;
  plugins::Backend& be = *setup_.backend;
  const auto n = static_cast<std::size_t>(hand_channels_);
  if (!command_fresh || !allow_motion) return;
  if (hand_map_.update(std::span<const double, rt::kGloveJointCount>(cmd_.glove_q_rad, rt::kGloveJointCount),
                       std::span<double>(hand_cmd_.q_rad, n))) {
    hand_cmd_.n_channels = static_cast<std::uint32_t>(n);
    be.write_hand(setup_.backend_index, hand_cmd_);
  }
}

void ArmTask::configure_tracker_hand(const rt::HandMapConfig& c, const std::vector<double>& open_rad,
                                     const std::vector<double>& closed_rad) {
  tracker_poses_ = false;
  if (is_operator_ || !hands_on_) return;
  const auto n = static_cast<std::size_t>(c.n_channels);
  if (open_rad.size() != n || closed_rad.size() != n) {
    throw std::invalid_argument(std::string("tracker.") + shm::arm_name(setup_.id) + ": open_rad/closed_rad have " +
                                std::to_string(open_rad.size()) + "/" + std::to_string(closed_rad.size()) +
                                " values, the hand " + std::to_string(n) + " channels");
  }
  for (std::size_t i = 0; i < n; ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    pose_open_rad_[k] = std::clamp(open_rad[i], c.q_min_rad[k], c.q_max_rad[k]);
    pose_closed_rad_[k] = std::clamp(closed_rad[i], c.q_min_rad[k], c.q_max_rad[k]);
    pose_rate_rad_s_[k] = c.rate_max_rad_s[k];
  }
  hand_pose_primed_ = false;
  tracker_poses_ = true;
}

// Avatar arm in tracker mode: the hand moves to the configured open or closed pose (the operator's
// button toggles it), each channel at its rate limit, starting from the last command (no jump). The
// hand state is read every cycle for the feedback's currents. Realtime context.
void ArmTask::cycle_hand_pose_avatar(bool allow_motion) noexcept {
  if (!hands_on_ || !read_hand_state()) return;
  plugins::Backend& be = *setup_.backend;
  const auto n = static_cast<std::size_t>(hand_channels_);
  if (!hand_pose_primed_) {
    pose_cmd_rad_ = hand_map_.q_cmd();
    hand_pose_primed_ = true;
  }
  if (!allow_motion) return;
  const rt::HandVec& target = hand_pose_closed_ ? pose_closed_rad_ : pose_open_rad_;
  for (std::size_t i = 0; i < n; ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    const double step = pose_rate_rad_s_[k] * setup_.dt_s;
    pose_cmd_rad_[k] += std::clamp(target[k] - pose_cmd_rad_[k], -step, step);
    hand_cmd_.q_rad[i] = pose_cmd_rad_[k];
  }
  hand_cmd_.n_channels = static_cast<std::uint32_t>(n);
  be.write_hand(setup_.backend_index, hand_cmd_);
}

// Operator arm in tracker mode (docs/modes.md): the arm holds itself — its torque blends over
// kModeFadeS from the exoskeleton controller's to joint damping (gravity compensation is the arm's
// own), never a step — and the goal is TrackerClutch's: the tracker's motion while the clutch is
// held, relative to the avatar hand's pose at the press (FK of the received avatar joints through
// the predictive model's avatar arm model). On entering the mode the clutch starts released with
// its goal at the avatar hand. Realtime context.
void ArmTask::cycle_tracker_operator(rt::ControlMode mode) noexcept {
  const bool tracker = mode == rt::ControlMode::kTracker && tracker_available();
  const double step = setup_.dt_s / kModeFadeS;
  hold_blend_ = std::clamp(hold_blend_ + (tracker ? step : -step), 0.0, 1.0);
  if (hold_blend_ > 0.0 && out_.state == shm::ArmState::kTracking) {
    // Damping weighted by the arm's inertia, tau = -M(q) dq / kTrackerHoldTimeS: every joint's
    // velocity decays with the same time constant (a uniform joint damping gain would be 100 times
    // too stiff for the light wrist joints at a 1 kHz period), then the arm's torque limits.
    setup_.model->mass(op_in_.q_rad, M_hold_);
    tau_hold_.noalias() = M_hold_ * op_in_.dq_rad_s;
    tau_hold_ *= -1.0 / kTrackerHoldTimeS;
    out_.tau_Nm = (1.0 - hold_blend_) * out_.tau_Nm + hold_blend_ * tau_hold_;
    const rt::TorqueLimits& lim = op_.params().limits;
    rt::limit_torque(out_.tau_Nm, tau_sent_prev_, lim.tau_max_Nm, lim.dtau_max_Nm_s, setup_.dt_s);
  }
  tau_sent_prev_ = out_.tau_Nm;
  if (!tracker) {
    clutch_armed_ = false;
    return;
  }
  if (op_in_.avatar_q_valid) {
    setup_.avatar_model->fk(op_in_.q_avatar_rad, T_avatar_hand_);
    avatar_hand_known_ = T_avatar_hand_.matrix().allFinite();
  }
  if (!clutch_armed_ && avatar_hand_known_) {
    clutch_.reset(T_avatar_hand_);
    clutch_armed_ = true;
  }
  if (!clutch_armed_) return;
  bool clutch = false, button = false;
  Eigen::Isometry3d T_tracker = clutch_.goal();
  const tm_status tracker_status = setup_.backend->read_tracker(setup_.backend_index, tracker_);
  const bool tracker_ok = DeviceChecker::check_tracker(tracker_status, tracker_, slot_verdict_);
  if (!tracker_ok && tracker_status != TM_FAULT) report_slot(op_in_.now_ns, slot_verdict_);  // treated as tracking lost
  if (tracker_ok && tracker_.valid != 0) {
    T_tracker = load_pose(tracker_.p_common_hand, tracker_.quat_common_hand);
    clutch = tracker_.clutch != 0;
    button = tracker_.button != 0;
  }
  clutch_.update(T_tracker, clutch, button, T_avatar_hand_);
}

// Operator arm: the avatar hand's currents -> per-finger thresholds with hysteresis -> glove brakes
// ("The SenseGlove brake system is switched on or off depending on a pre-defined current
// threshold"). Brakes are released while the arm is not tracking and when the feedback has been
// missing for 100 ms (the avatar's state is unknown then: a blocked finger must not stay blocked).
// Realtime context.
void ArmTask::cycle_glove_operator(bool feedback_fresh) noexcept {
  if (!hands_on_) return;
  std::span<double, rt::kFingerCount> brake(glove_cmd_.brake, rt::kFingerCount);
  if (feedback_fresh) {
    fb_stale_cycles_ = 0;
    if (fb_.n_hand_channels == static_cast<std::uint32_t>(hand_channels_)) {
      brakes_.update(std::span<const double>(fb_.finger_current_mA, static_cast<std::size_t>(hand_channels_)), brake);
    } else {
      brakes_.reset();
    }
  } else if (fb_stale_cycles_ < 1000) {
    ++fb_stale_cycles_;
  }
  if (fb_stale_cycles_ > 100 || out_.state != shm::ArmState::kTracking || !feedback_gate_.brakes_allowed() || !glove_ok_ ||
      partner_faulted_ || partner_stalled_.load(std::memory_order_relaxed)) {
    brakes_.reset();
  }
  if (brakes_.mask() == 0) {
    for (double& b : brake) b = 0.0;
  }
  setup_.backend->write_glove(setup_.backend_index, glove_cmd_);
}

void ArmTask::configure_calibration(const CalibrationConfig& c) {
  const rt::ArmModel& m = *setup_.model;
  const int n = m.n_joints();
  rt::JointMotionParams p = rt::default_joint_motion_params(m);
  p.stiffness_Nm_rad *= c.stiffness_scale;
  p.damping_Nms_rad *= std::sqrt(c.stiffness_scale);  // same damping ratio
  p.dq_peak_rad_s = m.limits().dq_max_rad_s.cwiseMin(rt::JointVec::Constant(n, 2.0)) * c.velocity_fraction;
  p.ddq_peak_rad_s2 = rt::JointVec::Constant(n, c.acceleration_rad_s2);
  const rt::TorqueLimits& lim = is_operator_ ? op_.params().limits : av_.params().limits;
  if (lim.tau_max_Nm.size() == n) p.tau_max_Nm = lim.tau_max_Nm;
  if (lim.dtau_max_Nm_s.size() == n) p.dtau_max_Nm_s = lim.dtau_max_Nm_s;
  p.settle_s = c.settle_s;
  p.settled_velocity_rad_s = c.settled_velocity_rad_s;
  calib_.configure(m, p, setup_.dt_s, c.move_timeout_s);
  tau_cal_.setZero(n);
  J_cal_.setZero(6, n);
}

CalibrationDriver::Cycle ArmTask::cycle_calibration(std::uint64_t now, const rt::JointVec& q, const rt::JointVec& dq,
                                                    const rt::Vector6& F_sensor_raw) noexcept {
  const CalibrationDriver::Cycle c = calib_.cycle(now, q, dq, ft_.seq, F_sensor_raw, out_.tau_Nm, tau_cal_);
  if (c == CalibrationDriver::Cycle::kReleased) {
    // The arm controller restarts from where the calibration left the arm: the avatar waits for a
    // command (then the 3 s initialisation fade), the operator arm tracks again.
    if (is_operator_) {
      op_.reset(q);
      if (hold_applied_) op_.request_hold();
    } else {
      av_.reset(q);
      if (hold_applied_) av_.request_hold();
    }
    return c;
  }
  if (c != CalibrationDriver::Cycle::kActive) return c;
  const rt::ArmModel& m = *setup_.model;
  const rt::FtCalibration& ft = is_operator_ ? op_.params().ft : av_.params().ft;
  out_.tau_Nm = tau_cal_;
  for (auto& t : out_.terms) t.setZero(tau_cal_.size());
  out_.terms[shm::kTermCmd] = tau_cal_;
  out_.alpha.setOnes(tau_cal_.size());
  out_.beta = 1.0;
  m.fk(q, out_.T_common_hand);
  m.jacobian_root(q, J_cal_);
  out_.V_common_hand = J_cal_ * dq;
  out_.T_common_goal = out_.T_common_hand;
  out_.F_hand = rt::correct_wrench(F_sensor_raw, ft, rt::gravity_in_sensor(m, out_.T_common_hand), m.T_hand_sensor());
  out_.F_feedback_hand.setZero();
  out_.fresh = false;
  out_.torque_was_nonfinite = false;
  out_.state = shm::ArmState::kHolding;
  out_.reason = "F/T calibration: the arm visits the calibration poses, teleoperation paused";
  return c;
}

// Mass and centre of mass (in the ft_link frame) of everything rigidly attached beyond the sensor:
// the load the wrist sensor carries. Used when the config gives no ft_calibration mass/com.
void tool_load_from_urdf(const std::string& urdf, const std::string& ft_link, rt::FtCalibration& ft) {
  const KDL::Tree tree = rt::urdf_to_kdl_tree(urdf);
  auto it = tree.getSegments().find(ft_link);
  if (it == tree.getSegments().end()) return;
  KDL::RigidBodyInertia I = KDL::RigidBodyInertia::Zero();
  // Walk the subtree below ft_link accumulating inertias expressed in the ft_link frame.
  struct Item {
    KDL::SegmentMap::const_iterator seg;
    KDL::Frame T_ft_parent;
  };
  std::vector<Item> stack;
  for (auto child : GetTreeElementChildren(it->second)) stack.push_back({child, KDL::Frame::Identity()});
  while (!stack.empty()) {
    Item item = stack.back();
    stack.pop_back();
    const KDL::Segment& s = GetTreeElementSegment(item.seg->second);
    const KDL::Frame T_ft_seg = item.T_ft_parent * s.pose(0.0);
    I = I + T_ft_seg * s.getInertia();
    for (auto child : GetTreeElementChildren(item.seg->second)) stack.push_back({child, T_ft_seg});
  }
  ft.load_mass_kg = I.getMass();
  const KDL::Vector c = I.getCOG();
  ft.load_com_sensor_m = Eigen::Vector3d(c.x(), c.y(), c.z());
}

static rt::JointVec to_joint_vec(const std::vector<double>& v, int n) {
  rt::JointVec out(n);
  for (int i = 0; i < n; ++i) out[i] = v[static_cast<std::size_t>(i)];
  return out;
}

tm_arm_desc arm_desc(const ArmConfig& a, int n_joints) {
  tm_arm_desc d{};
  d.name = a.name.c_str();
  d.side = a.side.c_str();
  d.urdf_path = a.model.urdf_path.c_str();
  d.root_link = a.model.root_link.c_str();
  d.base_link = a.model.base_link.c_str();
  d.tip_link = a.model.tip_link.c_str();
  d.ft_link = a.model.ft_link.empty() ? a.model.tip_link.c_str() : a.model.ft_link.c_str();
  for (int k = 0; k < 3; ++k) {
    d.hand_xyz[k] = a.model.hand_xyz[k];
    d.hand_rpy[k] = a.model.hand_rpy[k];
  }
  for (std::size_t k = 0; k < a.q_initial_rad.size() && k < TM_MAX_JOINTS; ++k) d.q_initial_rad[k] = a.q_initial_rad[k];
  d.n_joints = static_cast<std::uint32_t>(n_joints);
  return d;
}

namespace {

// The side's parameter set completed with what each arm has of its own: torque limits from its
// model, its F/T calibration and null-space posture (Params: rt::OperatorParams or AvatarParams).
template <class Params>
Params arm_params(Params p, const ArmConfig& a, const rt::ArmModel& m, double null_stiffness,
                  double null_damping) {
  p.limits = rt::TorqueLimits{m.limits().tau_max_Nm, to_joint_vec(a.dtau_max_Nm_s, m.n_joints())};
  p.ft = a.ft;
  p.null_space.q_null_rad = to_joint_vec(a.q_null_rad, m.n_joints());
  p.null_space.stiffness_Nm_rad = null_stiffness;
  p.null_space.damping_Nms_rad = null_damping;
  return p;
}

}  // namespace

rt::OperatorParams operator_params_for(const DaemonConfig& cfg, const ArmConfig& a, const rt::ArmModel& m) {
  return arm_params(cfg.operator_params, a, m, cfg.operator_null_stiffness, cfg.operator_null_damping);
}

rt::AvatarParams avatar_params_for(const DaemonConfig& cfg, const ArmConfig& a, const rt::ArmModel& m) {
  return arm_params(cfg.avatar_params, a, m, cfg.avatar_null_stiffness, cfg.avatar_null_damping);
}

void configure_arm_task(ArmTask& task, const DaemonConfig& cfg, const ArmConfig& a, const rt::ArmModel& m) {
  task.request_mode(cfg.mode.initial);  // before configure_operator: the feedback gate starts in it
  if (task.is_operator()) {
    task.configure_operator(operator_params_for(cfg, a, m));
  } else {
    task.configure_avatar(avatar_params_for(cfg, a, m));
  }
  task.configure_calibration(cfg.calibration);
  task.configure_devices(cfg.devices, cfg.stall_timeout_s);
  const HandConfig& hand = is_left(task.id()) ? cfg.hands.left : cfg.hands.right;
  if (hand.present) task.configure_hands(hand.map);
  const TrackerHandPoses& poses = is_left(task.id()) ? cfg.mode.left : cfg.mode.right;
  if (hand.present && !poses.open_rad.empty()) task.configure_tracker_hand(hand.map, poses.open_rad, poses.closed_rad);
  if (task.is_operator() && cfg.mode.initial == rt::ControlMode::kTracker && !task.tracker_available()) {
    throw std::invalid_argument(cfg.where("mode") + ": expected a tracker for every operator arm in tracker mode, found " +
                                std::string(shm::arm_name(task.id())) + " without one (backend " +
                                cfg.backend.plugin + " has no TM_SLOT_TRACKER, or no predictive avatar model)");
  }
  task.reset(to_joint_vec(a.q_initial_rad, m.n_joints()));
}

std::uint64_t arm_params_checksum(const ArmParams& p) noexcept {
  std::uint64_t h = rt::param_checksum(p.op) * 1099511628211ull ^ rt::param_checksum(p.av);
  h = (h ^ p.generation) * 1099511628211ull;
  std::uint64_t ramp_bits = 0;
  static_assert(sizeof ramp_bits == sizeof p.ramp_s);
  std::memcpy(&ramp_bits, &p.ramp_s, sizeof ramp_bits);
  return (h ^ ramp_bits) * 1099511628211ull;
}

}  // namespace telemand::daemon
