// Hot reload of the controllers' parameter sets (docs/config.md "Hot reload"): one list of every
// field of OperatorParams / AvatarParams, used for the ramp (param_lerp: numbers linear, discrete
// values switch) and for the integrity checksum of a set handed from the reload thread to an arm.
// A field added to a parameter struct must be added here (tests/rt/test_controller_params.cpp
// counts each struct's members).
#include <cstring>

#include "telemand/rt/controllers.hpp"
#include "telemand/rt/param_ramp.hpp"

namespace telemand::rt {
namespace {

// Calls f with the same field of every object given (one for the checksum, three for the ramp).
template <class F, class... P>
void null_space_fields(F& f, P&... p) {
  f(p.q_null_rad...);
  f(p.stiffness_Nm_rad...);
  f(p.damping_Nms_rad...);
  f(p.lambda...);
}
template <class F, class... P>
void limits_fields(F& f, P&... p) {
  f(p.tau_max_Nm...);
  f(p.dtau_max_Nm_s...);
}
template <class F, class... P>
void ft_fields(F& f, P&... p) {
  f(p.bias_force_N...);
  f(p.bias_torque_Nm...);
  f(p.load_mass_kg...);
  f(p.load_com_sensor_m...);
}
template <class F, class... P>
void avoidance_fields(F& f, P&... p) {
  f(p.t_p_rad...);
  f(p.t_v_rad_s...);
  f(p.gamma_p_Nm_rad...);
  f(p.gamma_v_Nm_rad_s...);
  f(p.d_min_p_rad...);
  f(p.d_min_v_rad_s...);
  f(p.tau_max_Nm...);
}
template <class F, class... P>
void ik_fields(F& f, P&... p) {
  f(p.max_iterations...);
  f(p.lambda...);
  f(p.damping_error...);
  f(p.lambda_min...);
  f(p.tol_pos_m...);
  f(p.tol_rot_rad...);
  f(p.max_step_rad...);
  f(p.clamp_to_limits...);
}
template <class F, class... P>
void observer_fields(F& f, P&... p) {
  f(p.enabled...);
  f(p.window_length...);
  f(p.bin...);
  f(p.v_min...);
  f(p.v_max...);
  f(p.amplitude_scale...);
  f(p.removal_time_s...);
  f(p.restore_time_s...);
  f(p.sample_period_s...);
}

template <class F, class... P>
void passivity_fields(F& f, P&... p) {
  f(p.enabled...);
  f(p.damping_max_Ns_m...);
  f(p.damping_max_Nms_rad...);
  f(p.admittance_max_m_Ns...);
  f(p.admittance_max_rad_Nms...);
  f(p.ramp_s...);
  f(p.drift_rate_m_s...);
  f(p.drift_rate_rad_s...);
  f(p.drift_max_m...);
  f(p.drift_max_rad...);
}

template <class F, class... P>
void operator_fields(F& f, P&... p) {
  f(p.feedback_gain...);
  f(p.feedback_timeout_s...);
  f(p.feedback_fade_s...);
  f(p.hold_damping_Nms_rad...);
  null_space_fields(f, p.null_space...);
  limits_fields(f, p.limits...);
  ft_fields(f, p.ft...);
  f(p.limit_avoidance_enabled...);
  avoidance_fields(f, p.limit_avoidance...);
  f(p.predictive.enabled...);
  ik_fields(f, p.predictive.ik...);
  avoidance_fields(f, p.predictive.limit_avoidance...);
  f(p.predictive.velocity_cutoff_hz...);
  f(p.predictive.map_lambda...);
  observer_fields(f, p.observer...);
  f(p.force_difference.enabled...);
  f(p.force_difference.cutoff_hz...);
  passivity_fields(f, p.passivity...);
}

template <class F, class... P>
void avatar_fields(F& f, P&... p) {
  f(p.stiffness...);
  f(p.damping...);
  f(p.velocity_feedforward...);
  f(p.feedforward_fade_start_N...);
  f(p.feedforward_fade_end_N...);
  f(p.command_timeout_s...);
  f(p.init_duration_s...);
  null_space_fields(f, p.null_space...);
  limits_fields(f, p.limits...);
  ft_fields(f, p.ft...);
  f(p.safety.enabled...);
  f(p.safety.force_N...);
  f(p.safety.torque_fraction...);
  f(p.safety.velocity_fraction...);
  f(p.safety.auto_restart_s...);
  f(p.safety.filter_hz...);
  f(p.safety.push_budget...);
  passivity_fields(f, p.passivity...);
}

struct Lerp {
  double s;
  template <class T>
  void operator()(const T& a, const T& b, T& out) const noexcept {
    param_lerp(a, b, s, out);
  }
};

// FNV-1a over the bytes of every value (matrices: their coefficients and size).
struct Checksum {
  std::uint64_t h = 1469598103934665603ull;
  void bytes(const void* p, std::size_t n) noexcept {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= b[i];
      h *= 1099511628211ull;
    }
  }
  void operator()(double v) noexcept { bytes(&v, sizeof v); }
  void operator()(int v) noexcept { bytes(&v, sizeof v); }
  void operator()(bool v) noexcept {
    const unsigned char c = v ? 1 : 0;
    bytes(&c, 1);
  }
  template <class Derived>
  void operator()(const Eigen::MatrixBase<Derived>& m) noexcept {
    const Eigen::Index r = m.rows(), c = m.cols();
    bytes(&r, sizeof r);
    bytes(&c, sizeof c);
    for (Eigen::Index j = 0; j < c; ++j) {
      for (Eigen::Index i = 0; i < r; ++i) (*this)(static_cast<double>(m(i, j)));
    }
  }
};

// Counts the listed bytes, to compare against sizeof (a field missing from the lists shows).
struct Size {
  std::size_t n = 0;
  template <class T>
  void operator()(const T&) noexcept {
    n += sizeof(T);
  }
};

}  // namespace

void param_lerp(const OperatorParams& a, const OperatorParams& b, double s, OperatorParams& out) noexcept {
  Lerp f{s};
  operator_fields(f, a, b, out);
}

void param_lerp(const AvatarParams& a, const AvatarParams& b, double s, AvatarParams& out) noexcept {
  Lerp f{s};
  avatar_fields(f, a, b, out);
}

std::uint64_t param_checksum(const OperatorParams& p) noexcept {
  Checksum c;
  operator_fields(c, p);
  return c.h;
}

std::uint64_t param_checksum(const AvatarParams& p) noexcept {
  Checksum c;
  avatar_fields(c, p);
  return c.h;
}

std::size_t listed_param_bytes(const OperatorParams& p) noexcept {
  Size s;
  operator_fields(s, p);
  return s.n;
}

std::size_t listed_param_bytes(const AvatarParams& p) noexcept {
  Size s;
  avatar_fields(s, p);
  return s.n;
}

}  // namespace telemand::rt
