// Joint-space point-to-point motion, used by the F/T calibration to visit its static poses: a
// minimum-jerk interpolation from the measured configuration to a goal, tracked by a joint
// impedance (stiffness and damping on the reference, plus Coriolis; gravity is compensated by the
// arm's own interface, as Franka's FCI does and the simulated arm does). Plain classes over plain
// structs; configure() is setup, everything else realtime context (noexcept, no allocation).
#pragma once

#include <cstdint>

#include "telemand/rt/arm_model.hpp"
#include "telemand/shm/realtime.hpp"

namespace telemand::rt {

/// Minimum-jerk time scaling s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 on tau in [0, 1] (zero velocity
/// and acceleration at both ends), with its first and second derivatives in tau.
struct MinJerk {
  static double s(double tau) noexcept TELEMAND_NONBLOCKING;
  static double ds(double tau) noexcept TELEMAND_NONBLOCKING;
  static double dds(double tau) noexcept TELEMAND_NONBLOCKING;
  /// Peak of ds (at tau = 1/2) and of |dds| (at tau = 1/2 -+ sqrt(3)/6).
  static constexpr double kPeakVelocity = 1.875;
  static constexpr double kPeakAcceleration = 5.773502691896258;  // 10 / sqrt(3)
};

/// Shortest duration (>= min_duration_s) for which a minimum-jerk move from q_from to q_to keeps
/// every joint's peak velocity and acceleration within dq_peak / ddq_peak. Realtime context.
double min_jerk_duration(const JointVec& q_from, const JointVec& q_to, const JointVec& dq_peak_rad_s,
                         const JointVec& ddq_peak_rad_s2, double min_duration_s) noexcept TELEMAND_NONBLOCKING;

/// One minimum-jerk move in joint space. Realtime context.
class MinJerkJointMove {
 public:
  void start(const JointVec& q_from, const JointVec& q_to, double duration_s) noexcept TELEMAND_NONBLOCKING;
  /// Reference at t_s after the start (clamped to [0, duration]: before, the start; after, the goal).
  void sample(double t_s, JointVec& q, JointVec& dq, JointVec& ddq) const noexcept TELEMAND_NONBLOCKING;
  double duration_s() const noexcept TELEMAND_NONBLOCKING { return duration_s_; }
  const JointVec& from() const noexcept TELEMAND_NONBLOCKING { return q_from_; }
  const JointVec& goal() const noexcept TELEMAND_NONBLOCKING { return q_to_; }

 private:
  JointVec q_from_, q_to_;
  double duration_s_ = 0.0;
};

struct JointMotionParams {
  JointVec stiffness_Nm_rad;             // per joint
  JointVec damping_Nms_rad;              // per joint (discrete-time stability: damping * dt < 2 * inertia)
  JointVec dq_peak_rad_s;                // peak velocity of a move, per joint
  JointVec ddq_peak_rad_s2;              // peak acceleration of a move, per joint
  JointVec tau_max_Nm;                   // torque limit per joint
  JointVec dtau_max_Nm_s;                // torque-rate limit per joint
  double min_duration_s = 1.0;           // shortest move
  double settle_s = 0.5;                 // after the move ends, wait this long ...
  double settled_velocity_rad_s = 0.01;  // ... and until every |dq| has stayed below this
  double settled_window_s = 0.1;         // ... for this long (a zero crossing is not rest)
  bool coriolis = true;                  // add C(q, dq) dq
};

/// Panda-type defaults for n joints (franka's joint impedance example gains, damping lowered on
/// the wrist for the 1 kHz loop; peaks well below the Panda's limits). Setup.
JointMotionParams default_joint_motion_params(const ArmModel& model);

/// Visits joint goals one after another with minimum-jerk moves under a joint impedance.
class JointMotionController {
 public:
  /// Setup: the model must outlive the controller; every JointVec in p has n_joints() rows.
  void configure(const ArmModel& model, const JointMotionParams& p, double dt_s);
  /// Takes over at q_now (the reference starts there, at rest) from a previous controller whose
  /// last command was tau_prev (the torque-rate limit continues from it: no jump). Realtime context.
  void reset(const JointVec& q_now, const JointVec& tau_prev, std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING;
  /// Begins a move from the current reference (continuous) to q_goal, clamped into the joint
  /// limits; the duration follows from the peaks. Realtime context.
  void move_to(const JointVec& q_goal, std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING;
  /// Torque command (gravity excluded), after torque and torque-rate limits; returns false if a
  /// non-finite value had to be replaced by the previous command. Realtime context.
  bool update(std::uint64_t now_ns, const JointVec& q, const JointVec& dq,
              JointVec& tau_Nm) noexcept TELEMAND_NONBLOCKING;
  /// The move's time is over (the reference rests at the goal).
  bool arrived(std::uint64_t now_ns) const noexcept TELEMAND_NONBLOCKING;
  /// Arrived at least settle_s ago and every |dq| below the threshold in all updates of the last
  /// settled_window_s.
  bool settled(std::uint64_t now_ns) const noexcept TELEMAND_NONBLOCKING;
  const JointVec& q_ref() const noexcept TELEMAND_NONBLOCKING { return q_ref_; }
  const JointVec& goal() const noexcept TELEMAND_NONBLOCKING { return move_.goal(); }
  double move_duration_s() const noexcept TELEMAND_NONBLOCKING { return move_.duration_s(); }
  const JointMotionParams& params() const noexcept TELEMAND_NONBLOCKING { return p_; }

 private:
  const ArmModel* model_ = nullptr;
  JointMotionParams p_;
  double dt_s_ = 1e-3;
  MinJerkJointMove move_;
  std::uint64_t move_start_ns_ = 0;
  JointVec q_ref_, dq_ref_, ddq_ref_, tau_prev_, tau_c_;
  bool slow_ = false;                // last update: every |dq| below settled_velocity_rad_s
  std::uint64_t slow_since_ns_ = 0;  // since when (valid while slow_)
};

}  // namespace telemand::rt
