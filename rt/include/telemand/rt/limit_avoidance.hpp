// Predictive limit avoidance of the operator arm (paper, "Predictive Limit Avoidance"; SPEC.md,
// tau_lo and alpha): hyperbolic torques pushing each joint away from its nearer position limit
// and against motion close to its velocity limit, and the per-joint scale alpha applied to
// tau_cmd so the F/T-driven term fades out before a limit (otherwise the sensor measures the
// avoidance torque and the arm oscillates near the limit).
//
// The same law gives tau_la_model on the avatar's joints (predictive avatar model); map it to the
// operator with map_avatar_torque_to_operator() in ik.hpp.
#pragma once

#include "telemand/rt/arm_model.hpp"
#include "telemand/shm/realtime.hpp"

namespace telemand::rt {

inline constexpr double kDegToRad = 0.017453292519943295;

struct LimitAvoidanceParams {
  double t_p_rad = 10.0 * kDegToRad;    // position threshold t_p (paper: 10 deg)
  double t_v_rad_s = 40.0 * kDegToRad;  // velocity threshold t_v (paper: 40 deg/s)
  double gamma_p_Nm_rad = 0.5;          // gamma_p: tau = gamma_p (1/d_p - 1/t_p)
  double gamma_v_Nm_rad_s = 0.5;        // gamma_v: tau = gamma_v (1/d_v - 1/t_v)
  // Distances are clamped to at least these before 1/d: at and beyond a limit (d <= 0) the
  // torque stays finite, at its largest value gamma (1/d_min - 1/t).
  double d_min_p_rad = 0.5 * kDegToRad;
  double d_min_v_rad_s = 2.0 * kDegToRad;
  double tau_max_Nm = 10.0;  // |tau_p|, |tau_v| and |tau_p + tau_v| are clamped to this
};

/// Per-joint result (rows = n_joints). d_p/d_v are the raw distances (negative beyond a limit),
/// published by the daemon.
struct LimitAvoidanceOutput {
  JointVec tau_Nm;     // tau_lo = tau_p + tau_v
  JointVec alpha;      // in [0, 1], scales tau_cmd per joint
  JointVec d_p_rad;    // distance to the nearer position limit
  JointVec d_v_rad_s;  // dq_max - |dq|
};

/// One joint's terms (exposed for tests and for single-joint use).
struct JointAvoidance {
  double tau_p_Nm = 0.0;
  double tau_v_Nm = 0.0;
  double tau_Nm = 0.0;
  double alpha = 0.0;
  double d_p_rad = 0.0;
  double d_v_rad_s = 0.0;
};

/// Limit-avoidance terms of one joint. Position torque positive near q_min, negative near q_max;
/// velocity torque opposes sign(dq). Non-finite q (dq) gives no position (velocity) torque,
/// distance 0 and alpha 0 (tau_cmd suppressed): the output is never NaN.
/// Realtime context: noexcept, allocation-free.
JointAvoidance limit_avoidance_joint(double q_rad, double dq_rad_s, double q_min_rad, double q_max_rad,
                                     double dq_max_rad_s,
                                     const LimitAvoidanceParams& params) noexcept TELEMAND_NONBLOCKING;

/// tau_lo and alpha for all joints of an arm; q and dq have limits.q_min_rad.size() rows, out is
/// resized to that (max-size vectors: no allocation). Returns false if any input was non-finite.
/// Realtime context: noexcept, allocation-free.
bool limit_avoidance(const JointLimits& limits, const JointVec& q_rad, const JointVec& dq_rad_s,
                     const LimitAvoidanceParams& params, LimitAvoidanceOutput& out) noexcept TELEMAND_NONBLOCKING;

}  // namespace telemand::rt
