// Limit avoidance (paper, "Predictive Limit Avoidance", equations for tau_lo and alpha).
#include "telemand/rt/limit_avoidance.hpp"

#include <algorithm>
#include <cmath>

namespace telemand::rt {

namespace {

// gamma (1/d - 1/t) for d < t, else 0; d clamped to d_min so it stays finite at/beyond the limit.
double hyperbolic(double d, double t, double d_min, double gamma, double tau_max) noexcept {
  if (!(d < t)) {
    return 0.0;
  }
  const double d_eff = std::max(d, std::max(d_min, 1e-12));
  return std::clamp(gamma * (1.0 / d_eff - 1.0 / t), 0.0, tau_max);
}

}  // namespace

JointAvoidance limit_avoidance_joint(double q_rad, double dq_rad_s, double q_min_rad, double q_max_rad,
                                     double dq_max_rad_s, const LimitAvoidanceParams& p) noexcept {
  JointAvoidance r;
  const double tau_max = std::abs(p.tau_max_Nm);
  bool finite = true;
  double ratio_p = 0.0;
  if (std::isfinite(q_rad)) {
    const double d_lo = q_rad - q_min_rad;
    const double d_hi = q_max_rad - q_rad;
    // The nearer limit; beyond a limit its distance is negative, so it is still the nearer one.
    const bool near_lo = d_lo <= d_hi;
    r.d_p_rad = near_lo ? d_lo : d_hi;
    const double mag = hyperbolic(r.d_p_rad, p.t_p_rad, p.d_min_p_rad, p.gamma_p_Nm_rad, tau_max);
    r.tau_p_Nm = near_lo ? mag : -mag;
    ratio_p = r.d_p_rad / p.t_p_rad;
  } else {
    finite = false;
  }
  double ratio_v = 0.0;
  if (std::isfinite(dq_rad_s)) {
    r.d_v_rad_s = dq_max_rad_s - std::abs(dq_rad_s);
    const double mag = hyperbolic(r.d_v_rad_s, p.t_v_rad_s, p.d_min_v_rad_s, p.gamma_v_Nm_rad_s, tau_max);
    // Against the motion; at rest there is no direction to oppose.
    r.tau_v_Nm = dq_rad_s > 0.0 ? -mag : (dq_rad_s < 0.0 ? mag : 0.0);
    ratio_v = r.d_v_rad_s / p.t_v_rad_s;
  } else {
    finite = false;
  }
  r.tau_Nm = std::clamp(r.tau_p_Nm + r.tau_v_Nm, -tau_max, tau_max);
  const double a = 2.0 * std::min(ratio_p, ratio_v) - 1.0;
  r.alpha = (finite && std::isfinite(a)) ? std::clamp(a, 0.0, 1.0) : 0.0;
  if (!std::isfinite(r.tau_Nm)) {  // only with non-finite params
    r.tau_Nm = r.tau_p_Nm = r.tau_v_Nm = 0.0;
    r.alpha = 0.0;
  }
  return r;
}

bool limit_avoidance(const JointLimits& limits, const JointVec& q_rad, const JointVec& dq_rad_s,
                     const LimitAvoidanceParams& params, LimitAvoidanceOutput& out) noexcept {
  const Eigen::Index n = limits.q_min_rad.size();
  out.tau_Nm.resize(n);
  out.alpha.resize(n);
  out.d_p_rad.resize(n);
  out.d_v_rad_s.resize(n);
  bool ok = true;
  for (Eigen::Index i = 0; i < n; ++i) {
    const JointAvoidance j = limit_avoidance_joint(q_rad[i], dq_rad_s[i], limits.q_min_rad[i], limits.q_max_rad[i],
                                                   limits.dq_max_rad_s[i], params);
    ok = ok && std::isfinite(q_rad[i]) && std::isfinite(dq_rad_s[i]);
    out.tau_Nm[i] = j.tau_Nm;
    out.alpha[i] = j.alpha;
    out.d_p_rad[i] = j.d_p_rad;
    out.d_v_rad_s[i] = j.d_v_rad_s;
  }
  return ok;
}

}  // namespace telemand::rt
