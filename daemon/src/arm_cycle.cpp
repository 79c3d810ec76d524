#include "telemand/daemon/arm_cycle.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>

#include "pose_record.hpp"
#include "telemand/daemon/avatar_arm.hpp"
#include "telemand/daemon/operator_arm.hpp"
#include "telemand/shm/events.hpp"
#include "telemand/shm/ring_names.hpp"

namespace telemand::daemon {

namespace {

bool is_left(shm::ArmId id) {
  return id == shm::ArmId::kOperatorLeft || id == shm::ArmId::kAvatarLeft;
}

// Why an arm changed state, in words for the event ring (when the controller gave no reason).
const char* transition_reason(shm::ArmState from, shm::ArmState to, bool hold_requested) noexcept TELEMAND_NONBLOCKING {
  using S = shm::ArmState;
  if (hold_requested && to == S::kHolding) return "shutdown: safe hold requested";
  if (to == S::kInitialising)
    return from == S::kIdle ? "first command: 3 s initialisation fade" : "command again: 3 s initialisation fade";
  if (to == S::kTracking) return from == S::kInitialising ? "initialisation complete" : "tracking";
  if (to == S::kHolding) return "no command for 100 ms: holding the current pose";
  if (to == S::kFault) return "backend fault: arm to safe state";
  return "state change";
}

}  // namespace

void copy_text(char* dst, std::size_t cap, const char* src) noexcept TELEMAND_NONBLOCKING {
  std::size_t i = 0;
  for (; src[i] != '\0' && i + 1 < cap; ++i) dst[i] = src[i];
  dst[i] = '\0';
}

void check_hand_channel_count(shm::ArmId id, int n_channels) {
  if (n_channels <= 0 || n_channels > static_cast<int>(shm::kMaxHandChannels)) {
    throw std::invalid_argument(std::string("hands: ") + shm::arm_name(id) + ": " + std::to_string(n_channels) +
                                " channels, expected 1.." + std::to_string(shm::kMaxHandChannels));
  }
}

void LinkFaults::active(std::uint64_t now_ns, std::uint32_t side_bit, bool& drop_cmd,
                        bool& drop_fb) const noexcept TELEMAND_NONBLOCKING {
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

std::uint64_t arm_params_checksum(const ArmParams& p) noexcept TELEMAND_NONBLOCKING {
  std::uint64_t h = rt::param_checksum(p.op) * 1099511628211ull ^ rt::param_checksum(p.av);
  h = (h ^ p.generation) * 1099511628211ull;
  std::uint64_t ramp_bits = 0;
  static_assert(sizeof ramp_bits == sizeof p.ramp_s);
  std::memcpy(&ramp_bits, &p.ramp_s, sizeof ramp_bits);
  return (h ^ ramp_bits) * 1099511628211ull;
}

// ------------------------------------------------------------------ shared state ----

void ArmSetup::serve_all(plugins::Backend* backend, std::uint32_t index) {
  for (std::size_t k = 0; k < devices.size(); ++k) {
    const auto kind = static_cast<tm_slot_kind>(k);
    const bool has = kind == TM_SLOT_ARM || backend->has_device(index, kind);
    devices[k] = has ? SlotDevice{backend, index} : SlotDevice{};
  }
}

ArmContext::ArmContext(const ArmSetup& setup, const shm::Segment& segment) : setup_(setup), left_(is_left(setup.id)) {
  for (const rt::LinkParams* p : {&setup.command_link, &setup.feedback_link}) {
    const rt::LinkParams::Problem bad = p->check();
    if (bad.key != nullptr) {
      throw std::invalid_argument(std::string("link emulation: ") + bad.key + ": expected " + bad.expected +
                                  ", found " + std::to_string(bad.found));
    }
  }
  event_w_ = shm::RingWriter<shm::Event>(segment.ring(shm::kEventsRing, shm::record_fingerprint<shm::Event>()));
  const int n = setup.model->n_joints();
  out_.tau_Nm.setZero(n);
  for (auto& t : out_.terms) t.setZero(n);
  out_.alpha.setOnes(n);
}

void ArmContext::read_measurement(rt::JointVec& q, rt::JointVec& dq,
                                  rt::Vector6& F_sensor_raw) const noexcept TELEMAND_NONBLOCKING {
  const auto n = static_cast<Eigen::Index>(setup_.model->n_joints());
  for (Eigen::Index i = 0; i < n; ++i) {
    q[i] = arm_state_.q_rad[i];
    dq[i] = arm_state_.dq_rad_s[i];
  }
  for (int i = 0; i < 6; ++i) F_sensor_raw[i] = ft_.F_sensor[i];
}

void ArmContext::publish_event(std::uint64_t now_ns, shm::EventSeverity sev, std::uint32_t code, shm::ArmState from,
                               shm::ArmState to, const char* text) noexcept TELEMAND_NONBLOCKING {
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

bool ArmContext::within_budget(DeviceSlot slot, const char* call, std::uint64_t t0_ns,
                               DeviceVerdict& v) const noexcept TELEMAND_NONBLOCKING {
  const std::uint64_t took = rt::monotonic_ns() - t0_ns;
  if (budget_ns_ == 0 || took <= budget_ns_) return true;  // 0: no budget (lockstep default)
  return v.fail(slot, "%s %s took %.1f ms (budget %g ms)", device_slot_name(slot), call,
                static_cast<double>(took) * 1e-6, static_cast<double>(budget_ns_) * 1e-6);
}

void ArmContext::device_text(const DeviceVerdict& v, char* out, std::size_t cap) const noexcept TELEMAND_NONBLOCKING {
  const auto k = static_cast<std::size_t>(v.slot);
  if (k >= static_cast<std::size_t>(TM_SLOT_COUNT) || !setup_.devices[k].present()) {
    copy_text(out, cap, v.text);
    return;
  }
  const SlotDevice& d = setup_.devices[k];
  // The verdict's own text starts with the slot's name: said once, before the instance.
  const char* slot = device_slot_name(v.slot);
  const char* what = v.text;
  const std::size_t n = std::strlen(slot);
  if (std::strncmp(what, slot, n) == 0 && what[n] == ' ') what += n + 1;
  char reason[TM_FAULT_REASON_MAX];
  const std::size_t r = d.backend->fault_reason(d.index, static_cast<tm_slot_kind>(k), reason, sizeof reason);
  if (r > 0) {
    std::snprintf(out, cap, "%s (%s): %s: %s", slot, d.backend->instance().c_str(), what, reason);
  } else {
    std::snprintf(out, cap, "%s (%s): %s", slot, d.backend->instance().c_str(), what);
  }
}

void ArmContext::report_slot(std::uint64_t now_ns, const DeviceVerdict& v) noexcept TELEMAND_NONBLOCKING {
  SlotReport& r = slot_reports_[static_cast<std::size_t>(v.slot)];
  slot_invalid_[static_cast<std::size_t>(v.slot)].fetch_add(1, std::memory_order_relaxed);
  ++r.unreported;
  if (r.last_ns != 0 && now_ns - r.last_ns < 1'000'000'000ull) return;
  char what[96];
  device_text(v, what, sizeof what);
  char text[96];
  if (r.unreported == 1) {
    std::snprintf(text, sizeof text, "%s", what);
  } else {
    std::snprintf(text, sizeof text, "%u invalid in 1 s, latest: %.60s", r.unreported, what);
  }
  const shm::ArmState st = state();
  publish_event(now_ns, shm::EventSeverity::kWarning, shm::kEventDeviceInvalid, st, st, text);
  r.last_ns = now_ns;
  r.unreported = 0;
}

void ArmContext::report_partner(std::uint64_t now_ns, bool faulted, const char* text) noexcept TELEMAND_NONBLOCKING {
  if (faulted == partner_reported_) return;
  partner_reported_ = faulted;
  const shm::ArmState st = state();
  publish_event(now_ns, faulted ? shm::EventSeverity::kWarning : shm::EventSeverity::kInfo, shm::kEventPartnerFault, st,
                st, text);
}

// ------------------------------------------------------------------ the cycle ----

ArmCycle::ArmCycle(const ArmSetup& setup, const shm::Segment& segment)
    : ctx_(setup, segment), side_bit_(ctx_.left() ? 1u : 2u) {
  const std::string sim_ring = shm::sim_ring_name(setup.id);
  sample_w_ = shm::RingWriter<shm::ArmSample>(
      segment.ring(shm::sample_ring_name(setup.id), shm::record_fingerprint<shm::ArmSample>()));
  for (const auto& e : segment.directory()) {
    if (std::string(e.name) == sim_ring) has_probe_ring_ = setup.device(TM_SLOT_ARM).backend->has_probe();
  }
  if (has_probe_ring_) {
    probe_w_ = shm::RingWriter<shm::SimProbe>(segment.ring(sim_ring, shm::record_fingerprint<shm::SimProbe>()));
  }
  if (setup.id == shm::ArmId::kOperatorLeft || setup.id == shm::ArmId::kOperatorRight) {
    auto r = std::make_unique<OperatorArm>(ctx_, segment);
    operator_ = r.get();
    role_ = std::move(r);
  } else {
    auto r = std::make_unique<AvatarArm>(ctx_, segment);
    avatar_ = r.get();
    role_ = std::move(r);
  }
  const int n = setup.model->n_joints();
  tau_sent_.setZero(n);
  tau_safe_.setZero(n);
  has_ft_ = setup.device(TM_SLOT_FT_SENSOR).present();
  checks_.configure(*setup.model, DeviceLimits{}, setup.dt_s);
}

ArmCycle::~ArmCycle() = default;

void ArmCycle::reset(const rt::JointVec& q_initial) {
  role_->reset(q_initial);
}

void ArmCycle::request_mode(rt::ControlMode m) noexcept {
  if (operator_ != nullptr) operator_->request_mode(m);
}

bool ArmCycle::tracker_available() const noexcept {
  return operator_ != nullptr && operator_->tracker_available();
}

void ArmCycle::configure_devices(const DeviceLimits& limits, double stall_timeout_s) {
  checks_.configure(ctx_.model(), limits, ctx_.dt_s());
  ctx_.set_call_budget(limits.call_budget_ms);
  ctx_.set_stale(checks_.stale_cycles(), limits.stale_timeout_s);
  stall_timeout_ns_ = static_cast<std::uint64_t>(stall_timeout_s * 1e9);
  watchdog_ns_ = static_cast<std::uint64_t>(limits.clock_watchdog_ms * 1e6);
}

void ArmCycle::configure_calibration(const CalibrationConfig& c) {
  const rt::ArmModel& m = ctx_.model();
  const int n = m.n_joints();
  rt::JointMotionParams p = rt::default_joint_motion_params(m);
  p.stiffness_Nm_rad *= c.stiffness_scale;
  p.damping_Nms_rad *= std::sqrt(c.stiffness_scale);  // same damping ratio
  p.dq_peak_rad_s = m.limits().dq_max_rad_s.cwiseMin(rt::JointVec::Constant(n, 2.0)) * c.velocity_fraction;
  p.ddq_peak_rad_s2 = rt::JointVec::Constant(n, c.acceleration_rad_s2);
  const rt::TorqueLimits& lim = role_->limits();
  if (lim.tau_max_Nm.size() == n) p.tau_max_Nm = lim.tau_max_Nm;
  if (lim.dtau_max_Nm_s.size() == n) p.dtau_max_Nm_s = lim.dtau_max_Nm_s;
  p.settle_s = c.settle_s;
  p.settled_velocity_rad_s = c.settled_velocity_rad_s;
  calib_.configure(m, p, ctx_.dt_s(), c.move_timeout_s);
  tau_cal_.setZero(n);
  J_cal_.setZero(6, n);
}

// Read the devices -> the role's input -> the control law -> the role's devices and partner
// record -> the arm torque -> events and the sample. A latched fault replaces everything after the
// device reads with the safe state (cycle_fault).
void ArmCycle::cycle(const rt::CycleInfo& info) noexcept TELEMAND_NONBLOCKING {
  const std::uint64_t t_start = rt::monotonic_ns();
  stages_.begin(info, t_start);
  const std::uint64_t now = info.now_ns;
  const bool ack = take_requests();
  const shm::ArmState prev_state = ctx_.state();
  const bool healthy = read_devices(now, info.device_timeout);
  update_policy(now);
  if (fault_latched_) {
    stages_.end(CycleStage::kRead, rt::monotonic_ns());
    cycle_fault(now, prev_state, healthy, ack, info, t_start);
    ++cycle_count_;
    return;
  }
  if (ft_hold_) cycle_ft_hold(now, prev_state, ack);
  bool drop_cmd = false, drop_fb = false;
  if (ctx_.setup().faults != nullptr) ctx_.setup().faults->active(now, side_bit_, drop_cmd, drop_fb);
  stages_.end(CycleStage::kRead, rt::monotonic_ns());

  role_->read(now);
  const bool calibrating = cycle_calibration(now) == rt::CalibrationDriver::Cycle::kActive;
  role_->control(calibrating);
  // The torque-rate limit also holds across a controller restart (leaving an F/T or policy hold
  // starts the controller from zero torque while the arm still gets its hold torque).
  const rt::TorqueLimits& lim = role_->limits();
  if (lim.dtau_max_Nm_s.size() == tau_sent_.size() && lim.tau_max_Nm.size() == tau_sent_.size()) {
    rt::limit_torque(ctx_.out().tau_Nm, tau_sent_, lim.tau_max_Nm, lim.dtau_max_Nm_s, ctx_.dt_s());
  }
  stages_.end(CycleStage::kControl, rt::monotonic_ns());
  role_->write(now, is_operator() ? drop_cmd : drop_fb, calibrating);
  write_arm(now, ctx_.out().tau_Nm);
  stages_.end(CycleStage::kWrite, rt::monotonic_ns());

  report_deadline(now);
  report_transitions(now, prev_state);
  publish_sample(now, info, t_start);
  publish_probe(now);
  // A torque the controller could not compute is a fault from the next cycle on (this one sent
  // the previous command).
  if (ctx_.out().torque_was_nonfinite) enter_fault(shm::kEventNonFiniteTorque, "controller torque non-finite");
  stages_.end(CycleStage::kPublish, rt::monotonic_ns());
  ++cycle_count_;
}

void ArmCycle::report_deadline(std::uint64_t now) noexcept TELEMAND_NONBLOCKING {
  char text[96];
  if (!stages_.check_deadline(text, sizeof text)) return;
  const shm::ArmState st = ctx_.state();
  ctx_.publish_event(now, shm::EventSeverity::kWarning, shm::kEventDeadlineMiss, st, st, text);
}

void ArmCycle::set_device_load(double mass_kg, const Eigen::Vector3d& com_ft_m) noexcept {
  device_load_ = tm_load{};
  device_load_.mass_kg = mass_kg;
  for (int k = 0; k < 3; ++k) device_load_.com_ft_m[k] = com_ft_m[k];
}

// A new F/T load (a calibration, an edited ft_calibration) to the arm device's own gravity
// compensation (ABI 2.0 set_load); a refusal keeps the device's load and is counted.
void ArmCycle::update_device_load(const rt::FtCalibration& ft) noexcept TELEMAND_NONBLOCKING {
  bool same = ft.load_mass_kg == device_load_.mass_kg;
  for (int k = 0; k < 3; ++k) same = same && ft.load_com_sensor_m[k] == device_load_.com_ft_m[k];
  if (same) return;
  tm_load l{};
  l.mass_kg = ft.load_mass_kg;
  for (int k = 0; k < 3; ++k) l.com_ft_m[k] = ft.load_com_sensor_m[k];
  const SlotDevice& arm = ctx_.device(TM_SLOT_ARM);
  loads_sent_.fetch_add(1, std::memory_order_relaxed);
  if (arm.backend->set_load(arm.index, l) == TM_OK) {
    device_load_ = l;
  } else {
    loads_refused_.fetch_add(1, std::memory_order_relaxed);
  }
}

bool ArmCycle::take_requests() noexcept TELEMAND_NONBLOCKING {
  // Hot reload: a whole new parameter set at the cycle boundary (docs/config.md "Hot reload").
  if (const ArmParams* p = params_box_.take()) {
    if (arm_params_checksum(*p) != p->checksum) {
      params_refused_.fetch_add(1, std::memory_order_relaxed);
    } else {
      role_->set_params(*p);
      update_device_load(is_operator() ? p->op.ft : p->av.ft);
      params_generation_.store(p->generation, std::memory_order_relaxed);
      params_taken_.fetch_add(1, std::memory_order_relaxed);
    }
  }
  const bool ack = ack_requested_.exchange(false, std::memory_order_relaxed);
  if (ack && !fault_latched_ && !ft_hold_) role_->acknowledge();
  if (hold_requested_.load(std::memory_order_relaxed) && !hold_applied_) {
    role_->request_hold();
    hold_applied_ = true;
    calib_.abort();  // a running F/T calibration ends here: the controller holds where the arm is
  }
  return ack;
}

bool ArmCycle::device_clocked() const noexcept {
  const SlotDevice& arm = ctx_.device(TM_SLOT_ARM);
  return arm.present() && arm.backend->clocks_cycle(arm.index);
}

bool ArmCycle::clock_stats(tm_clock_stats& out) const noexcept {
  const SlotDevice& arm = ctx_.device(TM_SLOT_ARM);
  out = tm_clock_stats{};
  return arm.present() && arm.backend->clock_stats(arm.index, out);
}

rt::DeviceWait ArmCycle::wait_device(std::uint64_t deadline_ns, std::uint64_t& ready_ns) noexcept {
  const SlotDevice& arm = ctx_.device(TM_SLOT_ARM);
  const tm_status s = arm.backend->wait_arm(arm.index, deadline_ns, ready_ns);
  return s == TM_OK ? rt::DeviceWait::kReady : s == TM_DEGRADED ? rt::DeviceWait::kTimeout : rt::DeviceWait::kFault;
}

bool ArmCycle::read_devices(std::uint64_t now, bool device_timeout) noexcept TELEMAND_NONBLOCKING {
  const SlotDevice& arm = ctx_.device(TM_SLOT_ARM);
  const SlotDevice& ft = ctx_.device(TM_SLOT_FT_SENSOR);
  if (device_timeout) {
    // The watchdog of a device-clocked arm (docs/safety.md "Device-clocked cycles"): the device
    // sent no state for devices.clock_watchdog_ms; the arm goes to its safe state.
    DeviceVerdict v;
    v.fail(DeviceSlot::kArm, "arm no state from the device for %.1f ms (devices.clock_watchdog_ms)",
           static_cast<double>(watchdog_ns_) * 1e-6);
    char text[96];
    ctx_.device_text(v, text, sizeof text);
    enter_fault(shm::kEventBackendFault, text);
  }
  // The boundary (docs/safety.md): no device value reaches a controller unchecked, and no call
  // may take longer than devices.call_budget_ms (monotonic clock, also in lockstep time). A bad
  // arm reading latches the arm's fault (its torque ramps to zero); a bad wrist reading the F/T
  // hold (the arm holds on its last good reading, the force feedback fades out).
  std::uint64_t t0 = rt::monotonic_ns();
  const tm_status arm_status = arm.backend->read_arm(arm.index, ctx_.arm_state());
  stages_.device_call(CycleStage::kRead, "read_arm", rt::monotonic_ns() - t0);
  verdict_ = DeviceVerdict{};
  const bool arm_ok = checks_.check_arm(arm_status, ctx_.arm_state(), verdict_) &&
                      ctx_.within_budget(DeviceSlot::kArm, "read_arm", t0, verdict_);
  if (!arm_ok) {
    char text[96];
    ctx_.device_text(verdict_, text, sizeof text);
    enter_fault(arm_status == TM_FAULT ? shm::kEventBackendFault : shm::kEventDeviceInvalid, text);
  }
  tm_status ft_status = TM_OK;
  ft_ok_ = true;
  if (has_ft_) {
    t0 = rt::monotonic_ns();
    ft_status = ft.backend->read_ft(ft.index, ctx_.ft());
    stages_.device_call(CycleStage::kRead, "read_ft", rt::monotonic_ns() - t0);
    DeviceVerdict fv;
    ft_ok_ = checks_.check_ft(ft_status, ctx_.ft(), fv) && ctx_.within_budget(DeviceSlot::kFtSensor, "read_ft", t0, fv);
    if (ft_ok_) {
      ft_good_ = ctx_.ft();
    } else {
      ctx_.ft() = ft_good_;
      if (!ft_hold_) {
        char text[96];
        ctx_.device_text(fv, text, sizeof text);
        enter_ft_hold(ft_status == TM_FAULT ? shm::kEventBackendFault : shm::kEventDeviceInvalid, text);
      }
      if (arm_ok) verdict_ = fv;
    }
  }
  const bool healthy = arm_ok && ft_ok_;
  report_degraded(now, arm_status, ft_status);
  if (healthy && prev_cycle_ns_ != 0 && now > prev_cycle_ns_ && now - prev_cycle_ns_ > stall_timeout_ns_) {
    // The thread came back from a stall (a device call that blocked): what it computed before is
    // stale, and the partner was told it stalled.
    DeviceVerdict v;
    v.fail(DeviceSlot::kArm, "cycle stalled %.1f ms (expected at most %.1f ms)",
           static_cast<double>(now - prev_cycle_ns_) * 1e-6, static_cast<double>(stall_timeout_ns_) * 1e-6);
    enter_fault(shm::kEventArmStalled, v.text);
  }
  prev_cycle_ns_ = now;
  return healthy;
}

rt::CalibrationDriver::Cycle ArmCycle::cycle_calibration(std::uint64_t now) noexcept TELEMAND_NONBLOCKING {
  rt::ControllerOutput& out = ctx_.out();
  const rt::CalibrationDriver::Cycle c =
      calib_.cycle(now, role_->q(), role_->dq(), ctx_.ft().seq, role_->F_sensor_raw(), out.tau_Nm, tau_cal_);
  if (c == rt::CalibrationDriver::Cycle::kReleased) {
    // The arm controller restarts from where the calibration left the arm: the avatar waits for a
    // command (then the 3 s initialisation fade), the operator arm tracks again.
    restart();
  } else if (c == rt::CalibrationDriver::Cycle::kActive) {
    rt::calibration_output(ctx_.model(), role_->ft_calibration(), role_->q(), role_->dq(), role_->F_sensor_raw(),
                           tau_cal_, J_cal_, out);
  }
  return c;
}

void ArmCycle::restart() noexcept TELEMAND_NONBLOCKING {
  role_->reset(role_->q());
  if (hold_applied_ || ft_hold_ || policy_hold_) role_->request_hold();
}

void ArmCycle::write_arm(std::uint64_t now, const rt::JointVec& tau_Nm) noexcept TELEMAND_NONBLOCKING {
  const auto n = static_cast<Eigen::Index>(ctx_.model().n_joints());
  tm_arm_command cmd{};
  cmd.stamp_ns = now;
  cmd.n_joints = static_cast<std::uint32_t>(n);
  for (Eigen::Index i = 0; i < n; ++i) cmd.tau_Nm[i] = tau_Nm[i];
  const SlotDevice& arm = ctx_.device(TM_SLOT_ARM);
  const std::uint64_t t0 = rt::monotonic_ns();
  arm.backend->write_arm(arm.index, cmd);
  stages_.device_call(CycleStage::kWrite, "write_arm", rt::monotonic_ns() - t0);
  tau_sent_ = tau_Nm;
  DeviceVerdict v;
  if (!fault_latched_ && !ctx_.within_budget(DeviceSlot::kArm, "write_arm", t0, v)) {
    char text[96];
    ctx_.device_text(v, text, sizeof text);
    enter_fault(shm::kEventDeviceInvalid, text);  // the safe state from the next cycle on
  }
}

void ArmCycle::report_transitions(std::uint64_t now, shm::ArmState prev_state) noexcept TELEMAND_NONBLOCKING {
  const rt::ControllerOutput& out = ctx_.out();
  if (out.torque_was_nonfinite && !nonfinite_reported_) {
    nonfinite_reported_ = true;
    ctx_.publish_event(now, shm::EventSeverity::kError, shm::kEventNonFiniteTorque, prev_state, out.state,
                       "non-finite torque computed: previous command kept, fault latched");
  }
  if (out.state != prev_state) {
    ctx_.set_state(out.state);
    const bool stop = out.state == shm::ArmState::kStopped;
    const bool held = (ft_hold_ || policy_hold_) && !hold_applied_ && out.state == shm::ArmState::kHolding;
    ctx_.publish_event(now, stop ? shm::EventSeverity::kError : shm::EventSeverity::kInfo,
                       stop ? shm::kEventSafetyStop : shm::kEventStateChange, prev_state, out.state,
                       held                    ? hold_reason_
                       : out.reason[0] != '\0' ? out.reason
                                               : transition_reason(prev_state, out.state, hold_applied_));
  }
  // The operator is told when its avatar arm stops (and when it runs again).
  if (is_operator() && out.avatar_stopped != avatar_stop_reported_) {
    avatar_stop_reported_ = out.avatar_stopped;
    ctx_.publish_event(now, out.avatar_stopped ? shm::EventSeverity::kWarning : shm::EventSeverity::kInfo,
                       shm::kEventAvatarStopped, out.state, out.state,
                       out.avatar_stopped ? "avatar arm of this side is in a safety stop: telemandctl ack <arm>"
                                          : "avatar arm of this side left its safety stop");
  }
}

void ArmCycle::publish_sample(std::uint64_t now, const rt::CycleInfo& info,
                              std::uint64_t t_start) noexcept TELEMAND_NONBLOCKING {
  const rt::ControllerOutput& out = ctx_.out();
  const auto n = static_cast<Eigen::Index>(ctx_.model().n_joints());
  shm::ArmSample& s = sample_;
  s.stamp_ns = now;
  s.cycle = cycle_count_;
  s.arm = static_cast<std::uint32_t>(ctx_.id());
  s.state = static_cast<std::uint32_t>(out.state);
  s.n_joints = static_cast<std::uint32_t>(n);
  s.flags = (out.fresh ? 1u : 0u) | (out.avatar_stopped ? 2u : 0u);
  const rt::JointVec& q = role_->q();
  const rt::JointVec& dq = role_->dq();
  const rt::JointLimits& lim = ctx_.model().limits();
  for (Eigen::Index i = 0; i < n; ++i) {
    s.q_rad[i] = q[i];
    s.dq_rad_s[i] = dq[i];
    s.tau_Nm[i] = out.tau_Nm[i];
    for (int t = 0; t < rt::kNumTerms; ++t) s.tau_terms_Nm[t][i] = out.terms[static_cast<std::size_t>(t)][i];
    s.alpha[i] = out.alpha[i];
    s.d_pos_rad[i] = std::min(q[i] - lim.q_min_rad[i], lim.q_max_rad[i] - q[i]);
    s.d_vel_rad_s[i] = lim.dq_max_rad_s[i] - std::abs(dq[i]);
  }
  s.beta = out.beta;
  for (std::size_t i = 0; i < shm::kMaxJoints; ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    const bool valid = k < out.q_model_rad.size();
    s.q_model_rad[i] = valid ? out.q_model_rad[k] : 0.0;
    s.dq_model_rad_s[i] = valid && k < out.dq_model_rad_s.size() ? out.dq_model_rad_s[k] : 0.0;
  }
  for (int i = 0; i < 3; ++i) {
    s.F_diff_hand[i] = out.F_diff_hand[i];
    s.observer_amplitude[i] = out.observer_amplitude[i];
  }
  s.observer_v = out.observer_v;
  s.push_budget_scale = out.push_budget_scale;
  s.feedforward_gate = out.feedforward_gate;
  for (int i = 0; i < 2; ++i) {
    const rt::PortEnergies& e = out.passivity[i];
    s.energy_in_J[i] = e.in_J;
    s.energy_out_J[i] = e.out_J;
    s.energy_remote_in_J[i] = e.remote_in_J;
    s.energy_remote_out_J[i] = e.remote_out_J;
    s.energy_observed_J[i] = e.observed_J();
    s.energy_dissipated_J[i] = e.dissipated_J;
    s.passivity_damping[i] = e.gain;
    s.drift[i] = out.drift[i];
  }
  s.ik_iterations = out.ik_iterations;
  s.ik_status = out.ik_status;
  s.stop_reason = static_cast<std::uint32_t>(out.stop_reason);
  store_pose(out.T_common_hand, s.p_common_hand, s.quat_common_hand);
  store_pose(out.T_common_goal, s.p_common_goal, s.quat_common_goal);
  for (int i = 0; i < 6; ++i) {
    s.F_hand[i] = out.F_hand[i];
    s.F_feedback_hand[i] = out.F_feedback_hand[i];
  }
  s.wake_latency_ns = info.wake_latency_ns;
  s.overruns = stats_ ? stats_->overruns.load(std::memory_order_relaxed) : 0;
  s.compute_ns = rt::monotonic_ns() - t_start;
  sample_w_.publish(s);
}

void ArmCycle::publish_probe(std::uint64_t now) noexcept TELEMAND_NONBLOCKING {
  const SlotDevice& arm = ctx_.device(TM_SLOT_ARM);
  if (!has_probe_ring_ || arm.backend->read_probe(arm.index, probe_) == TM_FAULT) return;
  shm::SimProbe p{};
  p.stamp_ns = now;
  p.arm = static_cast<std::uint32_t>(ctx_.id());
  std::memcpy(p.F_human_common, probe_.F_human_common, sizeof(p.F_human_common));
  std::memcpy(p.p_common_target, probe_.p_common_target, sizeof(p.p_common_target));
  std::memcpy(p.quat_common_target, probe_.quat_common_target, sizeof(p.quat_common_target));
  std::memcpy(p.F_contact_common, probe_.F_contact_common, sizeof(p.F_contact_common));
  std::memcpy(p.F_sensor_true_hand, probe_.F_sensor_true_hand, sizeof(p.F_sensor_true_hand));
  std::memcpy(p.F_sensor_true_ft, probe_.F_sensor_true_ft, sizeof(p.F_sensor_true_ft));
  probe_w_.publish(p);
}

// ------------------------------------------------------------------ faults ----

void ArmCycle::enter_fault(std::uint32_t code, const char* text) noexcept TELEMAND_NONBLOCKING {
  if (fault_latched_) return;  // the first reason stands until the fault is cleared
  fault_latched_ = true;
  fault_report_pending_ = true;
  fault_latched_flag_.store(true, std::memory_order_relaxed);
  faulted_.store(true, std::memory_order_relaxed);
  fault_code_ = code;
  fault_healthy_since_ns_ = 0;
  copy_text(fault_text_, sizeof fault_text_, text);
  set_faulted_slot(TM_SLOT_ARM, true);
  slot_fault_count_[TM_SLOT_ARM].fetch_add(1, std::memory_order_relaxed);
  calib_.fault();
}

// A latched fault (docs/safety.md): safe state first — the torque of the last command falls to
// zero at the arm's torque-rate limit, so the arm's own gravity compensation holds it without a
// step — then the report; the arm publishes its sample (state fault) and tells its partner
// (avatar: feedback with state fault and no forces; operator: a command with shm::kCmdOperatorFault
// and no pose). The fault clears on acknowledge() or after devices.fault_recover_s, and only while
// every device of the arm is valid.
void ArmCycle::cycle_fault(std::uint64_t now, shm::ArmState prev_state, bool healthy, bool ack,
                           const rt::CycleInfo& info, std::uint64_t t_start) noexcept TELEMAND_NONBLOCKING {
  const auto n = static_cast<Eigen::Index>(ctx_.model().n_joints());
  const rt::TorqueLimits& lim = role_->limits();
  tau_safe_.setZero(n);
  rt::limit_torque(tau_safe_, tau_sent_, lim.tau_max_Nm, lim.dtau_max_Nm_s, ctx_.dt_s());
  stages_.end(CycleStage::kControl, rt::monotonic_ns());
  write_arm(now, tau_safe_);
  role_->write_fault_devices(tau_safe_);
  stages_.end(CycleStage::kWrite, rt::monotonic_ns());
  report_deadline(now);

  if (fault_report_pending_) {
    fault_report_pending_ = false;
    ctx_.set_state(shm::ArmState::kFault);
    ctx_.publish_event(now, shm::EventSeverity::kError, fault_code_, prev_state, shm::ArmState::kFault, fault_text_);
    if (prev_state != shm::ArmState::kFault) {
      ctx_.publish_event(now, shm::EventSeverity::kError, shm::kEventStateChange, prev_state, shm::ArmState::kFault,
                         "fault latched: torque ramps to zero; telemandctl ack <arm> when the device is valid");
    }
  }
  role_->write_fault_record(now);

  // The sample: state fault, the safe torque, the last valid measurement.
  rt::ControllerOutput& out = ctx_.out();
  out.state = shm::ArmState::kFault;
  out.tau_Nm = tau_safe_;
  for (auto& t : out.terms) t.setZero(n);
  out.alpha.setOnes(n);
  out.fresh = false;
  out.F_feedback_hand.setZero();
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
    ctx_.publish_event(now, shm::EventSeverity::kWarning, shm::kEventFaultAck, shm::ArmState::kFault,
                       shm::ArmState::kFault, text);
  } else if ((ack || auto_recover) && healthy) {
    leave_fault(now, ack ? "fault acknowledged: re-engaging through the start fade"
                         : "devices valid for devices.fault_recover_s: re-engaging through the start fade");
  }
  stages_.end(CycleStage::kPublish, rt::monotonic_ns());
}

void ArmCycle::leave_fault(std::uint64_t now, const char* how) noexcept TELEMAND_NONBLOCKING {
  fault_latched_ = false;
  fault_latched_flag_.store(false, std::memory_order_relaxed);
  set_faulted_slot(TM_SLOT_ARM, false);
  nonfinite_reported_ = false;
  if (ft_hold_) {  // the devices are valid (the caller checked): the F/T hold ends with the fault
    ft_hold_ = false;
    ft_report_pending_ = false;
    ctx_.set_ft_hold(false);
    ft_hold_flag_.store(false, std::memory_order_relaxed);
    set_faulted_slot(TM_SLOT_FT_SENSOR, false);
  }
  // The controller starts again from the measured (checked) state: the avatar waits for a
  // command, then fades in over init_duration_s; the operator's feedback fades in and its torque
  // rises from zero at the rate limit.
  role_->resume();
  restart();
  ctx_.publish_event(now, shm::EventSeverity::kInfo, shm::kEventFaultAck, shm::ArmState::kFault, shm::ArmState::kFault,
                     how);
}

void ArmCycle::set_faulted_slot(tm_slot_kind k, bool on) noexcept TELEMAND_NONBLOCKING {
  const std::uint32_t bit = TM_SLOT_BIT(k);
  if (on) {
    faulted_slots_.fetch_or(bit, std::memory_order_relaxed);
  } else {
    faulted_slots_.fetch_and(~bit, std::memory_order_relaxed);
  }
}

// The wrist sensor's safe state (docs/safety.md "Safe state per slot"): the arm holds — the
// avatar's impedance hold at the measured pose, the operator's gravity compensation with hold
// damping — on the last reading that passed, and the force feedback fades out (the avatar's
// feedback record, AvatarArm). Latched like the arm's fault.
void ArmCycle::enter_ft_hold(std::uint32_t code, const char* text) noexcept TELEMAND_NONBLOCKING {
  ft_hold_ = true;
  ft_report_pending_ = true;
  ft_hold_flag_.store(true, std::memory_order_relaxed);
  ctx_.set_ft_hold(true);
  ft_code_ = code;
  ft_healthy_since_ns_ = 0;
  copy_text(ft_text_, sizeof ft_text_, text);
  std::snprintf(hold_reason_, sizeof hold_reason_, "ft_sensor fault: holding, force feedback fades out");
  set_faulted_slot(TM_SLOT_FT_SENSOR, true);
  slot_fault_count_[TM_SLOT_FT_SENSOR].fetch_add(1, std::memory_order_relaxed);
  calib_.fault();
  role_->request_hold();
}

void ArmCycle::cycle_ft_hold(std::uint64_t now, shm::ArmState prev_state, bool ack) noexcept TELEMAND_NONBLOCKING {
  if (ft_report_pending_) {
    ft_report_pending_ = false;
    ctx_.publish_event(now, shm::EventSeverity::kError, ft_code_, prev_state, prev_state, ft_text_);
  }
  if (ft_ok_) {
    if (ft_healthy_since_ns_ == 0) ft_healthy_since_ns_ = now;
  } else {
    ft_healthy_since_ns_ = 0;
  }
  const double recover_s = checks_.limits().fault_recover_s;
  const bool auto_recover = recover_s > 0.0 && ft_healthy_since_ns_ != 0 &&
                            static_cast<double>(now - ft_healthy_since_ns_) * 1e-9 >= recover_s;
  if (ack && !ft_ok_) {
    char text[96];
    std::snprintf(text, sizeof text, "ack refused: %.80s", verdict_.text);
    ctx_.publish_event(now, shm::EventSeverity::kWarning, shm::kEventFaultAck, prev_state, prev_state, text);
  } else if ((ack || auto_recover) && ft_ok_) {
    leave_ft_hold(now, ack ? "ft_sensor fault acknowledged: re-engaging through the start fade"
                           : "ft_sensor valid for devices.fault_recover_s: re-engaging through the start fade");
  }
}

void ArmCycle::leave_ft_hold(std::uint64_t now, const char* how) noexcept TELEMAND_NONBLOCKING {
  ft_hold_ = false;
  ctx_.set_ft_hold(false);
  ft_hold_flag_.store(false, std::memory_order_relaxed);
  set_faulted_slot(TM_SLOT_FT_SENSOR, false);
  restart();  // the controller starts again from the measured state (the start fade)
  const shm::ArmState st = ctx_.state();
  ctx_.publish_event(now, shm::EventSeverity::kInfo, shm::kEventFaultAck, st, st, how);
}

// devices.fault_policy (docs/safety.md "Fault policy"): this arm's own latched fault on the
// board; while an arm whose fault the policy extends to this one is in fault, this arm holds
// (its controller's safe hold), and starts again through its start fade when that clears.
void ArmCycle::update_policy(std::uint64_t now) noexcept TELEMAND_NONBLOCKING {
  FaultBoard* board = ctx_.setup().fault_board;
  if (board == nullptr) return;
  const auto self = static_cast<std::uint32_t>(ctx_.id());
  board->set(self, fault_latched_ || ft_hold_);
  const int holder = board->holder(self);
  const bool hold = holder >= 0;
  if (hold == policy_hold_) return;
  policy_hold_ = hold;
  policy_hold_flag_.store(hold, std::memory_order_relaxed);
  const shm::ArmState st = ctx_.state();
  char text[96];
  if (hold) {
    std::snprintf(text, sizeof text, "fault_policy %s: holding while %s is in fault", fault_policy_name(board->policy),
                  shm::arm_name(static_cast<shm::ArmId>(holder)));
    if (!ft_hold_) copy_text(hold_reason_, sizeof hold_reason_, text);
    calib_.abort();
    if (!fault_latched_) role_->request_hold();
  } else {
    std::snprintf(text, sizeof text, "fault_policy %s: the fault cleared, re-engaging through the start fade",
                  fault_policy_name(board->policy));
    if (!fault_latched_ && !ft_hold_) restart();
  }
  ctx_.publish_event(now, hold ? shm::EventSeverity::kWarning : shm::EventSeverity::kInfo, shm::kEventPartnerFault, st,
                     st, text);
}

void ArmCycle::report_degraded(std::uint64_t now, tm_status arm_status,
                               tm_status ft_status) noexcept TELEMAND_NONBLOCKING {
  const bool arm = arm_status == TM_DEGRADED, ft = has_ft_ && ft_status == TM_DEGRADED;
  if (!arm && !ft) return;
  degraded_cycles_.fetch_add(1, std::memory_order_relaxed);
  if (arm) slot_degraded_count_[TM_SLOT_ARM].fetch_add(1, std::memory_order_relaxed);
  if (ft) slot_degraded_count_[TM_SLOT_FT_SENSOR].fetch_add(1, std::memory_order_relaxed);
  ++degraded_unreported_;
  if (degraded_report_ns_ != 0 && now - degraded_report_ns_ < 1'000'000'000ull) return;
  char text[96];
  std::snprintf(text, sizeof text, "%s%s%s TM_DEGRADED: %llu cycles (%llu in total)", arm ? "arm" : "",
                arm && ft ? " and " : "", ft ? "ft_sensor" : "", static_cast<unsigned long long>(degraded_unreported_),
                static_cast<unsigned long long>(degraded_cycles_.load(std::memory_order_relaxed)));
  const shm::ArmState st = ctx_.state();
  ctx_.publish_event(now, shm::EventSeverity::kWarning, shm::kEventDeviceDegraded, st, st, text);
  degraded_report_ns_ = now;
  degraded_unreported_ = 0;
}

}  // namespace telemand::daemon
