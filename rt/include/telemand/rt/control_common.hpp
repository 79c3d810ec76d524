// Building blocks shared by the operator and avatar controllers: pose error, wrench correction
// and frame changes, torque limiting, low-pass filters. All functions here are realtime context:
// noexcept, allocation-free, no syscalls.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

#include "telemand/rt/arm_model.hpp"
#include "telemand/shm/realtime.hpp"

namespace telemand::rt {

/// Orientation error as a rotation vector: the rotation taking R_goal to R_current, in the
/// frame both are expressed in (angle in [0, pi], well-defined for any pair; near pi the axis is
/// taken from the symmetric part, so the error never flips sign erratically).
Eigen::Vector3d rotation_error(const Eigen::Matrix3d& R_current,
                               const Eigen::Matrix3d& R_goal) noexcept TELEMAND_NONBLOCKING;

/// 6D pose error [p_current - p_goal; rotation_error(R_current, R_goal)].
Vector6 pose_error(const Eigen::Isometry3d& T_current, const Eigen::Isometry3d& T_goal) noexcept TELEMAND_NONBLOCKING;

/// Linear interpolation of position and slerp of orientation, s in [0, 1].
Eigen::Isometry3d interpolate_pose(const Eigen::Isometry3d& T_from, const Eigen::Isometry3d& T_to,
                                   double s) noexcept TELEMAND_NONBLOCKING;

/// Wrist F/T calibration (paper, "Force-Torque Sensor Calibration"): bias and attached load.
struct FtCalibration {
  Eigen::Vector3d bias_force_N = Eigen::Vector3d::Zero();
  Eigen::Vector3d bias_torque_Nm = Eigen::Vector3d::Zero();
  double load_mass_kg = 0.0;
  Eigen::Vector3d load_com_sensor_m = Eigen::Vector3d::Zero();  // in the sensor frame
};

/// Removes bias and load from a raw reading (sensor frame) and moves it to the hand frame.
/// g_sensor: gravity vector in the sensor frame (m/s^2). Result: the external wrench on the tool,
/// hand frame, torque about the hand-frame origin.
Vector6 correct_wrench(const Vector6& F_sensor_raw, const FtCalibration& cal, const Eigen::Vector3d& g_sensor,
                       const Eigen::Isometry3d& T_hand_sensor) noexcept TELEMAND_NONBLOCKING;

/// Re-expresses a wrench given in frame A (torque about A's origin) in frame B, T_B_A = pose of A in B.
Vector6 transform_wrench(const Vector6& F_A, const Eigen::Isometry3d& T_B_A) noexcept TELEMAND_NONBLOCKING;

/// Per-joint clamp to |tau| <= tau_max and |dtau/dt| <= dtau_max relative to the previous command.
/// Non-finite entries are replaced by the previous command's value; returns false if any was.
bool limit_torque(JointVec& tau, const JointVec& tau_prev, const JointVec& tau_max, const JointVec& dtau_max,
                  double dt_s) noexcept TELEMAND_NONBLOCKING;

/// First-order low-pass (exact discretisation of 1/(tau s + 1)), per element.
template <int N>
class LowPass {
 public:
  using Vec = Eigen::Matrix<double, N, 1>;
  void configure(double cutoff_hz, double dt_s) noexcept TELEMAND_NONBLOCKING {
    const double a = std::exp(-2.0 * M_PI * cutoff_hz * dt_s);
    alpha_ = 1.0 - a;
  }
  void reset(const Vec& value) noexcept TELEMAND_NONBLOCKING {
    y_ = value;
    primed_ = true;
  }
  /// A non-finite sample is skipped (the output holds): one bad value must not latch the filter.
  const Vec& update(const Vec& x) noexcept TELEMAND_NONBLOCKING {
    if (!x.allFinite()) return y_;
    if (!primed_) {
      reset(x);
    } else {
      y_ += alpha_ * (x - y_);
    }
    return y_;
  }
  const Vec& value() const noexcept TELEMAND_NONBLOCKING { return y_; }

 private:
  double alpha_ = 1.0;
  Vec y_ = Vec::Zero();
  bool primed_ = false;
};

/// Null-space projection of a joint torque: (I - J^T J^{T#}) tau0, with the damped pseudo-inverse
/// J^{T#} = (J J^T + lambda^2 I)^-1 J. Keeps tau0 from producing a hand wrench.
void project_null_space(const Jacobian& J, const JointVec& tau0, double lambda,
                        JointVec& tau_null) noexcept TELEMAND_NONBLOCKING;

/// Null-space projector P = I - J^T (J J^T + lambda^2 I)^-1 J (symmetric, 0 <= P <= I).
void null_space_projector(const Jacobian& J, double lambda, JointMat& P) noexcept TELEMAND_NONBLOCKING;

/// Damping and the control period (docs/control.md "Damping and the control period"): a damper B
/// computed from the measured velocity and held for one period dt removes the share dt·lambda of
/// a mode's velocity per cycle, lambda an eigenvalue of M^-1 B (M the joint-space inertia). Over 1
/// the velocity reverses every cycle, over 2 it grows: a gain made for the Panda's wrist chatters
/// on a lighter one. The bounds below keep each damping law's share at or under `per_cycle`.
/// Realtime context.

/// Largest shares, so that an arm's damping laws together never remove more than a mode's whole
/// velocity in one cycle (no mode reverses from one cycle to the next; 2 would be unstable): the
/// main law (avatar: the Cartesian damping; operator: the safe hold) 0.9 - above the Panda's wrist
/// with the shipped gains (0.59-0.69 at the avatar start poses), so its law stays as configured - and the
/// null-space damping beside it 0.1 (Panda: 0.02-0.03).
inline constexpr double kDampingShareMax = 0.9;
inline constexpr double kNullDampingShareMax = 0.1;

/// Cartesian damping D (symmetric positive definite) limited to the arm's inertia at the hand:
/// with A = J M^-1 J^T (the inverse operational-space inertia) and D = L L^T, the eigenvalues nu_i
/// of L^T A L (= those of A D) above per_cycle/dt are lowered to it, D' = L U diag(c) U^T L^T,
/// c_i = min(1, per_cycle / (dt nu_i)): D' <= D, and dt lambda_max(M^-1 J^T D' J) <= per_cycle.
/// Returns false and leaves D_out = D when D is within the bound already (or the inputs are not
/// positive definite).
bool bound_cartesian_damping(const Matrix6& D, const Jacobian& J, const JointMat& M, double dt_s, double per_cycle,
                             Matrix6& D_out) noexcept TELEMAND_NONBLOCKING;

/// Joint damping matrix B (symmetric positive semi-definite) limited per mode: in the generalised
/// eigenbasis B v = lambda M v (v^T M v = 1) every lambda above per_cycle/dt is lowered to it,
/// B' = B - M V diag(max(0, lambda - per_cycle/dt)) V^T M. Returns false (B unchanged) when every
/// mode is within the bound.
bool bound_joint_damping(JointMat& B, const JointMat& M, double dt_s, double per_cycle) noexcept TELEMAND_NONBLOCKING;

/// Damped least-squares solution x of J^T x = tau (x = (J J^T + lambda^2 I)^-1 J tau): the wrench
/// that best explains a joint torque.
Vector6 wrench_from_torque(const Jacobian& J, const JointVec& tau, double lambda) noexcept TELEMAND_NONBLOCKING;

}  // namespace telemand::rt
