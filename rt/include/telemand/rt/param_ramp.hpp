// Ramps a parameter set to new values over a set time, so that a hot reload never makes the
// commanded torque jump: every numeric parameter (gains, matrices, limits, biases) moves linearly
// from the value in use to the new one; discrete values (booleans, integers, enumerations)
// switch at the first cycle of the ramp. A new target during a ramp starts from the value in use
// at that moment (no jump back).
//
// Linear interpolation keeps symmetric positive-definite matrices (stiffness, damping) positive
// definite: (1 - s) A + s B is a convex combination. The rate of change of every parameter is
// bounded by |new - old| / duration.
//
// The interpolation of a parameter type P is the function found for
//   param_lerp(const P& a, const P& b, double s, P& out)   (s in [0, 1], noexcept, no allocation)
// by argument-dependent lookup (define it next to P); this header defines it for double,
// Eigen matrices (fixed or max-size: element-wise) and, as "switch", for bool and integers.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <type_traits>

#include "telemand/shm/realtime.hpp"

namespace telemand::rt {

inline void param_lerp(double a, double b, double s, double& out) noexcept TELEMAND_NONBLOCKING {
  out = a + (b - a) * s;
}

/// Discrete values switch as soon as the ramp starts.
template <class T, std::enable_if_t<std::is_integral_v<T> || std::is_enum_v<T>, int> = 0>
void param_lerp(const T& /*a*/, const T& b, double /*s*/, T& out) noexcept TELEMAND_NONBLOCKING {
  out = b;
}

/// Element-wise; sizes follow b (a dynamically sized vector of another size switches to b).
template <class Derived>
void param_lerp(const Eigen::MatrixBase<Derived>& a, const Eigen::MatrixBase<Derived>& b, double s,
                Eigen::MatrixBase<Derived>& out) noexcept TELEMAND_NONBLOCKING {
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    out.derived() = b;
    return;
  }
  out.derived() = a + (b - a) * s;
}

template <class P>
class ParamRamp {
 public:
  /// Setup: `value` in use at once, no ramp.
  void reset(const P& value) {
    from_ = value;
    to_ = value;
    current_ = value;
    elapsed_s_ = duration_s_ = 0.0;
    active_ = false;
  }
  /// Ramps from the value in use now to `target` over duration_s (<= 0: at once).
  /// Realtime context for allocation-free P.
  void start(const P& target, double duration_s) noexcept TELEMAND_NONBLOCKING {
    from_ = current_;
    to_ = target;
    duration_s_ = duration_s > 0.0 ? duration_s : 0.0;
    elapsed_s_ = 0.0;
    active_ = true;
    apply(duration_s_ > 0.0 ? 0.0 : 1.0);
  }
  /// Advances the ramp by dt_s and updates current(). Returns true while still ramping.
  /// Realtime context.
  bool step(double dt_s) noexcept TELEMAND_NONBLOCKING {
    if (!active_) return false;
    elapsed_s_ += dt_s;
    const double s = duration_s_ > 0.0 ? std::clamp(elapsed_s_ / duration_s_, 0.0, 1.0) : 1.0;
    apply(s);
    return active_;
  }
  const P& current() const noexcept TELEMAND_NONBLOCKING { return current_; }
  const P& target() const noexcept TELEMAND_NONBLOCKING { return to_; }
  bool active() const noexcept TELEMAND_NONBLOCKING { return active_; }
  /// 0 at the start, 1 when done.
  double progress() const noexcept TELEMAND_NONBLOCKING {
    return !active_ ? 1.0 : duration_s_ > 0.0 ? std::clamp(elapsed_s_ / duration_s_, 0.0, 1.0) : 1.0;
  }

 private:
  void apply(double s) noexcept TELEMAND_NONBLOCKING {
    if (s >= 1.0) {
      current_ = to_;
      active_ = false;
    } else {
      param_lerp(from_, to_, s, current_);
    }
  }
  P from_{}, to_{}, current_{};
  double duration_s_ = 0.0, elapsed_s_ = 0.0;
  bool active_ = false;
};

}  // namespace telemand::rt
