// Record types carried by the shared-memory rings. These structs ARE the wire/shm layout:
// plain, trivially copyable, fixed size, little-endian x86-64, no pointers. docs/shm.md
// documents every field's byte offset; layout_fingerprint() (segment.hpp) changes whenever
// any of them changes. Keep the field tables in shm/src/layout.cpp in step (a static_assert
// there fails otherwise). Frames and units are in the field names:
//   *_common : expressed in the common frame (the side's `root_link`, see docs/config.md)
//   *_hand   : expressed in the hand (palm-centre) frame
//   p = position (m), quat = unit quaternion (w, x, y, z), F = wrench (Fx Fy Fz N, Tx Ty Tz Nm)
#pragma once

#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace telemand::shm {

inline constexpr std::uint32_t kMaxJoints = 8;         // arms with up to 8 joints (6 or 7 used)
inline constexpr std::uint32_t kGloveJoints = 20;      // 5 fingers x 4 angles
inline constexpr std::uint32_t kMaxHandChannels = 12;  // SVH uses 9, SIH 5
inline constexpr std::uint32_t kFingers = 5;

/// Arm index used in every record; fixed order, also the lockstep order.
enum class ArmId : std::uint32_t {
  kOperatorLeft = 0,
  kOperatorRight = 1,
  kAvatarLeft = 2,
  kAvatarRight = 3,
};
inline constexpr std::uint32_t kNumArms = 4;

/// Per-arm controller state (docs/control.md "State machine (avatar)"; docs/safety.md for kFault).
enum class ArmState : std::uint32_t {
  kIdle = 0,          // not started
  kInitialising = 1,  // avatar: 3 s fade to a new goal
  kTracking = 2,      // normal operation
  kHolding = 3,       // avatar: no command for 100 ms; operator: safe hold on shutdown
  kStopped = 4,       // safety stop, waiting for acknowledgement
  kFault = 5,         // device, ring or numeric fault, latched until acknowledged; torque ramps to zero
  kStalled = 6,       // DaemonStatus only: the supervisor saw the arm thread make no cycle
};

/// Index of each torque term in ArmSample::tau_terms. Operator: tau_o = alpha∘cmd
/// + beta·(feedback + diff) + limit_op + limit_avatar + null + coriolis.
/// Avatar: tau_a = cmd + init + null + coriolis.
enum TorqueTerm : std::uint32_t {
  kTermCmd = 0,          // operator: J^T F (before alpha); avatar: impedance toward the goal
  kTermFeedback = 1,     // operator: tau_f (before beta)
  kTermLimitOp = 2,      // operator: tau_lo
  kTermLimitAvatar = 3,  // operator: tau_la
  kTermNull = 4,         // tau_no / tau_na
  kTermCoriolis = 5,     // tau_co / tau_ca
  kTermInit = 6,         // avatar: tau_init
  kTermDiff = 7,         // operator: tau_diff, lower-arm contact (part of tau_f, before beta)
  kNumTorqueTerms = 8,
};

/// Why an avatar arm made a safety stop (ArmSample::stop_reason, AvatarFeedback::stop_reason).
enum class StopReason : std::uint32_t {
  kNone = 0,
  kForce = 1,     // external force at the hand (estimated or wrist sensor) over avatar.safety.force_N
  kTorque = 2,    // external joint torque over avatar.safety.torque_Nm
  kVelocity = 3,  // joint velocity over avatar.safety.velocity_fraction of its limit
};

/// Operator -> avatar, one ring per side ("cmd.left", "cmd.right"). Written by the operator
/// arm thread every cycle while it is tracking.
struct TeleopCommand {
  std::uint64_t stamp_ns;  // sender's clock (CLOCK_MONOTONIC or lockstep time), ns
  std::uint64_t seq;       // per-ring sequence, starts at 1
  std::uint32_t flags;     // bit 0: valid pose; bit 1: hand command valid; tracker mode
                           // (docs/modes.md): bit 2 goal from the tracker, bit 3 hand pose
                           // command (no glove angles), bit 4 that pose is the closed one;
                           // bit 5 operator in fault (kCmd* below)
  std::uint32_t reserved0;
  double p_common_hand[3];           // goal hand position in the common frame, m
  double quat_common_hand[4];        // goal hand orientation (w, x, y, z)
  double V_common_hand[6];           // operator hand twist (v m/s, w rad/s), common frame
  double glove_q_rad[kGloveJoints];  // operator glove joint angles (proximal..distal per finger)
  // Layout 6 (docs/control.md "Passivity"): running totals since the arm's start of the energy
  // that entered / left the bilateral channel at the operator's port, [translational, rotational], J.
  double energy_in_J[2];
  double energy_out_J[2];
};
static_assert(sizeof(TeleopCommand) == 320);

/// TeleopCommand::flags bits (docs/shm.md "TeleopCommand", docs/modes.md).
inline constexpr std::uint32_t kCmdPoseValid = 1u << 0;        // p/quat/V_common_hand hold a goal
inline constexpr std::uint32_t kCmdGloveValid = 1u << 1;       // glove_q_rad holds the glove angles
inline constexpr std::uint32_t kCmdGoalFromTracker = 1u << 2;  // tracker mode: the goal comes from the tracker
inline constexpr std::uint32_t kCmdHandPose = 1u << 3;         // tracker mode: hand pose command, no glove angles
inline constexpr std::uint32_t kCmdHandClosed = 1u << 4;       // with kCmdHandPose: the closed pose
inline constexpr std::uint32_t kCmdOperatorFault = 1u << 5;    // the operator arm is in fault (no pose)

/// Avatar -> operator, one ring per side ("fb.left", "fb.right"). Every cycle.
struct AvatarFeedback {
  std::uint64_t stamp_ns;
  std::uint64_t seq;
  std::uint32_t state;              // ArmState of the avatar arm
  std::uint32_t n_joints;           // valid entries of q_avatar_rad
  double F_hand[6];                 // avatar wrist wrench, bias/load corrected, hand frame
  double F_ext_hand[6];             // arm-estimated external wrench (f_panda), hand frame
  double q_avatar_rad[kMaxJoints];  // avatar arm joint positions
  double finger_current_mA[kMaxHandChannels];
  std::uint32_t n_hand_channels;
  std::uint32_t stop_reason;  // StopReason of the avatar arm's latest safety stop (0 none)
  // Layout 6 (docs/control.md "Passivity"): running totals since the arm's start of the energy
  // that entered / left the bilateral channel at the avatar's port, [translational, rotational], J.
  double energy_in_J[2];
  double energy_out_J[2];
};
static_assert(sizeof(AvatarFeedback) == 320);

/// Published by every arm thread every cycle ("sample.<arm>").
struct ArmSample {
  std::uint64_t stamp_ns;  // cycle time (clock of the run), ns
  std::uint64_t cycle;     // cycle counter, starts at 0
  std::uint32_t arm;       // ArmId
  std::uint32_t state;     // ArmState
  std::uint32_t n_joints;
  std::uint32_t flags;  // bit 0: command fresh (avatar) / feedback fresh (operator);
                        // bit 1 (operator): the avatar arm of this side is stopped
  double q_rad[kMaxJoints];
  double dq_rad_s[kMaxJoints];
  double tau_Nm[kMaxJoints];                         // total commanded torque sent to the arm
  double tau_terms_Nm[kNumTorqueTerms][kMaxJoints];  // each component, index TorqueTerm
  double alpha[kMaxJoints];                          // operator tau_cmd scaling (1 on avatar)
  double beta;                                       // operator feedback scaling (1 on avatar)
  double d_pos_rad[kMaxJoints];                      // distance to the nearer position limit
  double d_vel_rad_s[kMaxJoints];                    // distance to the velocity limit
  double p_common_hand[3];                           // measured hand pose, common frame
  double quat_common_hand[4];
  double p_common_goal[3];  // avatar: goal in use (after fade); operator: = measured
  double quat_common_goal[4];
  double F_hand[6];                   // own wrist wrench, corrected, hand frame
  double F_feedback_hand[6];          // operator: avatar wrench received; avatar: F_ext_hand
  double q_model_rad[kMaxJoints];     // operator: predicted avatar joints (IK of the hand pose); avatar: 0
  double dq_model_rad_s[kMaxJoints];  // operator: their low-pass filtered velocities
  double F_diff_hand[3];              // operator: f_diff = lp(f_panda) - lp(f_sensor), hand frame, N
  double observer_amplitude[3];       // operator: per-axis observer bin magnitude (x, y, z)
  double observer_v;                  // operator: observer v (norm of the three)
  std::uint32_t ik_iterations;        // operator: iterations of this cycle's IK
  std::uint32_t ik_status;            // operator: 0 converged, 1 iteration cap, 2 non-finite, 3 not run
  std::uint32_t stop_reason;          // avatar: StopReason of the latest safety stop (0 none)
  std::uint32_t reserved1;
  std::uint64_t wake_latency_ns;  // this cycle's wake-up latency (0 in lockstep)
  std::uint64_t compute_ns;       // this cycle's compute time
  std::uint64_t overruns;         // total so far
  std::uint64_t reserved0;
  // Layout 3 (docs/control.md "Contact under delay", "Push budget"); 1 on the operator arms:
  double push_budget_scale;  // avatar: factor of the impedance spring wrench (1: within budget)
  double feedforward_gate;   // avatar: factor of the goal-velocity feedforward (0 in contact)
  // Layout 6 (docs/control.md "Passivity"), each [translational, rotational], energies in J; zero
  // while the passivity layer is off (the energies are observed whether it is on or not):
  double energy_in_J[2];          // entered the channel at this arm's port (running total)
  double energy_out_J[2];         // left the channel at this arm's port (running total)
  double energy_remote_in_J[2];   // the partner's energy_in_J, latest received (largest)
  double energy_remote_out_J[2];  // the partner's energy_out_J, latest received (largest)
  double energy_observed_J[2];    // observed: energy_remote_in_J - energy_out_J (>= 0: passive)
  double energy_dissipated_J[2];  // dissipated by the passivity controller (running total)
  double passivity_damping[2];    // operator: alpha, Ns/m and Nms/rad; avatar: beta, m/(N s) and rad/(N m s)
  double drift[2];                // avatar: goal offset of the controller, m and rad; operator: 0
};
static_assert(sizeof(ArmSample) == 1520);

/// Simulation ground truth per arm ("sim.<arm>"), only published with a simulated backend.
struct SimProbe {
  std::uint64_t stamp_ns;
  std::uint32_t arm;
  std::uint32_t reserved0;
  double F_human_common[6];   // operator: wrench the virtual human applies to the handle
  double p_common_target[3];  // operator: scripted human hand position
  double quat_common_target[4];
  double F_contact_common[6];    // avatar: true total contact wrench on the hand, at the hand frame
  double F_sensor_true_hand[6];  // true wrist wrench before noise/bias/filter, hand frame
  // Layout 4: the sensor's true raw reading (tool weight included; no bias, noise or filter),
  // ft_link frame, moment about the ft_link origin (tm_sim_probe.F_sensor_true_ft); feeds the F/T
  // sensor emulator (docs/rdt.md).
  double F_sensor_true_ft[6];
};
static_assert(sizeof(SimProbe) == 264);

/// The stages of one arm cycle (docs/ARCHITECTURE.md "The cycle's stages"), the index of
/// ArmThreadStatus::stage_*_ns: wait (the timer sleep or the device wait before the cycle), read
/// (requests, device reads and checks), control (the role's input, calibration, control law,
/// torque limit), write (the role's devices and partner record, write_arm), publish (events,
/// ArmSample, SimProbe).
inline constexpr std::size_t kNumCycleStages = 5;
inline constexpr const char* kCycleStageNames[kNumCycleStages] = {"wait", "read", "control", "write", "publish"};

/// Per-arm thread figures inside DaemonStatus.
struct ArmThreadStatus {
  std::uint32_t state;       // ArmState
  std::uint32_t sched_fifo;  // 1: SCHED_FIFO in effect, 0: SCHED_OTHER (or lockstep)
  std::int32_t priority;
  std::int32_t cpu;  // -1: no affinity
  std::uint64_t cycles;
  std::uint64_t overruns;
  std::uint64_t wake_p50_ns, wake_p99_ns, wake_max_ns;
  std::uint64_t compute_p50_ns, compute_p99_ns, compute_max_ns;
  std::uint64_t deadline_misses;                // cycles whose write ended past their deadline (realtime clock only)
  std::uint64_t stage_p50_ns[kNumCycleStages];  // per stage (kCycleStageNames), since start
  std::uint64_t stage_p99_ns[kNumCycleStages];
  std::uint64_t stage_max_ns[kNumCycleStages];
};
static_assert(sizeof(ArmThreadStatus) == 208);

/// Daemon-wide status ("status"), published about 10 times a second by the daemon.
struct DaemonStatus {
  std::uint64_t stamp_ns;
  std::uint32_t clock_mode;    // 0 realtime, 1 lockstep
  std::uint32_t role;          // 0 both, 1 operator, 2 avatar
  std::uint64_t sim_time_ns;   // time of the run's clock since start
  std::uint64_t wall_time_ns;  // CLOCK_MONOTONIC since start
  double real_time_factor;     // sim_time / wall_time
  std::uint32_t arm_mask;      // bit i: arm i runs in this process
  std::uint32_t reserved0;
  ArmThreadStatus arms[kNumArms];
  char config_path[128];
  char scenario[64];
};
static_assert(sizeof(DaemonStatus) == 1072);

enum class EventSeverity : std::uint32_t { kInfo = 0, kWarning = 1, kError = 2 };

/// Events ("events"): state changes, safety stops, reloads, errors. Multi-writer ring.
struct Event {
  std::uint64_t stamp_ns;
  std::uint32_t arm;         // ArmId, or 0xFFFFFFFF for the daemon
  std::uint32_t severity;    // EventSeverity
  std::uint32_t code;        // kEvent* (shm/events.hpp)
  std::uint32_t from_state;  // ArmState for state changes
  std::uint32_t to_state;
  std::uint32_t reserved0;
  char text[96];  // NUL-terminated, reason in words
};
static_assert(sizeof(Event) == 128);

enum class RequestType : std::uint32_t {
  kNone = 0,
  kAck = 1,
  kMode = 2,
  kReload = 3,
  kCalibrateFt = 4,
  kStop = 5,
  kRecover = 6,  // telemandctl recover <arm|all>: Backend::recover of the latched slots, then ack
  kDump = 7,     // telemandctl dump: the flight recorder writes its window (docs/recording.md)
};

/// Requests from telemandctl ("requests", in the separate group-writable request segment).
struct Request {
  std::uint64_t stamp_ns;
  std::uint64_t id;    // chosen by the sender (pid << 32 | counter)
  std::uint32_t type;  // RequestType
  std::uint32_t arm;   // ArmId or 0xFFFFFFFF
  std::uint32_t sender_pid;
  std::uint32_t reserved0;
  char arg[96];  // NUL-terminated argument (e.g. mode name)
};
static_assert(sizeof(Request) == 128);

/// Link state in LinkQuality::state.
enum class LinkState : std::uint32_t { kDown = 0, kUp = 1 };

/// Receive-side figures of one topic of the split-deployment link (one side's commands or
/// feedback), nested in LinkQuality.
struct LinkRxFigures {
  std::uint64_t received;      // samples accepted (applied to the shm ring)
  std::uint64_t lost;          // sequence numbers never accepted (gaps)
  std::uint64_t out_of_order;  // dropped: older than the newest accepted (reordered)
  std::uint64_t duplicates;    // dropped: same sequence as the newest accepted
  std::uint64_t stale;         // dropped: one-way age above link.stale_ms
  std::uint64_t foreign;       // dropped: another session while the current one is alive
  std::uint64_t invalid;       // dropped: content failed validation (non-finite value, quaternion
                               // not unit, a count over its array, unknown state); also not applied,
                               // so it counts in loss_ratio
  double latency_mean_ms;      // one-way latency over the last window (clock-offset corrected)
  double latency_p50_ms;
  double latency_p99_ms;
  double latency_max_ms;
  double jitter_ms;   // RFC 3550 interarrival jitter (offset-free)
  double loss_ratio;  // (lost + stale + invalid) / (accepted + lost + stale + invalid) over the last window
  double age_ms;      // time since the last accepted sample (at stamp_ns)
  std::uint64_t window_samples;
};
static_assert(sizeof(LinkRxFigures) == 120);

/// Link quality of the split-deployment link (docs/link.md), published by the link thread about
/// 10 times a second into the ring "link" (kLinkRing, single writer; roles operator and avatar
/// only). Operator side: rx = avatar feedback, ff_gain = force-feedback gain factor per side for
/// the operator controller (multiply tau_f, next to beta). Avatar side: rx = teleop commands.
struct LinkQuality {
  std::uint64_t stamp_ns;        // CLOCK_MONOTONIC
  std::uint32_t role;            // 1 operator, 2 avatar (as DaemonStatus::role)
  std::uint32_t state;           // LinkState
  std::uint32_t flags;           // kLinkFlag*
  std::uint32_t peer_alive;      // DDS liveliness: alive remote writers of the peer's topics
  std::uint64_t session;         // this link's session id
  std::uint64_t peer_session;    // the peer's (0: none seen)
  std::int64_t clock_offset_ns;  // peer clock - own clock (valid with kLinkFlagOffsetValid)
  std::uint64_t status_rtt_ns;   // round trip of the LinkStatus ping/pong used for the offset
  double cmd_rtt_ms;             // operator: command -> feedback echo round trip, network only
  double round_trip_ms;          // delay used by the gain curve (one-way rx + the peer's one-way)
  double ff_gain[2];             // operator: force-feedback gain factor [left, right], 0..1
  double peer_rx_latency_ms;     // the peer's receive direction, from its LinkStatus
  double peer_rx_jitter_ms;
  double peer_rx_loss_ratio;
  std::uint64_t tx[2];            // samples published per side
  std::uint64_t link_downs;       // transitions up -> down
  std::uint64_t deadline_missed;  // DDS requested-deadline-missed total
  std::uint64_t liveliness_lost;  // DDS liveliness alive -> not alive transitions
  std::uint64_t last_down_ns;     // stamp of the last up -> down transition (0: never)
  LinkRxFigures rx[2];            // per side (left, right)
};
static_assert(sizeof(LinkQuality) == 400);

/// LinkQuality::flags bits (docs/shm.md "LinkQuality").
inline constexpr std::uint32_t kLinkFlagSecure = 1u << 0;       // DDS Security enabled
inline constexpr std::uint32_t kLinkFlagOffsetValid = 1u << 1;  // clock_offset_ns estimated
inline constexpr std::uint32_t kLinkFlagSideLeft = 1u << 2;     // left side bridged
inline constexpr std::uint32_t kLinkFlagSideRight = 1u << 3;    // right side bridged

/// Slots of an arm in DeviceRecord::slot, index tm_slot_kind (backend_abi.h): 0 arm, 1 ft_sensor,
/// 2 hand, 3 glove, 4 tracker.
inline constexpr std::uint32_t kNumSlots = 5;
inline constexpr std::uint32_t kDeviceText = 32;  // bytes of each DeviceRecord text, NUL included

/// Condition of one slot's device in DeviceRecord::condition (docs/shm.md "DeviceRecord").
enum class DeviceCondition : std::uint32_t {
  kAbsent = 0,    // no device in the slot (slot `none`, or the instance has none there)
  kOk = 1,        // no fault latched, no TM_DEGRADED answer or invalid reading since the last table
  kDegraded = 2,  // arm, ft_sensor: a TM_DEGRADED answer since the last table
  kFault = 3,     // arm: its fault latched; ft_sensor: the F/T hold latched; hand, glove, tracker: an
                  // invalid reading since the last table
};

/// One slot of one arm, inside DeviceTable. The texts are NUL-terminated (empty when unknown).
struct DeviceRecord {
  std::uint32_t arm;           // ArmId
  std::uint32_t slot;          // tm_slot_kind
  std::uint32_t present;       // 1: a device serves the slot
  std::uint32_t condition;     // DeviceCondition
  char instance[kDeviceText];  // backend instance (config `backends.<name>`; `backend` in the old form)
  char plugin[kDeviceText];    // the instance's plugin (tm_backend_api.name)
  char vendor[kDeviceText];    // tm_device_info, read once at start (empty: the plugin gives none)
  char model[kDeviceText];
  char serial[kDeviceText];
  char firmware[kDeviceText];
  std::uint64_t faults;           // arm, ft_sensor: latched faults since start; others: invalid readings
  std::uint64_t degraded_cycles;  // arm, ft_sensor: cycles the device answered TM_DEGRADED; others 0
};
static_assert(sizeof(DeviceRecord) == 224);

/// Every slot of every arm of the process ("devices"), published by the daemon's main thread with
/// each DaemonStatus (about 10 Hz). devices[arm * kNumSlots + slot]; arms that do not run in this
/// process have present 0 in every slot.
struct DeviceTable {
  std::uint64_t stamp_ns;  // CLOCK_MONOTONIC (as DaemonStatus::stamp_ns)
  std::uint32_t count;     // kNumArms * kNumSlots
  std::uint32_t reserved0;
  DeviceRecord devices[kNumArms * kNumSlots];
};
static_assert(sizeof(DeviceTable) == 4496);

static_assert(std::is_trivially_copyable_v<TeleopCommand> && std::is_trivially_copyable_v<AvatarFeedback> &&
              std::is_trivially_copyable_v<ArmSample> && std::is_trivially_copyable_v<SimProbe> &&
              std::is_trivially_copyable_v<Event> && std::is_trivially_copyable_v<Request> &&
              std::is_trivially_copyable_v<DaemonStatus> && std::is_trivially_copyable_v<LinkQuality> &&
              std::is_trivially_copyable_v<DeviceTable>);

const char* arm_name(ArmId id) noexcept;          // "operator_left", ...
const char* arm_state_name(ArmState s) noexcept;  // "idle", ...

}  // namespace telemand::shm
