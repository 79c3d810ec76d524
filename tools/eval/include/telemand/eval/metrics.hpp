// Evaluation metrics of a run (issue #15; docs/metrics.md): pure functions of recorded signals,
// sampled at a uniform period, no state. Not realtime: they allocate and may throw
// std::invalid_argument for inconsistent input (lengths, periods, ranges).
#pragma once

#include <array>
#include <cstddef>
#include <vector>

namespace telemand::eval {

using Vec3 = std::array<double, 3>;

/// Temporal-shift latency (paper, "Quantitative Experiments", Fig. exp_delay): the mean translation
/// error between the avatar hand and the operator command shifted by 0 .. max_shift.
struct ShiftCurve {
  std::vector<double> shift_s;       // 0, dt, 2 dt, ... max_shift_s
  std::vector<double> mean_error_m;  // mean |hand[i] - command[i - k]| per shift k
  double unshifted_error_m = 0.0;    // mean_error_m[0]
  double latency_s = 0.0;            // the argmin, refined by a parabola through it and its neighbours
  double min_error_m = 0.0;          // mean_error_m at the sampled argmin
  std::size_t samples = 0;           // samples averaged per shift (the same set for every shift)
};
/// `command` and `hand` are sampled together every dt_s; shift k compares hand[i] with
/// command[i - k] for i in [K, n), K = round(max_shift_s / dt_s), so every shift averages the same
/// n - K hand samples. Throws std::invalid_argument when the lengths differ, dt_s <= 0,
/// max_shift_s < 0 or n <= K.
ShiftCurve temporal_shift_latency(const std::vector<Vec3>& command, const std::vector<Vec3>& hand, double dt_s,
                                  double max_shift_s = 0.2);

/// Displayed stiffness: least-squares slope of force against penetration over the samples in
/// contact, the onset being a force above onset_force_N (below it the hand moves without pushing,
/// which would flatten the slope).
struct StiffnessFit {
  double stiffness_N_m = 0.0;  // the slope
  double intercept_N = 0.0;    // force at zero penetration of the fitted line
  double r2 = 0.0;             // coefficient of determination of the fit
  std::size_t samples = 0;     // samples with force > onset_force_N
};
/// `penetration_m[i]` and `force_N[i]` (signed, along the surface normal, positive into the
/// surface). Throws std::invalid_argument when the lengths differ or fewer than 2 samples with
/// distinct penetrations lie above the onset.
StiffnessFit displayed_stiffness(const std::vector<double>& penetration_m, const std::vector<double>& force_N,
                                 double onset_force_N = 1.0);

/// The largest sinusoid in a band: the signal minus its least-squares line, Hann window, the
/// amplitude A·N/4-normalised DFT magnitude scanned over [f_lo, f_hi] at a quarter of the bin
/// spacing and refined by golden-section search, so a sinusoid of amplitude A at any frequency in
/// the band gives A at its frequency.
struct BandPeak {
  double amplitude = 0.0;     // signal units
  double frequency_hz = 0.0;  // where it lies
};
/// Throws std::invalid_argument when dt_s <= 0, fewer than 8 samples, or the band is empty or
/// beyond the Nyquist frequency.
BandPeak band_amplitude(const std::vector<double>& x, double dt_s, double f_lo_hz = 2.0, double f_hi_hz = 30.0);

/// Felt-force error in steady contact: sample i counts when the true force magnitude is at least
/// min_force_N in every sample of [i - W, i + W] (W = round(window_s / dt_s)) and stays within
/// ±steady_share of its value at i there.
struct FeltForceError {
  double error_percent = 0.0;  // 100 · Σ|felt − true| / Σ|true| over the counted samples
  double bias_percent = 0.0;   // 100 · Σ(|felt| − |true|) / Σ|true|: felt stronger (+) or weaker (−)
  std::size_t samples = 0;
};
/// Throws std::invalid_argument when the lengths differ, dt_s <= 0 or no sample counts.
FeltForceError felt_force_error(const std::vector<Vec3>& felt_N, const std::vector<Vec3>& true_N, double dt_s,
                                double min_force_N = 2.0, double window_s = 0.1, double steady_share = 0.1);

}  // namespace telemand::eval
