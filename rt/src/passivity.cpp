#include "telemand/rt/passivity.hpp"

#include <algorithm>
#include <cmath>

namespace telemand::rt {

namespace {

// Below this quadratic·dt the exact gain is not defined (nothing flows): the target is 0.
constexpr double kTinyQuadratic = 1e-15;

}  // namespace

void receive_totals(PortEnergies& e, double remote_in_J, double remote_out_J) noexcept TELEMAND_NONBLOCKING {
  if (std::isfinite(remote_in_J) && remote_in_J > e.remote_in_J) e.remote_in_J = remote_in_J;
  if (std::isfinite(remote_out_J) && remote_out_J > e.remote_out_J) e.remote_out_J = remote_out_J;
}

double rate_limited_gain(double gain, double target, double max_gain, double step) noexcept TELEMAND_NONBLOCKING {
  const double t = std::clamp(std::isfinite(target) ? target : 0.0, 0.0, std::max(0.0, max_gain));
  return gain + std::clamp(t - gain, -step, step);
}

void observe_power(PortEnergies& e, double power_in_W, double dt_s) noexcept TELEMAND_NONBLOCKING {
  if (!std::isfinite(power_in_W)) return;
  if (power_in_W > 0.0) {
    e.in_J += power_in_W * dt_s;
  } else {
    e.out_J -= power_in_W * dt_s;
  }
}

double passivity_gain(PortEnergies& e, double predicted_out_W, double quadratic, bool enabled, double max_gain,
                      double step, double dt_s) noexcept TELEMAND_NONBLOCKING {
  double target = 0.0;
  if (enabled && std::isfinite(predicted_out_W) && std::isfinite(quadratic)) {
    const double out_W = std::max(0.0, predicted_out_W);
    const double observed = e.observed_J() - out_W * dt_s - e.baseline_J;
    if (observed < 0.0 && out_W > 0.0 && quadratic * dt_s > kTinyQuadratic) {
      // Exactly the excess, but never more than the port's whole output: damping beyond it would
      // only turn the terminal's own energy into heat (it cannot lower what already went out).
      target = std::min(-observed / (quadratic * dt_s), out_W / quadratic);
    }
  }
  e.gain = rate_limited_gain(e.gain, target, max_gain, step);
  return e.gain;
}

void PassivityLayer::configure(const PassivityParams& p, double dt_s) {
  p_ = p;
  dt_s_ = dt_s;
  parts_[0] = parts_[1] = PortEnergies{};
  drift_[0].setZero();
  drift_[1].setZero();
  F_pc_.setZero();
  F_last_.setZero();
  V_used_.setZero();
}

void PassivityLayer::set_params(const PassivityParams& p) noexcept TELEMAND_NONBLOCKING {
  if (p.enabled && !p_.enabled) {
    for (PortEnergies& e : parts_) e.baseline_J = std::min(0.0, e.observed_J());
  }
  p_ = p;
}

void PassivityLayer::receive(const double remote_in_J[2], const double remote_out_J[2]) noexcept TELEMAND_NONBLOCKING {
  for (Eigen::Index i = 0; i < 2; ++i) receive_totals(parts_[i], remote_in_J[i], remote_out_J[i]);
}

double PassivityLayer::step_of(double max_gain) const noexcept TELEMAND_NONBLOCKING {
  const double g = std::max(0.0, max_gain);
  return p_.ramp_s > 0.0 ? g * dt_s_ / p_.ramp_s : g;
}

void PassivityLayer::operator_update(const Vector6& F_felt, const Vector6& F_channel, const Vector6& V,
                                     double pc_share) noexcept TELEMAND_NONBLOCKING {
  const double max_gain[2] = {p_.damping_max_Ns_m, p_.damping_max_Nms_rad};
  const bool finite = F_felt.allFinite() && F_channel.allFinite() && V.allFinite() && std::isfinite(pc_share);
  for (Eigen::Index i = 0; i < 2; ++i) {
    PortEnergies& e = parts_[i];
    const auto v = V.segment<3>(3 * i);
    if (finite) {
      observe_power(e, -F_felt.segment<3>(3 * i).dot(v), dt_s_);  // the channel pushes the hand: out
      e.dissipated_J += -pc_share * F_pc_.segment<3>(3 * i).dot(v) * dt_s_;
    }
    const double predicted_out_W = finite ? F_channel.segment<3>(3 * i).dot(v) : 0.0;
    const double alpha = passivity_gain(e, predicted_out_W, finite ? v.squaredNorm() : 0.0, p_.enabled && finite,
                                        max_gain[i], step_of(max_gain[i]), dt_s_);
    F_pc_.segment<3>(3 * i) = finite ? Eigen::Vector3d(-alpha * v) : Eigen::Vector3d::Zero();
  }
}

Vector6 PassivityLayer::avatar_goal_twist(const Vector6& V) noexcept TELEMAND_NONBLOCKING {
  const double rate[2] = {p_.drift_rate_m_s, p_.drift_rate_rad_s};
  const double max_drift[2] = {p_.drift_max_m, p_.drift_max_rad};
  if (!V.allFinite()) {
    V_used_.setZero();
    return V_used_;
  }
  for (Eigen::Index i = 0; i < 2; ++i) {
    PortEnergies& e = parts_[i];
    const Eigen::Vector3d F = F_last_.segment<3>(3 * i);
    const Eigen::Vector3d v = V.segment<3>(3 * i);
    Eigen::Vector3d& drift = drift_[i];
    const Eigen::Vector3d dv_pc = e.gain * F;     // the PC: the goal yields to the wrench
    Eigen::Vector3d c = Eigen::Vector3d::Zero();  // the drift correction's displacement this cycle
    bool to_zero = false;
    const double d = drift.norm();
    if (d > 0.0) {
      // Drift correction toward the command, at most `rate`; with the PC on it may draw energy
      // only from the observed margin the cycle leaves (off, the offset a switch-off left returns
      // at the rate alone).
      const double step = std::max(0.0, rate[i]) * dt_s_;
      to_zero = step >= d;
      c = to_zero ? Eigen::Vector3d(-drift) : Eigen::Vector3d(-drift / d * step);
      const double draw_J = -F.dot(c);
      if (p_.enabled && draw_J > 0.0) {
        const double out_W = std::max(0.0, -F.dot(v + dv_pc));
        const double margin_J = e.observed_J() - out_W * dt_s_ - e.baseline_J;
        if (margin_J < draw_J) {
          c *= margin_J > 0.0 ? margin_J / draw_J : 0.0;
          to_zero = false;
        }
      }
    }
    Eigen::Vector3d drift_new = to_zero ? Eigen::Vector3d(dv_pc * dt_s_) : Eigen::Vector3d(drift + dv_pc * dt_s_ + c);
    const double n = drift_new.norm();
    const double bound = std::max(0.0, max_drift[i]);
    if (n > bound) drift_new *= bound / n;
    V_used_.segment<3>(3 * i) = v + (drift_new - drift) / dt_s_;
    drift = drift_new;
  }
  return V_used_;
}

void PassivityLayer::avatar_update(const Vector6& F, const Vector6& V) noexcept TELEMAND_NONBLOCKING {
  const double max_gain[2] = {p_.admittance_max_m_Ns, p_.admittance_max_rad_Nms};
  const bool finite = F.allFinite() && V.allFinite();
  for (Eigen::Index i = 0; i < 2; ++i) {
    PortEnergies& e = parts_[i];
    const auto f = F.segment<3>(3 * i);
    if (finite) {
      observe_power(e, f.dot(V_used_.segment<3>(3 * i)), dt_s_);  // the wrench resists the goal: out
      e.dissipated_J += f.dot(V_used_.segment<3>(3 * i) - V.segment<3>(3 * i)) * dt_s_;
    }
    const double predicted_out_W = finite ? -f.dot(V.segment<3>(3 * i)) : 0.0;
    passivity_gain(e, predicted_out_W, finite ? f.squaredNorm() : 0.0, p_.enabled && finite, max_gain[i],
                   step_of(max_gain[i]), dt_s_);
  }
  if (finite) F_last_ = F;
}

Eigen::Isometry3d PassivityLayer::offset_goal(const Eigen::Isometry3d& T_goal) const noexcept TELEMAND_NONBLOCKING {
  Eigen::Isometry3d T = T_goal;
  T.translation() += drift_[0];
  const double angle = drift_[1].norm();
  if (angle > 0.0) T.linear() = Eigen::AngleAxisd(angle, drift_[1] / angle).toRotationMatrix() * T_goal.linear();
  return T;
}

void PassivityLayer::avatar_idle() noexcept TELEMAND_NONBLOCKING {
  drift_[0].setZero();
  drift_[1].setZero();
  V_used_.setZero();
  for (PortEnergies& e : parts_) e.gain = 0.0;
}

}  // namespace telemand::rt
