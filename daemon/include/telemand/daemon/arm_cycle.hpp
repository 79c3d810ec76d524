// One arm's 1 kHz cycle, role-neutral: read and check the arm's devices -> the role's input (the
// measurement, the partner's record) -> the control law (or the F/T calibration) -> the role's
// devices and partner record -> the arm torque -> events, ArmSample, SimProbe. Runs on the arm's own
// thread (realtime clock) or inside the lockstep loop. cycle() is realtime context.
//
// Shape: ArmCycle owns what every arm has (boundary checks, the latched fault and its torque ramp,
// hot-reload hand-over, the F/T calibration hook, events, sample and probe publishing) and calls
// its role through the ArmRole interface (arm_role.hpp): OperatorArm (operator_arm.hpp) or
// AvatarArm (avatar_arm.hpp), chosen from the arm's id. An interface rather than a template
// parameter: the runtime, the lockstep loop and the tests hold the arms of both roles in one array
// and drive them through the same cycle(); a virtual call per step costs nanoseconds in a 1 ms
// period, and each role compiles and is tested alone against the interface (tests/daemon/
// test_arm_roles.cpp). The realtime contract is written on every declaration the cycle reaches:
// noexcept TELEMAND_NONBLOCKING (shm/realtime.hpp).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "telemand/daemon/arm_role.hpp"
#include "telemand/daemon/calibration.hpp"
#include "telemand/daemon/cycle_stages.hpp"
#include "telemand/daemon/device_checks.hpp"
#include "telemand/rt/calibration_driver.hpp"
#include "telemand/rt/control_mode.hpp"
#include "telemand/rt/param_mailbox.hpp"
#include "telemand/rt/periodic.hpp"
#include "telemand/shm/realtime.hpp"
#include "telemand/shm/records.hpp"
#include "telemand/shm/segment.hpp"

namespace telemand::daemon {

class OperatorArm;
class AvatarArm;

/// Fault-injection windows of the scenario (link drops), in scenario time.
struct LinkFaults {
  struct Window {
    std::uint64_t start_ns = 0, end_ns = 0;
    bool drop_commands = false;   // operator -> avatar
    bool drop_feedback = false;   // avatar -> operator
    std::uint32_t side_mask = 3;  // bit 0 left, bit 1 right
  };
  static constexpr int kMaxWindows = 64;
  std::array<Window, kMaxWindows> windows{};
  int count = 0;
  std::uint64_t period_ns = 0;  // scenario length when looping, 0: no loop
  std::uint64_t start_ns = 0;   // run time at which the scenario started
  /// Realtime context.
  void active(std::uint64_t now_ns, std::uint32_t side_bit, bool& drop_cmd,
              bool& drop_fb) const noexcept TELEMAND_NONBLOCKING;
};

class ArmCycle {
 public:
  /// Setup: the role from setup.id (operator or avatar arm), the rings from the segment.
  ArmCycle(const ArmSetup& setup, const shm::Segment& segment);
  ~ArmCycle();
  ArmCycle(const ArmCycle&) = delete;
  ArmCycle& operator=(const ArmCycle&) = delete;

  /// The role part: exactly one of these is non-null.
  OperatorArm* operator_arm() noexcept { return operator_; }
  const OperatorArm* operator_arm() const noexcept { return operator_; }
  AvatarArm* avatar_arm() noexcept { return avatar_; }
  const AvatarArm* avatar_arm() const noexcept { return avatar_; }
  ArmRole& role() noexcept { return *role_; }

  /// Setup: initial state from the backend.
  void reset(const rt::JointVec& q_initial);
  /// Setup, after the role's controller is configured: the F/T calibration's joint motion (its
  /// torque limits are the arm controller's).
  void configure_calibration(const CalibrationConfig& c);
  /// The arm-thread side of the F/T calibration; its sequencer posts to it (docs/calibration.md).
  rt::CalibrationDriver& calibration() noexcept { return calib_; }
  /// Setup: the boundary checks of this arm's devices and the cycle gap that counts as a stall
  /// (docs/safety.md).
  void configure_devices(const DeviceLimits& limits, double stall_timeout_s);
  /// Setup, optional: this side's hand map and tracker hand poses (ArmRole).
  void configure_hands(const rt::HandMapConfig& c) { role_->configure_hands(c); }
  void configure_tracker_hand(const rt::HandMapConfig& c, const std::vector<double>& open_rad,
                              const std::vector<double>& closed_rad) {
    role_->configure_tracker_hand(c, open_rad, closed_rad);
  }

  /// Realtime context.
  void cycle(const rt::CycleInfo& info) noexcept TELEMAND_NONBLOCKING;
  /// Whether this arm's arm device clocks its cycle (backend ABI 2.1 clocks_cycle). Setup.
  bool device_clocked() const noexcept;
  /// A device-clocked arm thread's wait (rt::DeviceWaitFn): the arm device's wait_arm, which sends
  /// the reply the last cycle queued and waits for the next state. Not realtime-annotated: the
  /// cycle's one permitted blocking call, outside cycle().
  rt::DeviceWait wait_device(std::uint64_t deadline_ns, std::uint64_t& ready_ns) noexcept;

  void request_hold() noexcept { hold_requested_.store(true, std::memory_order_relaxed); }
  /// Control mode (telemandctl mode, docs/modes.md): taken by an operator arm at its next cycle
  /// (OperatorArm::request_mode); avatar arms follow the mode through the commands' flags (kCmd*),
  /// not through this. Any thread.
  void request_mode(rt::ControlMode m) noexcept;
  /// Operator arms: tracker mode is available (OperatorArm::tracker_available); false for avatars.
  bool tracker_available() const noexcept;
  /// telemandctl ack, taken at the arm's next cycle: clears a latched fault when every device of
  /// the arm is valid again (the arm re-engages through its controller's start: the avatar's
  /// initialisation fade, the operator's feedback fade and torque-rate limit); otherwise
  /// acknowledges an avatar arm's safety stop. Any thread.
  void acknowledge() noexcept { ack_requested_.store(true, std::memory_order_relaxed); }
  /// The supervisor's word that the other arm of this side made no cycle for the stall timeout
  /// (true) or cycles again (false): the arm reports it and takes its partner-fault behaviour.
  /// Any thread.
  void set_partner_stalled(bool stalled) noexcept { ctx_.set_partner_stalled(stalled); }
  /// A device, ring or numeric fault is latched (until acknowledge() or devices.fault_recover_s).
  bool fault_latched() const noexcept { return fault_latched_flag_.load(std::memory_order_relaxed); }
  /// The wrist sensor's safe state is latched: the arm holds, its force feedback fades out (until
  /// acknowledge() with a valid sensor, or devices.fault_recover_s). Any thread.
  bool ft_hold() const noexcept { return ft_hold_flag_.load(std::memory_order_relaxed); }
  /// The arm holds because another arm is in fault (devices.fault_policy side or all). Any thread.
  bool policy_hold() const noexcept { return policy_hold_flag_.load(std::memory_order_relaxed); }
  /// Bit tm_slot_kind per slot whose safe state is latched (TM_SLOT_BIT(TM_SLOT_ARM): the arm's
  /// fault; TM_SLOT_BIT(TM_SLOT_FT_SENSOR): the F/T hold): the slots telemandctl recover recovers.
  /// Any thread.
  std::uint32_t faulted_slots() const noexcept { return faulted_slots_.load(std::memory_order_relaxed); }
  /// Latched faults of each slot since start (tm_slot_kind index); hand, glove and tracker count
  /// their invalid readings. Any thread.
  std::uint64_t slot_faults(tm_slot_kind k) const noexcept {
    if (k == TM_SLOT_ARM || k == TM_SLOT_FT_SENSOR)
      return slot_fault_count_[static_cast<std::size_t>(k)].load(std::memory_order_relaxed);
    return ctx_.slot_invalid(static_cast<DeviceSlot>(k));
  }
  const ArmSetup& setup() const noexcept { return ctx_.setup(); }
  /// Cycles in which the device of slot k (arm or ft_sensor; 0 for the others) answered TM_DEGRADED.
  /// Any thread.
  std::uint64_t slot_degraded(tm_slot_kind k) const noexcept {
    if (k != TM_SLOT_ARM && k != TM_SLOT_FT_SENSOR) return 0;
    return slot_degraded_count_[static_cast<std::size_t>(k)].load(std::memory_order_relaxed);
  }
  /// Cycles in which a device answered TM_DEGRADED.
  std::uint64_t degraded_cycles() const noexcept { return degraded_cycles_.load(std::memory_order_relaxed); }
  bool is_operator() const noexcept { return operator_ != nullptr; }
  shm::ArmId id() const noexcept { return ctx_.id(); }
  shm::ArmState state() const noexcept { return ctx_.state(); }
  bool faulted() const noexcept { return faulted_.load(std::memory_order_relaxed); }
  std::uint64_t cycles() const noexcept { return cycle_count_; }
  /// Hot reload (not realtime; one producer at a time): the set is taken whole at the start of the
  /// next cycle and the controller ramps to it. Wait-free for the arm thread (rt::ParamMailbox).
  void post_params(const ArmParams& p) { params_box_.post(p); }
  /// Generation of the set in use, sets taken, and sets refused for a checksum mismatch (a torn
  /// or corrupted hand-over; never expected). Any thread.
  std::uint64_t params_generation() const noexcept { return params_generation_.load(std::memory_order_relaxed); }
  std::uint64_t params_taken() const noexcept { return params_taken_.load(std::memory_order_relaxed); }
  std::uint64_t params_refused() const noexcept { return params_refused_.load(std::memory_order_relaxed); }
  /// Setup: the end-effector load the arm device compensates at start (tm_arm_desc.load). A
  /// parameter set whose F/T load (mass, CoM) differs goes to the device by set_load (ABI 2.0;
  /// a calibration reaches the arm's gravity compensation so).
  void set_device_load(double mass_kg, const Eigen::Vector3d& com_ft_m) noexcept;
  /// set_load calls made and refused by the device (any thread).
  std::uint64_t loads_sent() const noexcept { return loads_sent_.load(std::memory_order_relaxed); }
  std::uint64_t loads_refused() const noexcept { return loads_refused_.load(std::memory_order_relaxed); }
  /// Overruns as counted by whoever runs the cycle (set by the runtime before publishing).
  void set_overrun_source(const rt::CycleStats* stats) noexcept { stats_ = stats; }
  /// Where the cycles' time went: per-stage histograms and deadline misses (cycle_stages.hpp).
  /// Readable from any thread.
  const CycleStages& stages() const noexcept { return stages_; }
  /// Setup: check each cycle against its deadline (the realtime clock; off in lockstep).
  void set_deadline_check(bool on) noexcept { stages_.set_deadline_check(on); }

 private:
  /// Hot reload, ack and hold requests of other threads, taken at the cycle boundary.
  bool take_requests() noexcept TELEMAND_NONBLOCKING;
  /// Reads and checks the arm and its F/T sensor (docs/safety.md); a bad value or a stall latches
  /// the fault. Returns whether every device is valid.
  bool read_devices(std::uint64_t now_ns, bool device_timeout) noexcept TELEMAND_NONBLOCKING;
  /// The F/T calibration's share of the cycle: kActive fills out() (the arm controller must not
  /// run), kReleased restarts the arm controller from q.
  rt::CalibrationDriver::Cycle cycle_calibration(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING;
  /// The controller restarts from the role's q (and holds again after a hold request).
  void restart() noexcept TELEMAND_NONBLOCKING;
  void write_arm(std::uint64_t now_ns, const rt::JointVec& tau_Nm) noexcept TELEMAND_NONBLOCKING;
  /// State changes, safety stops, non-finite torque and the avatar's stop, as events.
  void report_transitions(std::uint64_t now_ns, shm::ArmState prev_state) noexcept TELEMAND_NONBLOCKING;
  /// The ArmSample of this cycle from out() and the controller input in use.
  void publish_sample(std::uint64_t now_ns, const rt::CycleInfo& info,
                      std::uint64_t t_start_ns) noexcept TELEMAND_NONBLOCKING;
  /// The simulation's ground truth of this cycle (when the backend has a probe and the segment its ring).
  void publish_probe(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING;
  // Faults (docs/safety.md).
  void enter_fault(std::uint32_t code, const char* text) noexcept TELEMAND_NONBLOCKING;
  void cycle_fault(std::uint64_t now_ns, shm::ArmState prev_state, bool healthy, bool ack, const rt::CycleInfo& info,
                   std::uint64_t t_start_ns) noexcept TELEMAND_NONBLOCKING;
  void leave_fault(std::uint64_t now_ns, const char* how) noexcept TELEMAND_NONBLOCKING;
  // The F/T sensor's safe state and the policy hold (docs/safety.md "Safe state per slot").
  void enter_ft_hold(std::uint32_t code, const char* text) noexcept TELEMAND_NONBLOCKING;
  void cycle_ft_hold(std::uint64_t now_ns, shm::ArmState prev_state, bool ack) noexcept TELEMAND_NONBLOCKING;
  void leave_ft_hold(std::uint64_t now_ns, const char* how) noexcept TELEMAND_NONBLOCKING;
  void update_policy(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING;
  void set_faulted_slot(tm_slot_kind k, bool on) noexcept TELEMAND_NONBLOCKING;
  void report_degraded(std::uint64_t now_ns, tm_status arm_status, tm_status ft_status) noexcept TELEMAND_NONBLOCKING;
  /// After the write: a deadline miss is counted and, rate-limited, reported (kEventDeadlineMiss).
  void report_deadline(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING;

  ArmContext ctx_;
  std::unique_ptr<ArmRole> role_;
  OperatorArm* operator_ = nullptr;
  AvatarArm* avatar_ = nullptr;
  std::uint32_t side_bit_;
  rt::ParamMailbox<ArmParams> params_box_;
  std::atomic<std::uint64_t> params_generation_{0}, params_taken_{0}, params_refused_{0};
  std::atomic<std::uint64_t> loads_sent_{0}, loads_refused_{0};
  tm_load device_load_{};  // the load the arm device compensates (arm thread after setup)
  void update_device_load(const rt::FtCalibration& ft) noexcept TELEMAND_NONBLOCKING;
  std::atomic<bool> hold_requested_{false};
  std::atomic<bool> ack_requested_{false};
  bool hold_applied_ = false;
  bool avatar_stop_reported_ = false;
  std::atomic<bool> faulted_{false};
  bool nonfinite_reported_ = false;
  const rt::CycleStats* stats_ = nullptr;
  std::uint64_t cycle_count_ = 0;
  CycleStages stages_;

  // Boundary checks and latched faults (docs/safety.md).
  DeviceChecker checks_;
  DeviceVerdict verdict_;
  bool has_ft_ = false;
  bool fault_latched_ = false, fault_report_pending_ = false;
  std::atomic<bool> fault_latched_flag_{false};
  std::uint32_t fault_code_ = 0;
  char fault_text_[96] = {};
  std::uint64_t fault_healthy_since_ns_ = 0;
  bool ft_ok_ = true;  // this cycle's wrist reading passed its checks
  bool ft_hold_ = false, ft_report_pending_ = false;
  std::atomic<bool> ft_hold_flag_{false};
  std::uint32_t ft_code_ = 0;
  char ft_text_[96] = {};
  std::uint64_t ft_healthy_since_ns_ = 0;
  tm_ft_sample ft_good_{};  // the last reading that passed (the controller's input while held)
  bool policy_hold_ = false;
  std::atomic<bool> policy_hold_flag_{false};
  char hold_reason_[96] = {};  // the state change's text while an F/T or policy hold holds
  std::atomic<std::uint32_t> faulted_slots_{0};
  std::array<std::atomic<std::uint64_t>, TM_SLOT_COUNT> slot_fault_count_{};
  std::uint64_t stall_timeout_ns_ = 200'000'000ull;
  std::uint64_t watchdog_ns_ = 10'000'000ull;  // devices.clock_watchdog_ms (device-clocked arms)
  std::uint64_t prev_cycle_ns_ = 0;
  rt::JointVec tau_sent_, tau_safe_;  // the torque written last cycle; the fault ramp's
  std::atomic<std::uint64_t> degraded_cycles_{0};
  std::array<std::atomic<std::uint64_t>, 2> slot_degraded_count_{};  // arm, ft_sensor
  std::uint64_t degraded_report_ns_ = 0, degraded_unreported_ = 0;

  // The F/T calibration (docs/calibration.md).
  rt::CalibrationDriver calib_;
  rt::JointVec tau_cal_;
  rt::Jacobian J_cal_;

  // Rings and records.
  tm_sim_probe probe_{};
  shm::RingWriter<shm::ArmSample> sample_w_;
  shm::RingWriter<shm::SimProbe> probe_w_;
  bool has_probe_ring_ = false;
  shm::ArmSample sample_{};
};

}  // namespace telemand::daemon
