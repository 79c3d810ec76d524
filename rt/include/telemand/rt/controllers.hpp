// The two arm controllers of the paper's section "Force Feedback Controller", as plain classes
// over plain structs: no threads, no I/O, testable on the host. One instance per arm.
//   operator: tau_o = alpha∘tau_cmd + beta·tau_f + tau_lo + tau_la + tau_no + tau_co
//   avatar:   tau_a = tau_cmd + tau_init + tau_na + tau_ca
// This is the first control loop of the end-to-end skeleton: tau_cmd, tau_f (wrist wrench only),
// the null-space and Coriolis terms, the avatar's 100 ms hold and 3 s initialisation fade. The limit
// avoidance terms, alpha/beta and the lower-arm term come with the full controllers.
// configure()/reset() are setup; update() is realtime context (noexcept, no allocation).
#pragma once

#include <array>
#include <cstdint>

#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/control_common.hpp"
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
  JointVec tau_Nm;                          // total, after limits
  std::array<JointVec, kNumTerms> terms;    // index shm::TorqueTerm
  JointVec alpha;
  double beta = 1.0;
  Eigen::Isometry3d T_common_hand = Eigen::Isometry3d::Identity();  // measured
  Eigen::Isometry3d T_common_goal = Eigen::Isometry3d::Identity();  // in use
  Vector6 V_common_hand = Vector6::Zero();  // measured hand twist
  Vector6 F_hand = Vector6::Zero();         // own wrist wrench, corrected, hand frame
  Vector6 F_feedback_hand = Vector6::Zero();  // operator: applied feedback; avatar: F_ext in hand frame
  bool fresh = false;                       // operator: feedback fresh; avatar: command fresh
  bool torque_was_nonfinite = false;
};

struct OperatorParams {
  double feedback_gain = 2.0;         // see docs/control.md: 1 + command gain for transparency
  double feedback_timeout_s = 0.1;    // older feedback is stale
  double feedback_fade_s = 0.3;       // stale: fade feedback out over this time; fresh: back in
  double hold_damping_Nms_rad = 8.0;  // safe hold: joint damping only (the human is attached)
  NullSpaceParams null_space;
  TorqueLimits limits;
  FtCalibration ft;
};

struct OperatorInput {
  std::uint64_t now_ns = 0;
  JointVec q_rad, dq_rad_s;
  Vector6 F_sensor_raw = Vector6::Zero();   // raw wrist reading, sensor frame
  bool feedback_valid = false;              // a feedback record has ever been received
  std::uint64_t feedback_rx_ns = 0;         // when the latest one arrived (local clock)
  Vector6 F_avatar_hand = Vector6::Zero();  // avatar wrist wrench, hand frame (corrected)
};

class OperatorController {
 public:
  /// Setup: the model must outlive the controller.
  void configure(const ArmModel& model, const OperatorParams& params, double dt_s);
  void reset(const JointVec& q_rad) noexcept;
  void request_hold() noexcept { hold_requested_ = true; }
  /// Realtime context.
  void update(const OperatorInput& in, ControllerOutput& out) noexcept;
  const OperatorParams& params() const noexcept { return params_; }

 private:
  const ArmModel* model_ = nullptr;
  OperatorParams params_;
  double dt_s_ = 1e-3;
  double feedback_scale_ = 0.0;  // 0..1 fade of the force feedback channel
  bool hold_requested_ = false;
  JointVec tau_prev_;
  Jacobian J_hand_, J_root_;
};

struct AvatarParams {
  Matrix6 stiffness = Matrix6::Identity();  // S: N/m (translation), Nm/rad (rotation)
  Matrix6 damping = Matrix6::Identity();    // D
  double velocity_feedforward = 1.0;        // 0: paper's D·J·dq; 1: D·(J·dq − V_goal)
  double command_timeout_s = 0.1;           // paper: hold after 100 ms without command
  double init_duration_s = 3.0;             // paper: linear fade to a new goal over about 3 s
  NullSpaceParams null_space;
  TorqueLimits limits;
  FtCalibration ft;
};

struct AvatarInput {
  std::uint64_t now_ns = 0;
  JointVec q_rad, dq_rad_s;
  Vector6 F_sensor_raw = Vector6::Zero();
  Vector6 F_ext_root = Vector6::Zero();     // arm-estimated external wrench at the hand, root frame
  bool command_valid = false;               // a command has ever been received
  std::uint64_t command_rx_ns = 0;          // arrival time of the latest command (local clock)
  Eigen::Isometry3d T_common_goal = Eigen::Isometry3d::Identity();
  Vector6 V_common_goal = Vector6::Zero();
};

class AvatarController {
 public:
  void configure(const ArmModel& model, const AvatarParams& params, double dt_s);
  void reset(const JointVec& q_rad) noexcept;
  void request_hold() noexcept { hold_requested_ = true; }
  /// Realtime context.
  void update(const AvatarInput& in, ControllerOutput& out) noexcept;
  ArmState state() const noexcept { return state_; }
  const AvatarParams& params() const noexcept { return params_; }

 private:
  void enter(ArmState s, std::uint64_t now_ns, const Eigen::Isometry3d& T_current) noexcept;
  const ArmModel* model_ = nullptr;
  AvatarParams params_;
  double dt_s_ = 1e-3;
  ArmState state_ = ArmState::kIdle;
  bool hold_requested_ = false;
  std::uint64_t state_since_ns_ = 0;
  Eigen::Isometry3d T_hold_ = Eigen::Isometry3d::Identity();       // pose held while holding
  Eigen::Isometry3d T_init_from_ = Eigen::Isometry3d::Identity();  // fade start
  JointVec tau_prev_;
  Jacobian J_root_;
};

/// Sensor-frame gravity for the load correction: R_root_sensor^T g_root.
Eigen::Vector3d gravity_in_sensor(const ArmModel& model, const Eigen::Isometry3d& T_root_hand) noexcept;

}  // namespace telemand::rt
