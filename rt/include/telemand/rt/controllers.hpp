// The two arm controllers of the paper's section "Force Feedback Controller", as plain classes
// over plain structs: no threads, no I/O, testable on the host. One instance per arm.
//   operator: tau_o = alpha∘tau_cmd + beta·tau_f + tau_lo + tau_la + tau_no + tau_co
//   avatar:   tau_a = tau_cmd + tau_init + tau_na + tau_ca
// Every term of the paper's section "Force Feedback Controller" (docs/control.md):
//   operator: tau_cmd (J_hand^T F), tau_f = J^T F_avatar + tau_diff (lower-arm contact), tau_lo and
//             alpha (hyperbolic limit avoidance), tau_la (predictive avatar model: fixed-size DLS IK
//             of the avatar arm, the same avoidance law, mapped through J_O^T (J_A^T)^+), beta (the
//             oscillation observer), tau_no (null space), tau_co (Coriolis);
//   avatar:   6-D Cartesian impedance, tau_init (3 s fade), tau_na, tau_ca, the 100 ms hold and the
//             safety stop (force, torque, velocity thresholds; acknowledgement or automatic restart).
// configure()/reset() are setup; update() and the request functions are realtime context
// (noexcept, no allocation, no lock, no syscall).
#pragma once

#include <array>
#include <cstdint>

#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/control_common.hpp"
#include "telemand/rt/ik.hpp"
#include "telemand/rt/limit_avoidance.hpp"
#include "telemand/rt/observer.hpp"
#include "telemand/rt/param_ramp.hpp"
#include "telemand/rt/passivity.hpp"
#include "telemand/shm/realtime.hpp"
#include "telemand/shm/records.hpp"

namespace telemand::rt {

using shm::ArmState;
inline constexpr int kNumTerms = static_cast<int>(shm::kNumTorqueTerms);

/// Torque limits applied to every command (value from the model, rate from the config).
struct TorqueLimits {
  JointVec tau_max_Nm;
  JointVec dtau_max_Nm_s;
};

/// Joint-space term pulling toward a preferred configuration, projected into the null space of
/// the hand Jacobian so it never moves the hand (tau_no / tau_na).
struct NullSpaceParams {
  JointVec q_null_rad;
  double stiffness_Nm_rad = 0.0;
  double damping_Nms_rad = 0.0;
  double lambda = 0.05;  // damping of the pseudo-inverse
};

/// Everything an arm controller publishes per cycle (mapped 1:1 onto shm::ArmSample).
struct ControllerOutput {
  ArmState state = ArmState::kIdle;
  JointVec tau_Nm;                        // total, after limits
  std::array<JointVec, kNumTerms> terms;  // index shm::TorqueTerm
  JointVec alpha;
  double beta = 1.0;
  Eigen::Isometry3d T_common_hand = Eigen::Isometry3d::Identity();  // measured
  Eigen::Isometry3d T_common_goal = Eigen::Isometry3d::Identity();  // in use
  Vector6 V_common_hand = Vector6::Zero();                          // measured hand twist
  Vector6 F_hand = Vector6::Zero();                                 // own wrist wrench, corrected, hand frame
  Vector6 F_feedback_hand = Vector6::Zero();  // operator: applied feedback; avatar: F_ext in hand frame
  bool fresh = false;                         // operator: feedback fresh; avatar: command fresh
  bool torque_was_nonfinite = false;
  double push_budget_scale = 1.0;  // avatar: push budget's factor on the spring wrench (1: none)
  double feedforward_gate = 1.0;   // avatar: contact gate's factor on the goal-velocity feedforward
  // Operator only (zero / defaults on the avatar):
  JointVec d_p_rad, d_v_rad_s;           // distances to the position / velocity limits
  JointVec q_model_rad, dq_model_rad_s;  // predicted avatar joints and filtered velocities
  std::uint32_t ik_iterations = 0;
  std::uint32_t ik_status = 3;  // shm ArmSample.ik_status: 3 = not run
  Eigen::Vector3d F_diff_hand = Eigen::Vector3d::Zero();
  Eigen::Vector3d observer_amplitude = Eigen::Vector3d::Zero();
  double observer_v = 0.0;
  bool avatar_stopped = false;  // the avatar arm of this side reports its safety stop
  // Avatar: latest safety stop.
  shm::StopReason stop_reason = shm::StopReason::kNone;
  // Passivity layer (passivity.hpp, docs/control.md "Passivity"), [translational, rotational]:
  // filled by the arm role after the control law; drift: the avatar's goal offset norm (m, rad).
  PortEnergies passivity[2];
  double drift[2] = {0.0, 0.0};
  /// Why the state changed in this cycle (static text or the controller's own buffer; valid until
  /// the next update()). Empty when the state did not change.
  const char* reason = "";
};

/// Predictive avatar model (paper, "Predictive Limit Avoidance"): runs on the operator side.
struct PredictiveModelParams {
  bool enabled = true;
  DlsIkParams ik;                        // fixed iteration cap: bounded time
  LimitAvoidanceParams limit_avoidance;  // the same law, on the avatar's joints (its own gains)
  double velocity_cutoff_hz = 10.0;      // low-pass of the predicted joint velocity differences
  double map_lambda = 0.05;              // damping of (J_A^T)^+ in tau_la = J_O^T (J_A^T)^+ tau_la_model
};

/// f_diff = lowpass(f_panda) - lowpass(f_sensor) of the avatar, forces only (lower-arm contact).
struct ForceDifferenceParams {
  bool enabled = true;
  double cutoff_hz = 2.0;
};

struct OperatorParams {
  double feedback_gain = 2.0;         // see docs/control.md: 1 + command gain for transparency
  double feedback_timeout_s = 0.1;    // older feedback is stale
  double feedback_fade_s = 0.3;       // stale: fade feedback out over this time; fresh: back in
  double hold_damping_Nms_rad = 8.0;  // safe hold: joint damping only (the human is attached)
  NullSpaceParams null_space;
  TorqueLimits limits;
  FtCalibration ft;
  bool limit_avoidance_enabled = true;
  LimitAvoidanceParams limit_avoidance;  // tau_lo and alpha on the operator's own joints
  PredictiveModelParams predictive;
  ObserverParams observer;  // sample_period_s is set from the cycle period
  ForceDifferenceParams force_difference;
  PassivityParams passivity;  // config `passivity:` (the operator port's PC)
};

struct OperatorInput {
  std::uint64_t now_ns = 0;
  JointVec q_rad, dq_rad_s;
  Vector6 F_sensor_raw = Vector6::Zero();       // raw wrist reading, sensor frame
  bool feedback_valid = false;                  // a feedback record has ever been received
  std::uint64_t feedback_rx_ns = 0;             // when the latest one arrived (local clock)
  Vector6 F_avatar_hand = Vector6::Zero();      // avatar wrist wrench, hand frame (corrected)
  Vector6 F_ext_avatar_hand = Vector6::Zero();  // avatar f_panda (external wrench estimate), hand frame
  bool avatar_q_valid = false;                  // q_avatar_rad holds a received avatar configuration
  JointVec q_avatar_rad;                        // latest received avatar joint positions (IK seed)
  ArmState avatar_state = ArmState::kIdle;      // latest received avatar state
  /// Force-feedback factor of the split-deployment link from measured delay and loss (beyond the
  /// paper, docs/link.md): multiplies k_f next to beta and the stale-feedback fade; clamped to
  /// [0, 1], non-finite counts as 0. 1 without a link (role both).
  double link_gain = 1.0;
  /// The passivity controller's damping wrench (docs/control.md "Passivity"), hand frame, to be
  /// felt at the hand: applied as 2 F (the operator feels half the feedback wrench, "Feedback
  /// gain"), next to k_f F_avatar and unlike it not scaled by the fade or the link gain.
  Vector6 F_passivity_hand = Vector6::Zero();
};

class OperatorController {
 public:
  /// Setup: the models must outlive the controller. avatar_model: this side's avatar arm (its own
  /// instance: the queries use scratch memory), nullptr disables the predictive model. Throws
  /// std::invalid_argument for invalid observer parameters.
  void configure(const ArmModel& model, const ArmModel* avatar_model, const OperatorParams& params, double dt_s);
  void reset(const JointVec& q_rad) noexcept TELEMAND_NONBLOCKING;
  void request_hold() noexcept TELEMAND_NONBLOCKING { hold_requested_ = true; }
  /// Realtime context.
  void update(const OperatorInput& in, ControllerOutput& out) noexcept TELEMAND_NONBLOCKING;
  const OperatorParams& params() const noexcept TELEMAND_NONBLOCKING { return params_; }
  /// Hot reload: every numeric parameter moves linearly from its value in use to `params` over
  /// ramp_s, discrete ones switch now (docs/config.md "Hot reload"). The observer settings and the
  /// filter cut-offs keep their configured values (they need a restart). Realtime context.
  void set_params(const OperatorParams& params, double ramp_s) noexcept TELEMAND_NONBLOCKING;

 private:
  void predictive_term(const OperatorInput& in, ControllerOutput& out) noexcept TELEMAND_NONBLOCKING;

  const ArmModel* model_ = nullptr;
  const ArmModel* avatar_model_ = nullptr;
  OperatorParams params_;
  ParamRamp<OperatorParams> ramp_;  // hot reload; ramp_.current() == params_
  double dt_s_ = 1e-3;
  double feedback_scale_ = 0.0;  // 0..1 fade of the force feedback channel
  bool hold_requested_ = false;
  JointVec tau_prev_;
  Jacobian J_hand_, J_root_, J_avatar_hand_;
  JointMat M_, P_, B_;  // inertia and scratch of the damping bounds
  LimitAvoidanceOutput limit_op_, limit_model_;
  OscillationObserver observer_;
  LowPass<3> lp_f_panda_, lp_f_sensor_;
  // Predictive model state.
  JointVec q_model_prev_, dq_model_;
  bool model_primed_ = false;
  double dq_model_alpha_ = 1.0;  // first-order low-pass coefficient of the velocity differences
};

/// Safety stop thresholds (paper: as the Panda's own reflexes; SPEC.md "Safety stop").
struct SafetyParams {
  bool enabled = true;
  double force_N = 80.0;            // |force| at the hand: estimated external (f_panda) or wrist sensor
  double torque_fraction = 0.9;     // |tau_ext_i| over this fraction of joint i's effort limit
  double velocity_fraction = 0.95;  // |dq_i| over this fraction of joint i's velocity limit
  double auto_restart_s = 0.0;      // > 0: acknowledge automatically after this time in the stop
  // First-order low-pass of the arm's external force and torque estimates before the thresholds
  // (the Panda's estimates are filtered too): a stiff contact's first millisecond is an impulse of
  // several times the force that follows, which must not stop the arm on every touch.
  double filter_hz = 20.0;
  // Push budget (beyond the paper): the impedance spring's wrench is scaled down whenever it would
  // command more than this fraction of the thresholds above - its force over push_budget·force_N,
  // its joint torque J^T F over push_budget·torque_fraction·effort on any joint - so that the arm's
  // own push against an obstacle (a goal driven deep into a table) never trips its reflex: the stop
  // stays for what the arm does not command (impacts, pushes from outside). 0 switches it off.
  double push_budget = 0.8;
};

struct AvatarParams {
  Matrix6 stiffness = Matrix6::Identity();  // S: N/m (translation), Nm/rad (rotation)
  Matrix6 damping = Matrix6::Identity();    // D
  double velocity_feedforward = 1.0;        // 0: paper's D·J·dq; 1: D·(J·dq − V_goal)
  // Contact gate of the goal-velocity feedforward (beyond the paper; docs/control.md "Contact
  // under delay"): in contact the feedforward would turn the operator's hand velocity, delayed by
  // the link, into contact force - a derivative coupling across the delay that makes a stiff
  // contact chatter at 30 ms each way. It fades out linearly as the contact force (the larger of
  // the wrist sensor's and the arm estimate's) rises from start to end, in kFeedforwardDropS,
  // and back in over kFeedforwardRestoreS when the contact ends. end <= start switches the gate off.
  double feedforward_fade_start_N = 3.0;
  double feedforward_fade_end_N = 8.0;
  double command_timeout_s = 0.1;  // paper: hold after 100 ms without command
  double init_duration_s = 3.0;    // paper: linear fade to a new goal over about 3 s
  NullSpaceParams null_space;
  TorqueLimits limits;
  FtCalibration ft;
  SafetyParams safety;
  PassivityParams passivity;  // config `passivity:` (the avatar port's PC)
};

struct AvatarInput {
  std::uint64_t now_ns = 0;
  JointVec q_rad, dq_rad_s;
  Vector6 F_sensor_raw = Vector6::Zero();
  Vector6 F_ext_root = Vector6::Zero();  // arm-estimated external wrench at the hand, root frame
  JointVec tau_ext_Nm;                   // arm-estimated external joint torque
  bool command_valid = false;            // a command has ever been received
  std::uint64_t command_rx_ns = 0;       // arrival time of the latest command (local clock)
  Eigen::Isometry3d T_common_goal = Eigen::Isometry3d::Identity();
  Vector6 V_common_goal = Vector6::Zero();
};

class AvatarController {
 public:
  void configure(const ArmModel& model, const AvatarParams& params, double dt_s);
  void reset(const JointVec& q_rad) noexcept TELEMAND_NONBLOCKING;
  void request_hold() noexcept TELEMAND_NONBLOCKING { hold_requested_ = true; }
  /// Acknowledges a safety stop (telemandctl ack): the next update() leaves kStopped for kHolding,
  /// then initialises when commands are fresh. No effect in other states. Realtime context.
  void acknowledge() noexcept TELEMAND_NONBLOCKING { ack_requested_ = true; }
  /// The goal's source changed (a control-mode switch into or out of tracker mode, docs/modes.md):
  /// a tracking or initialising arm goes through the initialisation fade again at the next
  /// update(), from the goal it used in its last cycle to the new goal. The old goal coasts to rest
  /// over kReinitCoastS (its velocity falls linearly to zero) and the goal velocity blends with the
  /// fade, so the goal's pose and velocity — and with them the impedance torque — stay continuous.
  /// No effect in other states (they fade on the next command anyway). Realtime context.
  void request_reinitialise() noexcept TELEMAND_NONBLOCKING { reinit_requested_ = true; }
  static constexpr double kReinitCoastS = 0.2;
  /// AvatarParams::feedforward_fade_*: the gate's factor falls 1 -> 0 in at least this time, and
  /// rises 0 -> 1 in at least kFeedforwardRestoreS.
  static constexpr double kFeedforwardDropS = 0.02;
  static constexpr double kFeedforwardRestoreS = 0.2;
  /// Realtime context.
  void update(const AvatarInput& in, ControllerOutput& out) noexcept TELEMAND_NONBLOCKING;
  ArmState state() const noexcept TELEMAND_NONBLOCKING { return state_; }
  const AvatarParams& params() const noexcept TELEMAND_NONBLOCKING { return params_; }
  /// Hot reload, as OperatorController::set_params (safety.filter_hz keeps its configured value).
  /// Realtime context.
  void set_params(const AvatarParams& params, double ramp_s) noexcept TELEMAND_NONBLOCKING;

 private:
  void enter(ArmState s, std::uint64_t now_ns, const Eigen::Isometry3d& T_current,
             const char* reason) noexcept TELEMAND_NONBLOCKING;
  bool safety_check(const AvatarInput& in, const ControllerOutput& out) noexcept TELEMAND_NONBLOCKING;
  double push_budget_scale(const Vector6& F_spring) const noexcept TELEMAND_NONBLOCKING;
  const ArmModel* model_ = nullptr;
  AvatarParams params_;
  ParamRamp<AvatarParams> ramp_;  // hot reload; ramp_.current() == params_
  double dt_s_ = 1e-3;
  ArmState state_ = ArmState::kIdle;
  bool hold_requested_ = false;
  bool ack_requested_ = false;
  bool reinit_requested_ = false;
  const char* reason_ = "";
  shm::StopReason stop_reason_ = shm::StopReason::kNone;
  char stop_text_[96] = {};
  double safety_alpha_ = 1.0;  // low-pass coefficient of the safety filter
  bool safety_primed_ = false;
  Eigen::Vector3d f_ext_filtered_ = Eigen::Vector3d::Zero();
  JointVec tau_ext_filtered_;
  std::uint64_t state_since_ns_ = 0;
  Eigen::Isometry3d T_hold_ = Eigen::Isometry3d::Identity();       // pose held while holding
  Eigen::Isometry3d T_init_from_ = Eigen::Isometry3d::Identity();  // fade start
  Eigen::Isometry3d T_goal_prev_ = Eigen::Isometry3d::Identity();  // goal in use last cycle (re-initialise)
  Vector6 V_goal_prev_ = Vector6::Zero();                          // its velocity
  Vector6 V_coast_ = Vector6::Zero();                              // re-initialise: old goal's velocity
  bool coast_ = false;                                             // this fade is a re-initialisation
  double feedforward_gate_ = 1.0;                                  // contact gate of the feedforward
  JointVec tau_prev_;
  Jacobian J_root_;
  JointMat M_, P_, B_;               // inertia and scratch of the damping bounds
  Matrix6 D_ = Matrix6::Identity();  // Cartesian damping in use (bound_cartesian_damping)
};

/// Hot reload (rt/src/controller_params.cpp): the ramp's interpolation of a whole parameter set
/// (numbers linear, booleans and integers take b) and a checksum over every field, which the arm
/// verifies on a set handed over from the reload thread. Realtime context.
void param_lerp(const OperatorParams& a, const OperatorParams& b, double s,
                OperatorParams& out) noexcept TELEMAND_NONBLOCKING;
void param_lerp(const AvatarParams& a, const AvatarParams& b, double s,
                AvatarParams& out) noexcept TELEMAND_NONBLOCKING;
std::uint64_t param_checksum(const OperatorParams& p) noexcept TELEMAND_NONBLOCKING;
std::uint64_t param_checksum(const AvatarParams& p) noexcept TELEMAND_NONBLOCKING;
/// Bytes of the fields the two functions above visit (tests: a field missing from the list).
std::size_t listed_param_bytes(const OperatorParams& p) noexcept;
std::size_t listed_param_bytes(const AvatarParams& p) noexcept;

/// Sensor-frame gravity for the load correction: R_root_sensor^T g_root.
Eigen::Vector3d gravity_in_sensor(const ArmModel& model,
                                  const Eigen::Isometry3d& T_root_hand) noexcept TELEMAND_NONBLOCKING;

}  // namespace telemand::rt
