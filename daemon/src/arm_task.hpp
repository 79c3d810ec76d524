// One arm's 1 kHz cycle: read the backend, run the controller, exchange TeleopCommand /
// AvatarFeedback through the shm rings, publish the ArmSample. Runs on the arm's own thread
// (realtime clock) or inside the lockstep loop. cycle() is realtime context.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "telemand/link/link_quality.hpp"
#include "telemand/daemon/calibration.hpp"
#include "telemand/daemon/device_checks.hpp"
#include "telemand/plugins/loader.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/control_mode.hpp"
#include "telemand/rt/controllers.hpp"
#include "telemand/rt/param_mailbox.hpp"
#include "telemand/rt/hand_control.hpp"
#include "telemand/rt/periodic.hpp"
#include "telemand/rt/tracker_clutch.hpp"
#include "telemand/shm/records.hpp"
#include "telemand/shm/segment.hpp"

namespace telemand::daemon {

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
  void active(std::uint64_t now_ns, std::uint32_t side_bit, bool& drop_cmd, bool& drop_fb) const noexcept;
};

/// Tracking error distribution (avatar arms): 10 µm buckets up to 200 mm, exact mean and max.
struct ErrorStats {
  static constexpr int kBuckets = 20000;
  static constexpr double kBucketMm = 0.01;
  std::array<std::uint32_t, kBuckets + 1> counts{};
  std::uint64_t n = 0;
  double sum_mm = 0.0, max_mm = 0.0;
  void record(double mm) noexcept;
  double quantile_mm(double q) const noexcept;
  double mean_mm() const noexcept { return n ? sum_mm / static_cast<double>(n) : 0.0; }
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
std::uint64_t arm_params_checksum(const ArmParams& p) noexcept;

class ArmTask {
 public:
  struct Setup {
    shm::ArmId id;
    std::uint32_t backend_index = 0;
    plugins::Backend* backend = nullptr;
    const rt::ArmModel* model = nullptr;
    const LinkFaults* faults = nullptr;
    double dt_s = 1e-3;
    /// Operator arms: this side's avatar arm model (an instance of its own, for the predictive
    /// model; nullptr disables it).
    const rt::ArmModel* avatar_model = nullptr;
    /// Link emulation in the single process (config `emulation`): commands reach the avatar
    /// (feedback reaches the operator) this much later. At most kMaxDelayNs.
    std::uint64_t command_delay_ns = 0;
    std::uint64_t feedback_delay_ns = 0;
  };
  static constexpr std::uint64_t kMaxDelayNs = 1'000'000'000ull;
  ArmTask(const Setup& setup, const shm::Segment& segment);
  void configure_operator(const rt::OperatorParams& p);
  void configure_avatar(const rt::AvatarParams& p);
  /// Setup: initial state from the backend.
  void reset(const rt::JointVec& q_initial);
  /// Setup, after configure_operator/avatar: the F/T calibration's joint motion (its torque limits
  /// are the arm controller's).
  void configure_calibration(const CalibrationConfig& c);
  /// The arm-thread side of the F/T calibration; its sequencer posts to it (docs/calibration.md).
  CalibrationDriver& calibration() noexcept { return calib_; }
  /// Setup, optional: this side's hand map (docs/hands.md). Avatar arms with a hand device map the
  /// operator's glove onto it and report its currents; operator arms with a glove switch its brakes
  /// from those currents. Throws std::invalid_argument when the hand's channel count differs.
  void configure_hands(const rt::HandMapConfig& c);
  /// Setup, optional, after configure_hands (avatar arms with a hand): tracker mode's open and
  /// closed hand poses (c.n_channels values each, docs/modes.md); the hand moves to them at the
  /// channels' rate limits. Throws std::invalid_argument for a wrong count.
  void configure_tracker_hand(const rt::HandMapConfig& c, const std::vector<double>& open_rad,
                              const std::vector<double>& closed_rad);
  /// Operator arms: the backend has this side's tracker (TM_SLOT_TRACKER) and the predictive model's
  /// avatar arm model (the clutch needs the avatar hand pose): tracker mode is available.
  bool tracker_available() const noexcept { return has_tracker_ && setup_.avatar_model != nullptr; }

  /// Realtime context.
  void cycle(const rt::CycleInfo& info) noexcept;

  void request_hold() noexcept { hold_requested_.store(true, std::memory_order_relaxed); }
  /// Control mode (telemandctl mode, docs/modes.md): taken at the operator arm's next cycle, where
  /// the force feedback (feedback term and tau_diff) ramps over kModeFadeS and the glove brakes are
  /// allowed in exo-ff only; in tracker mode the goal comes from the tracker and the clutch, and the
  /// operator arm's torque blends over kModeFadeS to a joint-damping hold. Avatar arms follow the
  /// mode through the commands' flags (kCmd*), not through this. Any thread.
  void request_mode(rt::ControlMode m) noexcept { mode_request_.store(static_cast<std::uint32_t>(m), std::memory_order_relaxed); }
  rt::ControlMode mode() const noexcept { return static_cast<rt::ControlMode>(mode_request_.load(std::memory_order_relaxed)); }
  static constexpr double kModeFadeS = 0.5;
  /// Tracker mode's operator hold: joint velocities decay with this time constant.
  static constexpr double kTrackerHoldTimeS = 0.1;
  /// Setup: the boundary checks of this arm's devices and the cycle gap that counts as a stall
  /// (docs/safety.md).
  void configure_devices(const DeviceLimits& limits, double stall_timeout_s);
  /// telemandctl ack, taken at the arm's next cycle: clears a latched fault when every device of
  /// the arm is valid again (the arm re-engages through its controller's start: the avatar's
  /// initialisation fade, the operator's feedback fade and torque-rate limit); otherwise
  /// acknowledges an avatar arm's safety stop. Any thread.
  void acknowledge() noexcept { ack_requested_.store(true, std::memory_order_relaxed); }
  /// The supervisor's word that the other arm of this side made no cycle for the stall timeout
  /// (true) or cycles again (false): the arm reports it and takes its partner-fault behaviour.
  /// Any thread.
  void set_partner_stalled(bool stalled) noexcept { partner_stalled_.store(stalled, std::memory_order_relaxed); }
  /// A device, ring or numeric fault is latched (until acknowledge() or devices.fault_recover_s).
  bool fault_latched() const noexcept { return fault_latched_flag_.load(std::memory_order_relaxed); }
  /// Cycles in which a device answered TM_DEGRADED.
  std::uint64_t degraded_cycles() const noexcept { return degraded_cycles_.load(std::memory_order_relaxed); }
  bool is_operator() const noexcept { return is_operator_; }
  shm::ArmId id() const noexcept { return setup_.id; }
  shm::ArmState state() const noexcept { return state_.load(std::memory_order_relaxed); }
  bool faulted() const noexcept { return faulted_.load(std::memory_order_relaxed); }
  const ErrorStats& tracking_error() const noexcept { return tracking_error_; }
  std::uint64_t cycles() const noexcept { return cycle_count_; }
  /// Hot reload (not realtime; one producer at a time): the set is taken whole at the start of the
  /// next cycle and the controller ramps to it. Wait-free for the arm thread (rt::ParamMailbox).
  void post_params(const ArmParams& p) { params_box_.post(p); }
  /// Generation of the set in use, sets taken, and sets refused for a checksum mismatch (a torn
  /// or corrupted hand-over; never expected). Any thread.
  std::uint64_t params_generation() const noexcept { return params_generation_.load(std::memory_order_relaxed); }
  std::uint64_t params_taken() const noexcept { return params_taken_.load(std::memory_order_relaxed); }
  std::uint64_t params_refused() const noexcept { return params_refused_.load(std::memory_order_relaxed); }
  /// The controller's parameters in use (the thread running cycle() only, or while it is stopped).
  const rt::OperatorParams& operator_params() const noexcept { return op_.params(); }
  const rt::AvatarParams& avatar_params() const noexcept { return av_.params(); }
  /// Overruns as counted by whoever runs the cycle (set by the runtime before publishing).
  void set_overrun_source(const rt::CycleStats* stats) noexcept { stats_ = stats; }

 private:
  void publish_event(std::uint64_t now_ns, shm::EventSeverity sev, std::uint32_t code, shm::ArmState from,
                     shm::ArmState to, const char* text) noexcept;
  /// The ArmSample of this cycle from out_ and the controller input in use.
  void publish_sample(std::uint64_t now_ns, const rt::CycleInfo& info, std::uint64_t t_start_ns) noexcept;
  /// The simulation's ground truth of this cycle (when the backend has a probe and the segment its ring).
  void publish_probe(std::uint64_t now_ns) noexcept;
  // Faults (docs/safety.md). Realtime context.
  void enter_fault(std::uint32_t code, const char* text) noexcept;
  void cycle_fault(std::uint64_t now_ns, shm::ArmState prev_state, bool healthy, bool ack, const rt::CycleInfo& info,
                   std::uint64_t t_start_ns) noexcept;
  void leave_fault(std::uint64_t now_ns, const char* how) noexcept;
  /// A slot-level invalid value (hand, glove, tracker, ring record): reported at once, then at most
  /// once a second with the count; the slot's own safe behaviour is the caller's.
  void report_slot(std::uint64_t now_ns, const DeviceVerdict& v) noexcept;
  void report_degraded(std::uint64_t now_ns, tm_status arm_status, tm_status ft_status) noexcept;
  void report_partner(std::uint64_t now_ns, bool faulted, const char* text) noexcept;
  /// Joint state and raw wrist reading of this cycle from the backend buffers.
  void read_measurement(rt::JointVec& q, rt::JointVec& dq, rt::Vector6& F_sensor_raw) const noexcept;
  void cycle_operator(std::uint64_t now_ns, bool drop_cmd) noexcept;
  /// Operator arms of a split deployment: the link's force-feedback factor from the "link" ring,
  /// slewed between records. Realtime context.
  void update_link_gain() noexcept;
  void cycle_avatar(std::uint64_t now_ns, bool drop_fb) noexcept;
  /// The F/T calibration's share of the cycle: kActive fills out_ (the arm controller must not run),
  /// kReleased restarts the arm controller from q. Realtime context.
  CalibrationDriver::Cycle cycle_calibration(std::uint64_t now_ns, const rt::JointVec& q, const rt::JointVec& dq,
                                             const rt::Vector6& F_sensor_raw) noexcept;

  Setup setup_;
  bool is_operator_;
  std::uint32_t side_bit_;
  rt::OperatorController op_;
  rt::AvatarController av_;
  rt::ControllerOutput out_;
  rt::ParamMailbox<ArmParams> params_box_;
  std::atomic<std::uint64_t> params_generation_{0}, params_taken_{0}, params_refused_{0};
  std::atomic<bool> hold_requested_{false};
  std::atomic<bool> ack_requested_{false};
  bool avatar_stop_reported_ = false;
  bool hold_applied_ = false;
  std::atomic<shm::ArmState> state_{shm::ArmState::kIdle};
  std::atomic<bool> faulted_{false};
  bool nonfinite_reported_ = false;
  const rt::CycleStats* stats_ = nullptr;

  // Boundary checks and latched faults (docs/safety.md).
  DeviceChecker checks_;
  DeviceVerdict verdict_, slot_verdict_;
  bool has_ft_ = false;
  bool fault_latched_ = false, fault_report_pending_ = false;
  std::atomic<bool> fault_latched_flag_{false};
  std::uint32_t fault_code_ = 0;
  char fault_text_[96] = {};
  std::uint64_t fault_healthy_since_ns_ = 0;
  std::uint64_t stall_timeout_ns_ = 200'000'000ull;
  std::uint64_t prev_cycle_ns_ = 0;
  rt::JointVec tau_sent_, tau_safe_;  // the torque written last cycle; the fault ramp's
  struct SlotReport {
    std::uint64_t last_ns = 0;
    std::uint32_t unreported = 0;
  };
  std::array<SlotReport, 6> slot_reports_{};  // index DeviceSlot
  std::atomic<std::uint64_t> degraded_cycles_{0};
  std::uint64_t degraded_report_ns_ = 0, degraded_unreported_ = 0;
  std::atomic<bool> partner_stalled_{false};
  bool partner_faulted_ = false;     // the partner's last record said fault (or it stalled)
  bool partner_reported_ = false;    // the event for the partner's current condition is out
  bool glove_ok_ = true;             // operator: this cycle's glove reading passed its check

  // Per-cycle inputs (preallocated).
  tm_arm_state arm_state_{};
  tm_ft_sample ft_{};
  tm_glove_state glove_{};
  tm_sim_probe probe_{};
  bool has_glove_ = false;
  rt::OperatorInput op_in_;
  rt::AvatarInput av_in_;

  // Rings.
  shm::RingWriter<shm::ArmSample> sample_w_;
  shm::RingWriter<shm::SimProbe> probe_w_;
  shm::RingWriter<shm::Event> event_w_;
  shm::RingWriter<shm::TeleopCommand> cmd_w_;
  shm::RingReader<shm::TeleopCommand> cmd_r_;
  shm::RingWriter<shm::AvatarFeedback> fb_w_;
  shm::RingReader<shm::AvatarFeedback> fb_r_;
  bool has_probe_ring_ = false;
  // The link's force-feedback factor (operator arms, segment with a "link" ring; docs/link.md).
  bool has_link_ring_ = false;
  shm::RingReader<LinkQuality> link_r_;
  LinkQuality link_q_{};
  std::uint64_t link_stamp_ns_ = 0;  // stamp of the newest record taken
  double link_gain_ = 1.0, link_gain_target_ = 1.0, link_gain_step_ = 0.0;  // step: per cycle
  std::uint64_t last_rx_seq_ = 0;
  std::uint64_t tx_seq_ = 0;
  shm::TeleopCommand cmd_{};
  shm::AvatarFeedback fb_{};
  shm::ArmSample sample_{};

  std::uint64_t cycle_count_ = 0;
  ErrorStats tracking_error_;

  CalibrationDriver calib_;
  rt::JointVec tau_cal_;
  rt::Jacobian J_cal_;

  // Hand control (paper "Hand Control", docs/hands.md): avatar glove->hand map, operator brakes.
  void cycle_hand_avatar(bool command_fresh, bool allow_motion) noexcept;
  /// Reads the hand into hand_ (hand_state_valid_) and, the first time, starts the glove map's
  /// rate limit at the measured fingers. Realtime context.
  bool read_hand_state() noexcept;
  void cycle_glove_operator(bool feedback_fresh) noexcept;
  bool hands_on_ = false;         // configure_hands() found the device of this arm
  bool hand_primed_ = false;      // avatar: the map's rate limit starts from a measured hand state
  bool hand_state_valid_ = false;
  std::uint32_t fb_stale_cycles_ = 0;
  int hand_channels_ = 0;
  std::atomic<std::uint32_t> mode_request_{0};  // rt::ControlMode
  rt::FeedbackGate feedback_gate_;
  rt::HandMapper hand_map_;
  rt::BrakeSwitch brakes_;
  tm_hand_state hand_{};
  tm_hand_command hand_cmd_{};
  tm_glove_command glove_cmd_{};

  // Tracker mode (docs/modes.md). Operator: the tracker device, the clutch, the hold blend.
  void cycle_tracker_operator(rt::ControlMode mode) noexcept;
  void cycle_hand_pose_avatar(bool allow_motion) noexcept;
  bool has_tracker_ = false;
  tm_tracker_state tracker_{};
  rt::TrackerClutch clutch_;
  double hold_blend_ = 0.0;  // 0: the exoskeleton controller's torque, 1: damping hold (tracker mode)
  Eigen::Isometry3d T_avatar_hand_ = Eigen::Isometry3d::Identity();  // FK of the received avatar joints
  bool avatar_hand_known_ = false;
  bool clutch_armed_ = false;  // the clutch was reset to the avatar hand since entering tracker mode
  rt::JointMat M_hold_;                    // operator tracker hold: inertia matrix
  rt::JointVec tau_hold_, tau_sent_prev_;  // hold torque; the torque sent last cycle (rate limit)
  // Avatar: the goal source of the latest command, tracker mode's hand poses.
  bool cmd_source_known_ = false, goal_from_tracker_ = false;
  bool hand_pose_mode_ = false, hand_pose_closed_ = false, hand_pose_primed_ = false;
  bool tracker_poses_ = false;
  rt::HandVec pose_open_rad_ = rt::HandVec::Zero(), pose_closed_rad_ = rt::HandVec::Zero();
  rt::HandVec pose_rate_rad_s_ = rt::HandVec::Zero(), pose_cmd_rad_ = rt::HandVec::Zero();

  /// Fixed-capacity FIFO of received records for the link emulation delay (allocated at setup).
  template <class Record>
  struct DelayLine {
    std::vector<Record> slots;
    std::size_t head = 0, size = 0;
    void reserve(std::uint64_t delay_ns, std::uint64_t period_ns);
    /// Realtime context: appends (dropping the oldest when full).
    void push(const Record& r) noexcept;
    /// Realtime context: the newest record with stamp_ns + delay_ns <= now_ns, if any (older ones
    /// are discarded).
    bool pop_due(std::uint64_t now_ns, std::uint64_t delay_ns, Record& out) noexcept;
  };
  DelayLine<shm::TeleopCommand> cmd_delay_;
  DelayLine<shm::AvatarFeedback> fb_delay_;
};

struct ArmConfig;
struct DaemonConfig;

/// Setup helpers shared by the runtime and the tests that drive arm tasks directly.
/// The descriptor's strings point into `a`.
tm_arm_desc arm_desc(const ArmConfig& a, int n_joints);
/// Controller parameters of one arm from the configuration: the section's gains with the arm's
/// limits (model effort, configured rate), F/T calibration (a.ft as given) and null space.
rt::OperatorParams operator_params_for(const DaemonConfig& cfg, const ArmConfig& a, const rt::ArmModel& m);
rt::AvatarParams avatar_params_for(const DaemonConfig& cfg, const ArmConfig& a, const rt::ArmModel& m);
/// Controller parameters of one arm from the configuration (limits, F/T calibration, null space),
/// then reset to q_initial.
void configure_arm_task(ArmTask& task, const DaemonConfig& cfg, const ArmConfig& a, const rt::ArmModel& m);
/// Load beyond the sensor from the URDF (mass, centre of mass in the ft_link frame).
void tool_load_from_urdf(const std::string& urdf, const std::string& ft_link, rt::FtCalibration& ft);

}  // namespace telemand::daemon
