// Simulated wrist F/T sensor electronics (OnRobot HEX-E type, HARDWARE.md): takes the true wrench
// at the measuring point every simulation step and produces samples at the sensor rate:
//   mean of the true wrench over the sample period (anti-aliasing of the 1 kHz physics)
//   -> 2nd-order Butterworth low-pass (bilinear transform, pre-warped, run at the sensor rate)
//   -> + bias (nominal + per-start random offset + random-walk drift)
//   -> + white Gaussian noise (per-axis std)
//   -> quantisation to the sensor resolution.
// Configuration is setup code; update() is realtime context.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "telemand/plugins/backend_abi.h"
#include "telemand/sim_ode/options.hpp"
#include "telemand/sim_ode/rng.hpp"

namespace telemand::sim_ode {

using Vector6 = Eigen::Matrix<double, 6, 1>;

/// Direct-form I biquad, 2nd-order Butterworth low-pass, six channels.
class Butterworth2 {
 public:
  /// cutoff_hz <= 0: pass-through.
  void configure(double cutoff_hz, double sample_hz) noexcept;
  /// Sets the filter to its steady state for a constant input x.
  void reset(const Vector6& x) noexcept;
  Vector6 step(const Vector6& x) noexcept;
  bool enabled() const noexcept { return enabled_; }
  double b0() const noexcept { return b0_; }
  double a1() const noexcept { return a1_; }
  double a2() const noexcept { return a2_; }

 private:
  bool enabled_ = false;
  double b0_ = 1, b1_ = 0, b2_ = 0, a1_ = 0, a2_ = 0;
  Vector6 x1_ = Vector6::Zero(), x2_ = Vector6::Zero(), y1_ = Vector6::Zero(), y2_ = Vector6::Zero();
};

class FtSensorModel {
 public:
  /// Draws the per-start bias offset from `seed`.
  void configure(const FtOptions& options, std::uint64_t seed);

  /// Feeds the true wrench (sensor frame, torque about the measuring point) of the step that
  /// ended at now_ns. Returns true when a new sample was produced. Realtime context.
  bool update(std::uint64_t now_ns, const Vector6& F_true_sensor) noexcept;

  const tm_ft_sample& sample() const noexcept { return sample_; }
  /// Bias currently added (nominal + offset + drift; zero when bias is off).
  Vector6 bias() const noexcept;
  std::uint64_t period_ns() const noexcept { return period_ns_; }

 private:
  FtOptions o_;
  Rng rng_;
  Butterworth2 filter_;
  std::uint64_t period_ns_ = 2'000'000;
  std::uint64_t next_ns_ = 0;
  bool started_ = false;
  Vector6 sum_ = Vector6::Zero();
  int count_ = 0;
  Vector6 offset_ = Vector6::Zero();
  Vector6 drift_ = Vector6::Zero();
  tm_ft_sample sample_{};
};

}  // namespace telemand::sim_ode
