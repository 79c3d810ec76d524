// What an arm's role (operator or avatar) and the role-neutral cycle (arm_cycle.hpp) share:
//   - ArmSetup: the arm's devices, model and link emulation, given at construction;
//   - ArmParams: one hot-reload parameter set (docs/config.md "Hot reload");
//   - ArmContext: the cycle's shared state a role reads and reports through (this cycle's checked
//     device readings, the controller output, the event ring and its rate-limited reports);
//   - ArmRole: the interface the cycle calls, in cycle order (read -> control -> write), with the
//     realtime contract on every realtime member: noexcept TELEMAND_NONBLOCKING, no allocation,
//     no lock, no system call but the clock (docs/ARCHITECTURE.md "Realtime contract").
// OperatorArm (operator_arm.hpp) and AvatarArm (avatar_arm.hpp) implement ArmRole.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <vector>

#include "telemand/daemon/device_checks.hpp"
#include "telemand/plugins/loader.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/controllers.hpp"
#include "telemand/rt/hand_control.hpp"
#include "telemand/rt/link_model.hpp"
#include "telemand/shm/realtime.hpp"
#include "telemand/shm/records.hpp"
#include "telemand/shm/segment.hpp"

namespace telemand::daemon {

struct LinkFaults;

/// The backend instance serving one slot of an arm (ABI 2.0: a device per slot) and the arm's index
/// in that instance's tm_backend_config.arms. No backend: the arm has no device in the slot.
struct SlotDevice {
  plugins::Backend* backend = nullptr;
  std::uint32_t index = 0;
  bool present() const noexcept { return backend != nullptr; }
};

/// One arm's devices, model and link emulation.
struct ArmSetup {
  shm::ArmId id;
  /// The device of each slot, index tm_slot_kind (arm, ft_sensor, hand, glove, tracker). The arm
  /// slot is always present; the simulation probe is read from the arm slot's instance.
  std::array<SlotDevice, TM_SLOT_COUNT> devices{};
  /// Setup: every slot from one instance (the one-backend form, tests): the arm slot, and each other
  /// slot the backend says it has for arm `index` (has_device).
  void serve_all(plugins::Backend* backend, std::uint32_t index);
  const SlotDevice& device(tm_slot_kind kind) const noexcept { return devices[static_cast<std::size_t>(kind)]; }
  const rt::ArmModel* model = nullptr;
  const LinkFaults* faults = nullptr;
  /// The process's latched-fault word and policy (devices.fault_policy; nullptr: no policy holds).
  FaultBoard* fault_board = nullptr;
  double dt_s = 1e-3;
  /// Operator arms: this side's avatar arm model (an instance of its own, for the predictive
  /// model; nullptr disables it).
  const rt::ArmModel* avatar_model = nullptr;
  /// Link emulation in the single process (config `emulation`, rt/link_model.hpp): the
  /// operator -> avatar direction (applied by the avatar arm) and avatar -> operator (applied by
  /// the operator arm); inactive parameters: no emulation. Each direction's generator is seeded
  /// with rt::flow_seed(link_seed, 2 side + 0 | 1) (command | feedback).
  rt::LinkParams command_link;
  rt::LinkParams feedback_link;
  std::uint64_t link_seed = 1;
};

/// One arm's controller parameters as a hot reload hands them over (docs/config.md "Hot reload").
struct ArmParams {
  std::uint64_t generation = 0;  // accepted reloads before this set
  double ramp_s = 0.0;           // the gains move to these values over this time
  rt::OperatorParams op;         // used by an operator arm
  rt::AvatarParams av;           // used by an avatar arm
  std::uint64_t checksum = 0;    // arm_params_checksum(), set by the producer, verified by the arm
};
/// Over generation, ramp_s and every field of op and av. Realtime context.
std::uint64_t arm_params_checksum(const ArmParams& p) noexcept TELEMAND_NONBLOCKING;

/// Copies src into dst (capacity cap, always NUL-terminated). Realtime context.
void copy_text(char* dst, std::size_t cap, const char* src) noexcept TELEMAND_NONBLOCKING;
/// Setup: throws std::invalid_argument unless a hand map's channel count fits a ring record
/// (1..shm::kMaxHandChannels).
void check_hand_channel_count(shm::ArmId id, int n_channels);

/// The cycle's state shared with its role. Setup members throw; the rest is realtime context.
class ArmContext {
 public:
  ArmContext(const ArmSetup& setup, const shm::Segment& segment);

  const ArmSetup& setup() const noexcept { return setup_; }
  /// The device of a slot (present() false: none).
  const SlotDevice& device(tm_slot_kind kind) const noexcept { return setup_.device(kind); }
  const rt::ArmModel& model() const noexcept { return *setup_.model; }
  double dt_s() const noexcept { return setup_.dt_s; }
  shm::ArmId id() const noexcept { return setup_.id; }
  /// The arm is on the left side (else the right).
  bool left() const noexcept { return left_; }
  /// "left" or "right": this side's rings are cmd.<side>, fb.<side>.
  const char* side() const noexcept { return left_ ? "left" : "right"; }

  /// This cycle's checked device readings (the cycle reads and checks them before the role runs).
  tm_arm_state& arm_state() noexcept { return arm_state_; }
  tm_ft_sample& ft() noexcept { return ft_; }
  /// Joint state and raw wrist reading of this cycle. Realtime context.
  void read_measurement(rt::JointVec& q, rt::JointVec& dq,
                        rt::Vector6& F_sensor_raw) const noexcept TELEMAND_NONBLOCKING;

  /// The controller output of this cycle: the torque written to the arm and the sample's content.
  rt::ControllerOutput& out() noexcept { return out_; }
  const rt::ControllerOutput& out() const noexcept { return out_; }
  /// The state last published (events carry it).
  shm::ArmState state() const noexcept { return state_.load(std::memory_order_relaxed); }
  void set_state(shm::ArmState s) noexcept { state_.store(s, std::memory_order_relaxed); }
  /// The supervisor's word that the partner arm of this side stalled. Any thread.
  bool partner_stalled() const noexcept { return partner_stalled_.load(std::memory_order_relaxed); }
  void set_partner_stalled(bool stalled) noexcept { partner_stalled_.store(stalled, std::memory_order_relaxed); }
  /// Scratch verdict of the slot-level checks (hand, glove, tracker, ring records).
  DeviceVerdict& slot_verdict() noexcept { return slot_verdict_; }

  /// Setup: devices.call_budget_ms, the longest a device call may take (docs/safety.md "Slow calls").
  void set_call_budget(double ms) noexcept { budget_ns_ = static_cast<std::uint64_t>(ms * 1e6); }
  /// Setup: the stale rule of the slot-level stamps (glove, tracker): this many readings in a row
  /// with the same stamp_ns (devices.stale_timeout_s / period).
  void set_stale(std::uint32_t readings, double timeout_s) noexcept {
    stale_readings_ = readings;
    stale_timeout_s_ = timeout_s;
  }
  std::uint32_t stale_readings() const noexcept { return stale_readings_; }
  double stale_timeout_s() const noexcept { return stale_timeout_s_; }
  /// After a device call started at t0_ns (rt::monotonic_ns()): false with the verdict
  /// "<slot> <call> took 23.4 ms (budget 10 ms)" when it took longer than the budget. Realtime context.
  bool within_budget(DeviceSlot slot, const char* call, std::uint64_t t0_ns,
                     DeviceVerdict& v) const noexcept TELEMAND_NONBLOCKING;
  /// The event text of a device verdict: "<slot> (<instance>): <what>[: <backend's fault_reason>]",
  /// e.g. "ft_sensor (wrist): read_ft returned TM_FAULT: no datagram for 212 ms" (the reason from
  /// Backend::fault_reason into a fixed buffer; ring verdicts as they are). Realtime context.
  void device_text(const DeviceVerdict& v, char* out, std::size_t cap) const noexcept TELEMAND_NONBLOCKING;
  /// The wrist sensor's safe state is latched (the arm holds, the feedback fades out).
  bool ft_hold() const noexcept { return ft_hold_; }
  /// Invalid readings of a slot reported through report_slot since start (DeviceSlot index). Any thread.
  std::uint64_t slot_invalid(DeviceSlot s) const noexcept {
    return slot_invalid_[static_cast<std::size_t>(s)].load(std::memory_order_relaxed);
  }
  void set_ft_hold(bool on) noexcept { ft_hold_ = on; }

  /// Realtime context: one record in the event ring.
  void publish_event(std::uint64_t now_ns, shm::EventSeverity sev, std::uint32_t code, shm::ArmState from,
                     shm::ArmState to, const char* text) noexcept TELEMAND_NONBLOCKING;
  /// A slot-level invalid value (hand, glove, tracker, ring record): reported at once, then at most
  /// once a second with the count; the slot's own safe behaviour is the caller's. Realtime context.
  void report_slot(std::uint64_t now_ns, const DeviceVerdict& v) noexcept TELEMAND_NONBLOCKING;
  /// The partner's condition (fault or stall, or back): one event per change. Realtime context.
  void report_partner(std::uint64_t now_ns, bool faulted, const char* text) noexcept TELEMAND_NONBLOCKING;

 private:
  ArmSetup setup_;
  bool left_;
  tm_arm_state arm_state_{};
  tm_ft_sample ft_{};
  rt::ControllerOutput out_;
  std::atomic<shm::ArmState> state_{shm::ArmState::kIdle};
  std::atomic<bool> partner_stalled_{false};
  bool partner_reported_ = false;  // the event for the partner's current condition is out
  DeviceVerdict slot_verdict_;
  std::uint64_t budget_ns_ = 10'000'000ull;
  std::uint32_t stale_readings_ = 200;
  double stale_timeout_s_ = 0.2;
  bool ft_hold_ = false;
  std::array<std::atomic<std::uint64_t>, 6> slot_invalid_{};
  struct SlotReport {
    std::uint64_t last_ns = 0;
    std::uint32_t unreported = 0;
  };
  std::array<SlotReport, 6> slot_reports_{};  // index DeviceSlot
  shm::RingWriter<shm::Event> event_w_;
};

/// An arm's role in the cycle. The cycle calls, every healthy cycle: read(), then (unless the F/T
/// calibration commands the arm) control(), then write(); in a latched fault: write_fault_devices()
/// and write_fault_record(). Setup members may throw; the others are realtime context.
class ArmRole {
 public:
  virtual ~ArmRole() = default;

  /// Setup, optional: this side's hand map (docs/hands.md). Throws std::invalid_argument when the
  /// hand's channel count differs.
  virtual void configure_hands(const rt::HandMapConfig& c) = 0;
  /// Setup, optional, after configure_hands: tracker mode's open and closed hand poses.
  virtual void configure_tracker_hand(const rt::HandMapConfig& c, const std::vector<double>& open_rad,
                                      const std::vector<double>& closed_rad) = 0;

  /// A hot-reload set verified by the cycle: the controller ramps to it.
  virtual void set_params(const ArmParams& p) noexcept TELEMAND_NONBLOCKING = 0;
  /// The controller's torque limits and F/T calibration in use.
  virtual const rt::TorqueLimits& limits() const noexcept TELEMAND_NONBLOCKING = 0;
  virtual const rt::FtCalibration& ft_calibration() const noexcept TELEMAND_NONBLOCKING = 0;
  /// The controller starts again from q (its start fade).
  virtual void reset(const rt::JointVec& q) noexcept TELEMAND_NONBLOCKING = 0;
  /// Safe hold on shutdown.
  virtual void request_hold() noexcept TELEMAND_NONBLOCKING = 0;
  /// telemandctl ack while no fault is latched.
  virtual void acknowledge() noexcept TELEMAND_NONBLOCKING = 0;

  /// 1. This cycle's controller input: the measurement and the partner's newest record.
  virtual void read(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING = 0;
  /// The controller input's joint state and raw wrist reading (for the calibration and the sample).
  virtual const rt::JointVec& q() const noexcept TELEMAND_NONBLOCKING = 0;
  virtual const rt::JointVec& dq() const noexcept TELEMAND_NONBLOCKING = 0;
  virtual const rt::Vector6& F_sensor_raw() const noexcept TELEMAND_NONBLOCKING = 0;
  /// 2. The control law into ArmContext::out(). calibrating: the F/T calibration filled out() and
  /// the arm's controller does not run.
  virtual void control(bool calibrating) noexcept TELEMAND_NONBLOCKING = 0;
  /// 3. The role's devices (glove brakes, hand) and the record to the partner (not sent when the
  /// link emulation drops it: drop).
  virtual void write(std::uint64_t now_ns, bool drop, bool calibrating) noexcept TELEMAND_NONBLOCKING = 0;

  /// A latched fault's cycle, after the safe torque tau_safe was written: the role's devices to
  /// their safe state.
  virtual void write_fault_devices(const rt::JointVec& tau_safe) noexcept TELEMAND_NONBLOCKING = 0;
  /// A latched fault's cycle: the partner's record saying so.
  virtual void write_fault_record(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING = 0;
  /// Leaving a fault: the controller input from this cycle's (checked) measurement; the caller
  /// then resets the controller from q().
  virtual void resume() noexcept TELEMAND_NONBLOCKING = 0;
};

}  // namespace telemand::daemon
