// Time-domain passivity of the bilateral channel (docs/control.md "Passivity"): a passivity
// observer (PO) and controller (PC) per port of the position-force channel, after Ryu, Kwon &
// Hannaford (2004) with the time-delay power network of Artigas et al. (2011, 2016).
//   operator port (force out):    the channel applies the avatar wrench F to the operator's hand,
//                                 which moves with twist v; power into the channel P = -F.v;
//                                 PC of impedance type: F' = F - alpha v.
//   avatar port (velocity out):   the channel imposes the goal twist v on the avatar's impedance,
//                                 which pushes back with the measured wrench F; power into the
//                                 channel P = F.v; PC of admittance type: v' = v + beta F, whose
//                                 integral is a goal offset (drift), returned at a bounded rate
//                                 with the energy the observer allows (Coelho et al.).
// Each side integrates its port's power per direction of flow (energy_in, energy_out: running
// totals, sent to the partner in every record) and observes E_obs = E_in(partner, latest
// received) - E_out(own). Translational and rotational parts are separate ports. Pure, fixed-size
// and allocation-free: every member but configure() is realtime context.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "telemand/rt/arm_model.hpp"
#include "telemand/shm/realtime.hpp"

namespace telemand::rt {

/// Configuration `passivity:` (docs/config.md). Numeric fields are ramped by a hot reload;
/// `enabled` switches at once (the controller then acts only on excess observed after the switch).
struct PassivityParams {
  bool enabled = false;
  double damping_max_Ns_m = 40.0;       // operator PC: bound of alpha, translation
  double damping_max_Nms_rad = 2.0;     // operator PC: bound of alpha, rotation
  double admittance_max_m_Ns = 0.005;   // avatar PC: bound of beta, translation
  double admittance_max_rad_Nms = 0.1;  // avatar PC: bound of beta, rotation
  double ramp_s = 0.05;                 // alpha and beta change by at most their bound per ramp_s
  double drift_rate_m_s = 0.02;         // avatar: largest speed of the drift correction
  double drift_rate_rad_s = 0.2;
  double drift_max_m = 0.05;  // avatar: largest goal offset (the PC stops yielding there)
  double drift_max_rad = 0.35;
};

/// The running figures of one part (translational or rotational) of one port. Energies in J.
struct PortEnergies {
  double in_J = 0.0;          // entered the channel at this port (P > 0), running total
  double out_J = 0.0;         // left the channel at this port (P < 0), running total
  double remote_in_J = 0.0;   // the partner's in_J, largest received
  double remote_out_J = 0.0;  // the partner's out_J, largest received
  double dissipated_J = 0.0;  // net energy the PC (and the drift correction) took from the port
  double gain = 0.0;          // alpha (operator) or beta (avatar) in use
  double baseline_J = 0.0;    // observed energy when the PC was switched on (<= 0)
  /// remote_in_J - out_J: >= 0 while this port gave out no more than the partner put in.
  double observed_J() const noexcept TELEMAND_NONBLOCKING { return remote_in_J - out_J; }
};

/// The partner's running totals from a received record: each kept only if finite and larger
/// than the one held (a lost record leaves the older, smaller total; a late record is ignored).
void receive_totals(PortEnergies& e, double remote_in_J, double remote_out_J) noexcept TELEMAND_NONBLOCKING;

/// Moves gain toward target (clamped to [0, max_gain]) by at most step: a lowered bound is
/// approached, never jumped to.
double rate_limited_gain(double gain, double target, double max_gain, double step) noexcept TELEMAND_NONBLOCKING;

/// The observer: integrates one cycle's port power (W, > 0 into the channel) into in_J or out_J.
/// A non-finite power is skipped.
void observe_power(PortEnergies& e, double power_in_W, double dt_s) noexcept TELEMAND_NONBLOCKING;

/// The controller's gain for the next cycle: the excess E the next cycle would leave with the
/// port's output power unmodified (predicted_out_W), E = -(observed - max(0, predicted_out_W) dt -
/// baseline), is dissipated in one cycle by gain* = E / (quadratic dt) - quadratic = |v|^2 for the
/// operator's damping alpha (F' = F - alpha v), |F|^2 for the avatar's admittance beta (v' = v +
/// beta F) - but by no more than the whole output (gain* <= predicted_out_W / quadratic); 0
/// without excess, without output or when disabled. The gain moves toward min(gain*, max_gain)
/// by at most step. Sets and returns e.gain.
double passivity_gain(PortEnergies& e, double predicted_out_W, double quadratic, bool enabled, double max_gain,
                      double step, double dt_s) noexcept TELEMAND_NONBLOCKING;

/// Both parts of one side, index 0 translational, 1 rotational. The observer integrates what the
/// cycle did (after the control law); the controller's gain then applies in the next cycle.
class PassivityLayer {
 public:
  /// Setup: zero energies and offsets.
  void configure(const PassivityParams& p, double dt_s);
  /// New parameters (the hot reload's ramp hands one every cycle). Off -> on sets the baselines.
  void set_params(const PassivityParams& p) noexcept TELEMAND_NONBLOCKING;
  void receive(const double remote_in_J[2], const double remote_out_J[2]) noexcept TELEMAND_NONBLOCKING;

  /// Operator, before the control law: the PC's damping wrench for this cycle, -alpha v with the
  /// velocity of the last cycle (hand frame), to be felt at the hand.
  const Vector6& operator_damping() const noexcept TELEMAND_NONBLOCKING { return F_pc_; }
  /// Operator, after the control law: F_felt = the wrench felt at the hand this cycle (the PC's
  /// share included), F_channel = the channel's wrench as it will be felt without the PC (the
  /// prediction for the next cycle), V = the hand twist, pc_share = the factor the PC's wrench
  /// was felt with (the oscillation observer's beta); all in the hand frame.
  void operator_update(const Vector6& F_felt, const Vector6& F_channel, const Vector6& V,
                       double pc_share) noexcept TELEMAND_NONBLOCKING;

  /// Avatar, before the control law: the goal twist to use (common frame) for the command's twist
  /// V: V + beta F (F the wrench of the last cycle) plus the drift correction; moves the offset.
  Vector6 avatar_goal_twist(const Vector6& V) noexcept TELEMAND_NONBLOCKING;
  /// Avatar, after the control law: F = the measured wrist wrench (common frame, torque about the
  /// palm), V = the command's twist of this cycle (the prediction for the next).
  void avatar_update(const Vector6& F, const Vector6& V) noexcept TELEMAND_NONBLOCKING;
  /// Avatar: the goal moved by the offset (translation added, rotation vector applied on the left).
  Eigen::Isometry3d offset_goal(const Eigen::Isometry3d& T_goal) const noexcept TELEMAND_NONBLOCKING;
  /// Avatar: no port flow this cycle (not tracking a command): the offset and the gains are
  /// cleared (the controller's own fade takes the goal then).
  void avatar_idle() noexcept TELEMAND_NONBLOCKING;

  const PortEnergies& part(int i) const noexcept TELEMAND_NONBLOCKING { return parts_[i]; }
  const Eigen::Vector3d& drift(int i) const noexcept TELEMAND_NONBLOCKING { return drift_[i]; }
  const PassivityParams& params() const noexcept TELEMAND_NONBLOCKING { return p_; }

 private:
  double step_of(double max_gain) const noexcept TELEMAND_NONBLOCKING;
  PassivityParams p_;
  double dt_s_ = 1e-3;
  PortEnergies parts_[2];
  Eigen::Vector3d drift_[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Vector6 F_pc_ = Vector6::Zero();    // operator: damping wrench for the next cycle
  Vector6 F_last_ = Vector6::Zero();  // avatar: wrench of the last cycle
  Vector6 V_used_ = Vector6::Zero();  // avatar: goal twist used this cycle
};

}  // namespace telemand::rt
