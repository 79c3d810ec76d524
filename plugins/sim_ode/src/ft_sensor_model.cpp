#include "telemand/sim_ode/ft_sensor_model.hpp"

#include <cmath>
#include <numbers>

namespace telemand::sim_ode {

void Butterworth2::configure(double cutoff_hz, double sample_hz) noexcept {
  enabled_ = cutoff_hz > 0.0 && cutoff_hz < 0.5 * sample_hz;
  if (!enabled_) return;
  // Bilinear transform of H(s) = 1 / (s^2 + sqrt(2) s + 1), pre-warped so that the -3 dB point
  // lands exactly on cutoff_hz.
  const double K = std::tan(std::numbers::pi * cutoff_hz / sample_hz);
  const double norm = 1.0 / (1.0 + std::numbers::sqrt2 * K + K * K);
  b0_ = K * K * norm;
  b1_ = 2.0 * b0_;
  b2_ = b0_;
  a1_ = 2.0 * (K * K - 1.0) * norm;
  a2_ = (1.0 - std::numbers::sqrt2 * K + K * K) * norm;
}

void Butterworth2::reset(const Vector6& x) noexcept {
  x1_ = x2_ = y1_ = y2_ = x;  // unit DC gain: a constant input is its own steady state
}

Vector6 Butterworth2::step(const Vector6& x) noexcept {
  if (!enabled_) return x;
  const Vector6 y = b0_ * x + b1_ * x1_ + b2_ * x2_ - a1_ * y1_ - a2_ * y2_;
  x2_ = x1_;
  x1_ = x;
  y2_ = y1_;
  y1_ = y;
  return y;
}

void FtSensorModel::configure(const FtOptions& options, std::uint64_t seed) {
  o_ = options;
  rng_.reseed(seed);
  period_ns_ = static_cast<std::uint64_t>(std::llround(1e9 / o_.rate_hz));
  filter_.configure(o_.lowpass_hz, 1e9 / static_cast<double>(period_ns_));
  for (int i = 0; i < 6; ++i) offset_(i) = rng_.normal() * o_.bias_offset_std[i < 3 ? 0 : 1];
  drift_.setZero();
  started_ = false;
  sum_.setZero();
  count_ = 0;
  sample_ = tm_ft_sample{};
}

Vector6 FtSensorModel::bias() const noexcept {
  if (!o_.bias) return Vector6::Zero();
  Vector6 b;
  for (int i = 0; i < 6; ++i) b(i) = o_.bias_nominal[static_cast<std::size_t>(i)];
  return b + offset_ + drift_;
}

bool FtSensorModel::update(std::uint64_t now_ns, const Vector6& F_true_sensor) noexcept {
  if (!started_) {
    started_ = true;
    next_ns_ = now_ns;
    filter_.reset(F_true_sensor);  // the sensor has been running before the simulation starts
  }
  sum_ += F_true_sensor;
  ++count_;
  if (now_ns < next_ns_) return false;

  const Vector6 mean = sum_ / static_cast<double>(count_);
  sum_.setZero();
  count_ = 0;
  next_ns_ += period_ns_;
  if (next_ns_ <= now_ns) next_ns_ = now_ns + period_ns_;  // the host skipped time

  const Vector6 filtered = filter_.step(mean);
  const double sqrt_dt = std::sqrt(static_cast<double>(period_ns_) * 1e-9);
  if (o_.bias) {
    for (int i = 0; i < 6; ++i) drift_(i) += rng_.normal() * o_.bias_drift_std[i < 3 ? 0 : 1] * sqrt_dt;
  }
  const Vector6 b = bias();
  for (int i = 0; i < 6; ++i) {
    const auto k = static_cast<std::size_t>(i);
    double v = filtered(i) + b(i) + o_.noise_scale * o_.noise_std[k] * rng_.normal();
    const double res = o_.resolution[i < 3 ? 0 : 1];
    if (res > 0.0) v = std::round(v / res) * res;
    sample_.F_sensor[k] = v;
  }
  sample_.stamp_ns = now_ns;
  ++sample_.seq;
  return true;
}

}  // namespace telemand::sim_ode
