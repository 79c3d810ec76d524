#include "telemand/rt/observer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace telemand::rt {

namespace {

[[noreturn]] void bad_param(const char* field, const std::string& expected, double found) {
  throw std::invalid_argument("oscillation observer: " + std::string(field) + " must be " + expected + ", found " +
                              std::to_string(found));
}

// Largest per-sample change of beta for a full 0 → 1 swing taking time_s.
double step_per_sample(double time_s, double period_s) noexcept {
  return time_s > 0.0 ? period_s / time_s : std::numeric_limits<double>::infinity();
}

// Moves value toward target by at most step. Snaps when the remainder is within rounding of one
// step, so a full swing takes exactly round(time / period) samples (paper: 0.8 s and 1.7 s).
double approach(double value, double target, double step_down, double step_up) noexcept {
  const double d = target - value;
  if (d < 0.0) {
    return -d <= step_down * (1.0 + 1e-9) ? target : value - step_down;
  }
  return d <= step_up * (1.0 + 1e-9) ? target : value + step_up;
}

}  // namespace

OscillationObserver::OscillationObserver() noexcept {
  // The defaults are valid, so configure() cannot throw here.
  try {
    configure(ObserverParams{});
  } catch (...) {  // NOLINT(bugprone-empty-catch): unreachable, the defaults pass every check
  }
}

void OscillationObserver::configure(const ObserverParams& p) {
  if (p.window_length < 4 || p.window_length > kMaxWindowLength) {
    bad_param("window_length", "in [4, " + std::to_string(kMaxWindowLength) + "]", p.window_length);
  }
  if (p.bin < 1 || p.bin > p.window_length / 2 - 1) {
    bad_param("bin", "in [1, window_length/2 - 1 = " + std::to_string(p.window_length / 2 - 1) + "]", p.bin);
  }
  if (!std::isfinite(p.v_min) || p.v_min < 0.0) bad_param("v_min", "finite and >= 0", p.v_min);
  if (!std::isfinite(p.v_max) || p.v_max <= p.v_min) {
    bad_param("v_max", "finite and > v_min (" + std::to_string(p.v_min) + ")", p.v_max);
  }
  if (!std::isfinite(p.amplitude_scale) || p.amplitude_scale <= 0.0) {
    bad_param("amplitude_scale", "finite and > 0", p.amplitude_scale);
  }
  if (!std::isfinite(p.removal_time_s) || p.removal_time_s < 0.0) {
    bad_param("removal_time_s", "finite and >= 0 (0 = no rate limit)", p.removal_time_s);
  }
  if (!std::isfinite(p.restore_time_s) || p.restore_time_s < 0.0) {
    bad_param("restore_time_s", "finite and >= 0 (0 = no rate limit)", p.restore_time_s);
  }
  if (!std::isfinite(p.sample_period_s) || p.sample_period_s <= 0.0) {
    bad_param("sample_period_s", "finite and > 0", p.sample_period_s);
  }

  params_ = p;
  n_ = p.window_length;
  step_down_ = step_per_sample(p.removal_time_s, p.sample_period_s);
  step_up_ = step_per_sample(p.restore_time_s, p.sample_period_s);
  for (int m = 0; m < n_; ++m) {
    const double phi = -2.0 * std::numbers::pi * m / n_;
    twiddle_[m] = Complex(std::cos(phi), std::sin(phi));
  }
  for (int b = 0; b < kBins; ++b) {
    bin_index_[b] = p.bin - 1 + b;
    rotation_[b] = std::conj(twiddle_[bin_index_[b]]);
  }
  reset();
}

void OscillationObserver::reset() noexcept {
  for (auto& slot : window_) slot.fill(0.0);
  for (auto& axis : sliding_) axis.fill(Complex(0.0, 0.0));
  for (auto& axis : rebase_) axis.fill(Complex(0.0, 0.0));
  twiddle_pos_.fill(0);
  head_ = 0;
  block_ = 0;
  v_ = 0.0;
  beta_ = 1.0;
  nonfinite_samples_ = 0;
}

double OscillationObserver::update(const Eigen::Vector3d& f_N) noexcept {
  bool nonfinite = false;
  std::array<double, kAxes>& slot = window_[head_];  // holds x(t − N), the sample leaving
  for (int a = 0; a < kAxes; ++a) {
    double x = f_N[a];
    if (!std::isfinite(x)) {
      // A NaN would poison the recursion for up to two windows; the controller rejects the
      // sample anyway, the observer only needs to stay finite.
      x = 0.0;
      nonfinite = true;
    }
    const double delta = x - slot[a];
    slot[a] = x;
    for (int b = 0; b < kBins; ++b) {
      // Sliding DFT (Jacobsen & Lyons): S_k(t) = (S_k(t−1) + x(t) − x(t−N)) · e^{j2πk/N}.
      sliding_[a][b] = (sliding_[a][b] + delta) * rotation_[b];
      // Direct DFT of the current block, x(block start + m) · e^{−j2πkm/N}.
      rebase_[a][b] += x * twiddle_[twiddle_pos_[b]];
    }
  }
  if (nonfinite) ++nonfinite_samples_;
  for (int b = 0; b < kBins; ++b) {
    twiddle_pos_[b] += bin_index_[b];
    if (twiddle_pos_[b] >= n_) twiddle_pos_[b] -= n_;
  }
  if (++head_ == n_) head_ = 0;
  if (++block_ == n_) {
    // The block now is exactly the window (n = m): replace the recursive bins, discarding
    // whatever rounding error the recursion has accumulated.
    sliding_ = rebase_;
    for (auto& axis : rebase_) axis.fill(Complex(0.0, 0.0));
    twiddle_pos_.fill(0);
    block_ = 0;
  }

  v_ = params_.amplitude_scale * amplitude_raw_norm();
  return apply_v(v_);
}

double OscillationObserver::amplitude_raw_norm() const noexcept {
  double sum = 0.0;
  for (int a = 0; a < kAxes; ++a) sum += std::norm(windowed_bin(a));
  return std::sqrt(sum);
}

double OscillationObserver::apply_v(double v) noexcept {
  if (!params_.enabled) {
    beta_ = 1.0;
    return beta_;
  }
  beta_ = std::clamp(approach(beta_, target_beta(v), step_down_, step_up_), 0.0, 1.0);
  return beta_;
}

double OscillationObserver::target_beta(double v) const noexcept {
  if (!(v > params_.v_min)) return 1.0;  // also NaN: never remove feedback on garbage
  const double s = (v - params_.v_min) / (params_.v_max - params_.v_min);
  return 1.0 - std::min(s, 1.0);
}

Eigen::Vector3d OscillationObserver::amplitude() const noexcept {
  Eigen::Vector3d out;
  for (int a = 0; a < kAxes; ++a) out[a] = params_.amplitude_scale * std::abs(windowed_bin(a));
  return out;
}

long OscillationObserver::bin_for_frequency(double f_hz, int n, double period_s) noexcept {
  return std::lround(f_hz * n * period_s);
}

std::complex<double> OscillationObserver::windowed_bin(int axis) const noexcept {
  // Hann in the frequency domain: w[n] = 0.5 − 0.25·e^{j2πn/N} − 0.25·e^{−j2πn/N}, so
  // X_k = 0.5·S_k − 0.25·(S_{k−1} + S_{k+1}) with n = 0 the oldest sample.
  const auto& s = sliding_[static_cast<std::size_t>(std::clamp(axis, 0, kAxes - 1))];
  return 0.5 * s[1] - 0.25 * (s[0] + s[2]);
}

double OscillationObserver::bin_frequency_hz() const noexcept {
  return params_.bin / (n_ * params_.sample_period_s);
}

}  // namespace telemand::rt
