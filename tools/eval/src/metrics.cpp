#include "telemand/eval/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <stdexcept>
#include <string>

namespace telemand::eval {

namespace {

double distance(const Vec3& a, const Vec3& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}
double norm(const Vec3& a) {
  return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
}

// Hann-windowed DFT magnitude of y at f_hz, scaled by 4/N: a sinusoid of amplitude A gives A.
double hann_magnitude(const std::vector<double>& y, double dt_s, double f_hz) {
  const auto n = static_cast<double>(y.size());
  std::complex<double> sum = 0.0;
  for (std::size_t i = 0; i < y.size(); ++i) {
    const double w = 0.5 - 0.5 * std::cos(2.0 * M_PI * static_cast<double>(i) / n);
    const double ph = -2.0 * M_PI * f_hz * static_cast<double>(i) * dt_s;
    sum += w * y[i] * std::complex<double>(std::cos(ph), std::sin(ph));
  }
  return std::abs(sum) * 4.0 / n;
}

}  // namespace

ShiftCurve temporal_shift_latency(const std::vector<Vec3>& command, const std::vector<Vec3>& hand, double dt_s,
                                  double max_shift_s) {
  if (command.size() != hand.size()) {
    throw std::invalid_argument("temporal_shift_latency: " + std::to_string(command.size()) + " command samples, " +
                                std::to_string(hand.size()) + " hand samples (expected as many)");
  }
  if (!(dt_s > 0.0) || !(max_shift_s >= 0.0)) {
    throw std::invalid_argument("temporal_shift_latency: expected dt_s > 0 and max_shift_s >= 0");
  }
  const auto k_max = static_cast<std::size_t>(std::lround(max_shift_s / dt_s));
  const std::size_t n = hand.size();
  if (n <= k_max) {
    throw std::invalid_argument("temporal_shift_latency: " + std::to_string(n) + " samples, expected more than the " +
                                std::to_string(k_max) + " of the largest shift");
  }
  ShiftCurve c;
  c.samples = n - k_max;
  for (std::size_t k = 0; k <= k_max; ++k) {
    double sum = 0.0;
    for (std::size_t i = k_max; i < n; ++i) sum += distance(hand[i], command[i - k]);
    c.shift_s.push_back(static_cast<double>(k) * dt_s);
    c.mean_error_m.push_back(sum / static_cast<double>(c.samples));
  }
  c.unshifted_error_m = c.mean_error_m[0];
  const auto best =
      static_cast<std::size_t>(std::min_element(c.mean_error_m.begin(), c.mean_error_m.end()) - c.mean_error_m.begin());
  c.min_error_m = c.mean_error_m[best];
  double offset = 0.0;
  if (best > 0 && best < k_max) {
    // Vertex of the parabola through the minimum and its neighbours.
    const double a = c.mean_error_m[best - 1], b = c.mean_error_m[best], d = c.mean_error_m[best + 1];
    const double den = a - 2.0 * b + d;
    if (den > 0.0) offset = std::clamp(0.5 * (a - d) / den, -0.5, 0.5);
  }
  c.latency_s = (static_cast<double>(best) + offset) * dt_s;
  return c;
}

StiffnessFit displayed_stiffness(const std::vector<double>& penetration_m, const std::vector<double>& force_N,
                                 double onset_force_N) {
  if (penetration_m.size() != force_N.size()) {
    throw std::invalid_argument("displayed_stiffness: " + std::to_string(penetration_m.size()) +
                                " penetration samples, " + std::to_string(force_N.size()) +
                                " force samples (expected as many)");
  }
  double sx = 0.0, sy = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < force_N.size(); ++i) {
    if (!(force_N[i] > onset_force_N)) continue;
    sx += penetration_m[i];
    sy += force_N[i];
    ++n;
  }
  if (n < 2) {
    throw std::invalid_argument("displayed_stiffness: " + std::to_string(n) + " samples above the onset force of " +
                                std::to_string(onset_force_N) + " N, expected at least 2");
  }
  const double mx = sx / static_cast<double>(n), my = sy / static_cast<double>(n);
  double sxx = 0.0, sxy = 0.0, syy = 0.0;
  for (std::size_t i = 0; i < force_N.size(); ++i) {
    if (!(force_N[i] > onset_force_N)) continue;
    const double dx = penetration_m[i] - mx, dy = force_N[i] - my;
    sxx += dx * dx;
    sxy += dx * dy;
    syy += dy * dy;
  }
  if (!(sxx > 0.0)) {
    throw std::invalid_argument("displayed_stiffness: every sample above the onset has the same penetration");
  }
  StiffnessFit f;
  f.samples = n;
  f.stiffness_N_m = sxy / sxx;
  f.intercept_N = my - f.stiffness_N_m * mx;
  f.r2 = syy > 0.0 ? (sxy * sxy) / (sxx * syy) : 1.0;
  return f;
}

BandPeak band_amplitude(const std::vector<double>& x, double dt_s, double f_lo_hz, double f_hi_hz) {
  if (!(dt_s > 0.0) || x.size() < 8) {
    throw std::invalid_argument("band_amplitude: expected dt_s > 0 and at least 8 samples, found " +
                                std::to_string(x.size()));
  }
  const double nyquist = 0.5 / dt_s;
  if (!(f_lo_hz >= 0.0) || !(f_hi_hz > f_lo_hz) || f_hi_hz > nyquist) {
    throw std::invalid_argument("band_amplitude: expected 0 <= f_lo < f_hi <= " + std::to_string(nyquist) +
                                " Hz (Nyquist), found [" + std::to_string(f_lo_hz) + ", " + std::to_string(f_hi_hz) +
                                "]");
  }
  // Detrend: minus the least-squares line.
  const std::size_t n = x.size();
  const double tm = 0.5 * static_cast<double>(n - 1);
  double mean = 0.0, stt = 0.0, sty = 0.0;
  for (const double v : x) mean += v;
  mean /= static_cast<double>(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double dt = static_cast<double>(i) - tm;
    stt += dt * dt;
    sty += dt * (x[i] - mean);
  }
  const double slope = sty / stt;
  std::vector<double> y(n);
  for (std::size_t i = 0; i < n; ++i) y[i] = x[i] - mean - slope * (static_cast<double>(i) - tm);

  // Scan at a quarter bin, then golden-section search around the best point.
  const double step = 0.25 / (static_cast<double>(n) * dt_s);
  BandPeak best{hann_magnitude(y, dt_s, f_lo_hz), f_lo_hz};
  const auto n_steps = static_cast<long>(std::floor((f_hi_hz + 1e-12 - f_lo_hz) / step));
  for (long k = 1; k <= n_steps; ++k) {
    const double f = f_lo_hz + static_cast<double>(k) * step;
    const double a = hann_magnitude(y, dt_s, f);
    if (a > best.amplitude) best = {a, f};
  }
  double lo = std::max(f_lo_hz, best.frequency_hz - step), hi = std::min(f_hi_hz, best.frequency_hz + step);
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double c = hi - g * (hi - lo), d = lo + g * (hi - lo);
  double fc = hann_magnitude(y, dt_s, c), fd = hann_magnitude(y, dt_s, d);
  for (int it = 0; it < 40; ++it) {
    if (fc > fd) {
      hi = d;
      d = c;
      fd = fc;
      c = hi - g * (hi - lo);
      fc = hann_magnitude(y, dt_s, c);
    } else {
      lo = c;
      c = d;
      fc = fd;
      d = lo + g * (hi - lo);
      fd = hann_magnitude(y, dt_s, d);
    }
  }
  const double f_mid = 0.5 * (lo + hi);
  const double a_mid = hann_magnitude(y, dt_s, f_mid);
  if (a_mid > best.amplitude) best = {a_mid, f_mid};
  return best;
}

FeltForceError felt_force_error(const std::vector<Vec3>& felt_N, const std::vector<Vec3>& true_N, double dt_s,
                                double min_force_N, double window_s, double steady_share) {
  if (felt_N.size() != true_N.size()) {
    throw std::invalid_argument("felt_force_error: " + std::to_string(felt_N.size()) + " felt samples, " +
                                std::to_string(true_N.size()) + " true samples (expected as many)");
  }
  if (!(dt_s > 0.0) || !(window_s >= 0.0)) {
    throw std::invalid_argument("felt_force_error: expected dt_s > 0 and window_s >= 0");
  }
  const std::size_t n = true_N.size();
  const auto w = static_cast<std::size_t>(std::lround(window_s / dt_s));
  std::vector<double> mag(n);
  for (std::size_t i = 0; i < n; ++i) mag[i] = norm(true_N[i]);
  FeltForceError e;
  double sum_err = 0.0, sum_bias = 0.0, sum_true = 0.0;
  for (std::size_t i = w; i + w < n; ++i) {
    bool steady = true;
    for (std::size_t j = i - w; j <= i + w && steady; ++j) {
      steady = mag[j] >= min_force_N && std::abs(mag[j] - mag[i]) <= steady_share * mag[i];
    }
    if (!steady) continue;
    sum_err += distance(felt_N[i], true_N[i]);
    sum_bias += norm(felt_N[i]) - mag[i];
    sum_true += mag[i];
    ++e.samples;
  }
  if (e.samples == 0) {
    throw std::invalid_argument(
        "felt_force_error: no sample in steady contact (true force >= " + std::to_string(min_force_N) +
        " N, steady within " + std::to_string(100.0 * steady_share) + " % over ±" + std::to_string(window_s) + " s)");
  }
  e.error_percent = 100.0 * sum_err / sum_true;
  e.bias_percent = 100.0 * sum_bias / sum_true;
  return e;
}

}  // namespace telemand::eval
