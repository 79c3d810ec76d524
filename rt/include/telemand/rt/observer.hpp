// Oscillation observer (paper, "Oscillation Observer"; SPEC.md "beta"): detects oscillations in
// the force-feedback channel and produces the scale beta in [0, 1] applied to the operator's
// force-feedback torque (tau_o = alpha∘tau_cmd + beta·tau_f + ...).
//
// Per axis of the avatar feedback force (x, y, z) a Hann-windowed sliding DFT of length N
// (paper: 512) gives the complex bin X_k (paper: "the 4th frequency (ca. 5.7 Hz)", counted from DC:
// k = 3, 5.86 Hz at 1 kHz). Then
//   v      = amplitude_scale · ‖(|X_k,x|, |X_k,y|, |X_k,z|)‖
//   s      = clamp((v − v_min) / (v_max − v_min), 0, 1)          (paper: v_min 163, v_max 500)
//   target = 1 − s
//   beta   follows target, rate-limited: 1 → 0 takes removal_time_s (0.8 s), 0 → 1 takes
//          restore_time_s (1.7 s), linear in between.
//
// Amplitude convention: |X_k| is the RAW windowed bin, the sum over the window without 1/N:
//   X_k(t) = Σ_{n=0}^{N−1} w[n] · x(t − N + 1 + n) · e^{−j2πkn/N},  w[n] = 0.5 − 0.5·cos(2πn/N)
// (periodic Hann; n = 0 is the OLDEST sample of the window, n = N − 1 the newest). With the
// default amplitude_scale = 1 the paper's thresholds apply to this raw value: a sinusoid of
// amplitude A exactly at bin k gives |X_k| = A·N/4 (Hann coherent gain 0.5 times N/2), so with
// N = 512, v = 163 is a 1.27 N and v = 500 a 3.91 N oscillation amplitude. (The paper's figure
// plots |X_k| / 512; set amplitude_scale = 1/N and thresholds in those units if preferred.)
//
// Frequency: bin k of a length-N window at sample period T is k / (N·T); k = 3, N = 512 at 1 kHz
// is 5.859375 Hz, the paper's "ca. 5.7 Hz" (bin_for_frequency() picks k for a frequency).
//
// Drift: the sliding recursion S_k(t) = (S_k(t−1) + x(t) − x(t−N))·e^{j2πk/N} is only marginally
// stable in floating point. Instead of a damping factor r < 1 (which biases the result) the
// observer rebases: alongside the recursion it accumulates the DFT of the current block of N
// samples directly (one multiply-add per bin and sample, from a twiddle table), and every N
// samples, when that block is exactly the window, replaces the recursive bins with it. The error
// is therefore bounded by what accumulates within two windows, whatever the run time. See
// docs/observer.md.
#pragma once

#include <Eigen/Core>
#include <array>
#include <complex>
#include <cstdint>

#include "telemand/shm/realtime.hpp"

namespace telemand::rt {

/// Observer configuration; every constant of the paper's observer is here.
struct ObserverParams {
  bool enabled = true;            ///< false: beta stays 1 (amplitudes are still computed)
  int window_length = 512;        ///< N, 4 ≤ N ≤ OscillationObserver::kMaxWindowLength
  int bin = 3;                    ///< k, 1 ≤ k ≤ N/2 − 1 (3: 5.86 Hz at N 512, 1 kHz)
  double v_min = 163.0;           ///< v at or below: beta target 1 (units: see amplitude_scale)
  double v_max = 500.0;           ///< v at or above: beta target 0; v_max > v_min
  double amplitude_scale = 1.0;   ///< v = amplitude_scale · norm of raw |X_k|; 1/N = paper's plot
  double removal_time_s = 0.8;    ///< time for beta 1 → 0; 0 = unlimited
  double restore_time_s = 1.7;    ///< time for beta 0 → 1; 0 = unlimited
  double sample_period_s = 1e-3;  ///< period of update() calls
};

/// Three Hann-windowed sliding DFT bins (x, y, z force) and the rate-limited beta. Fixed-size
/// storage (no heap at all); configure() once, then update() every cycle.
class OscillationObserver {
 public:
  static constexpr int kMaxWindowLength = 1024;

  /// Default parameters (paper values), configured and reset.
  OscillationObserver() noexcept;

  /// Validates and applies params, then reset(). Throws std::invalid_argument naming the field,
  /// the expected range and the value found. Not realtime context.
  void configure(const ObserverParams& params);

  /// Empties the window (all zero samples) and sets beta = 1. Realtime context.
  void reset() noexcept TELEMAND_NONBLOCKING;

  /// Feeds one force sample (any frame; N, same units as the thresholds assume) and returns the
  /// new beta. Non-finite components are taken as 0 and counted (nonfinite_samples()).
  /// Realtime context: noexcept, no allocation, no syscall, constant time.
  double update(const Eigen::Vector3d& f_N) noexcept TELEMAND_NONBLOCKING;

  /// The second stage alone: maps v to the beta target and advances the rate-limited beta by
  /// one sample period. update() calls it; public for tests and replays. Realtime context.
  double apply_v(double v) noexcept TELEMAND_NONBLOCKING;

  /// Beta target for a given v (clamp and scale, no rate limit). Realtime context.
  [[nodiscard]] double target_beta(double v) const noexcept TELEMAND_NONBLOCKING;

  /// v of the last update() (amplitude_scale · Euclidean norm of the three bin magnitudes).
  [[nodiscard]] double v() const noexcept TELEMAND_NONBLOCKING { return v_; }
  /// Current beta in [0, 1].
  [[nodiscard]] double beta() const noexcept TELEMAND_NONBLOCKING { return beta_; }
  /// Per-axis |X_k| · amplitude_scale of the current window.
  [[nodiscard]] Eigen::Vector3d amplitude() const noexcept TELEMAND_NONBLOCKING;
  /// Raw complex windowed bin X_k of one axis (0 = x, 1 = y, 2 = z), convention above.
  [[nodiscard]] std::complex<double> windowed_bin(int axis) const noexcept TELEMAND_NONBLOCKING;
  /// The bin nearest to f_hz for a window of n samples at period_s: round(f_hz · n · period_s)
  /// (not clamped to the valid range). Not realtime context.
  [[nodiscard]] static long bin_for_frequency(double f_hz, int n, double period_s) noexcept;
  /// Frequency of the observed bin, k / (N · sample_period_s), in Hz.
  [[nodiscard]] double bin_frequency_hz() const noexcept TELEMAND_NONBLOCKING;
  [[nodiscard]] const ObserverParams& params() const noexcept TELEMAND_NONBLOCKING { return params_; }
  /// Number of update() calls (since reset) that carried a non-finite component.
  [[nodiscard]] std::uint64_t nonfinite_samples() const noexcept TELEMAND_NONBLOCKING { return nonfinite_samples_; }

 private:
  using Complex = std::complex<double>;
  static constexpr int kAxes = 3;
  static constexpr int kBins = 3;  // k − 1, k, k + 1: the Hann window in the frequency domain

  double amplitude_raw_norm() const noexcept TELEMAND_NONBLOCKING;

  ObserverParams params_;
  int n_ = 512;
  double step_down_ = 0.0;                           // max beta decrease per sample (infinity if unlimited)
  double step_up_ = 0.0;                             // max beta increase per sample
  std::array<int, kBins> bin_index_{};               // k − 1, k, k + 1 (mod N)
  std::array<Complex, kBins> rotation_{};            // e^{+j2π k_b / N}
  std::array<Complex, kMaxWindowLength> twiddle_{};  // e^{−j2π m / N}, m < N

  // State.
  std::array<std::array<double, kAxes>, kMaxWindowLength> window_{};  // circular, per axis
  int head_ = 0;                          // slot of the oldest sample, the one the next update() removes
  int block_ = 0;                         // position of the next sample in the rebase block, 0..N−1
  std::array<int, kBins> twiddle_pos_{};  // k_b · block_ mod N
  std::array<std::array<Complex, kBins>, kAxes> sliding_{};  // S_{k_b}, recursive
  std::array<std::array<Complex, kBins>, kAxes> rebase_{};   // direct DFT of the current block
  double v_ = 0.0;
  double beta_ = 1.0;
  std::uint64_t nonfinite_samples_ = 0;
};

}  // namespace telemand::rt
