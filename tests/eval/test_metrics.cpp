// The evaluation metrics (docs/metrics.md) on signals whose answer is known by construction or by
// hand: a known delay gives the known shift, a known spring the known stiffness, a known sinusoid
// the known amplitude, a known force scale the known error.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "telemand/eval/metrics.hpp"

using namespace telemand::eval;

namespace {
constexpr double kDt = 0.001;

// A 1-D sinusoid command: x = A sin(2π f t), y = z = 0.
std::vector<Vec3> sine_command(std::size_t n, double a, double f_hz, double delay_s) {
  std::vector<Vec3> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = {a * std::sin(2.0 * M_PI * f_hz * (static_cast<double>(i) * kDt - delay_s)), 0, 0};
  return v;
}
}  // namespace

TEST(TemporalShift, WholeSampleDelayIsFoundAndTheUnshiftedErrorIsTheAnalyticOne) {
  // 4200 samples, shifts 0..200: the 4000 compared samples are two whole periods of 0.5 Hz.
  const double a = 0.1, f = 0.5, tau = 0.044;
  const auto cmd = sine_command(4200, a, f, 0.0);
  const auto hand = sine_command(4200, a, f, tau);  // the hand 44 ms behind
  const ShiftCurve c = temporal_shift_latency(cmd, hand, kDt, 0.2);
  ASSERT_EQ(c.shift_s.size(), 201u);
  EXPECT_EQ(c.samples, 4000u);
  EXPECT_NEAR(c.latency_s, 0.044, 1e-5);
  EXPECT_NEAR(c.min_error_m, 0.0, 1e-12);
  // |s(t) - s(t - τ)| = 2A |sin(ωτ/2)| |cos(ω(t - τ/2))|, whose mean over whole periods is
  // 2A sin(ωτ/2) · 2/π = 0.2 · sin(0.0691150) · 0.6366198 = 8.7929 mm.
  EXPECT_NEAR(c.unshifted_error_m, 0.2 * std::sin(M_PI * f * tau) * 2.0 / M_PI, 1e-6);
  EXPECT_NEAR(c.unshifted_error_m, 0.0087929, 1e-6);
}

TEST(TemporalShift, HalfSampleDelayIsInterpolated) {
  // 12.5 ms: the curve is a V with equal values at 12 and 13 ms; the parabola's vertex is 12.5 ms.
  const auto cmd = sine_command(4200, 0.1, 0.5, 0.0);
  const auto hand = sine_command(4200, 0.1, 0.5, 0.0125);
  const ShiftCurve c = temporal_shift_latency(cmd, hand, kDt, 0.2);
  EXPECT_NEAR(c.latency_s, 0.0125, 2e-5);
}

TEST(TemporalShift, ThreeDimensionalMotionAndNoDelay) {
  std::vector<Vec3> cmd(3000);
  for (std::size_t i = 0; i < cmd.size(); ++i) {
    const double t = static_cast<double>(i) * kDt;
    cmd[i] = {0.1 * std::sin(2.0 * t), 0.05 * std::cos(3.0 * t), 0.02 * t};
  }
  const ShiftCurve c = temporal_shift_latency(cmd, cmd, kDt, 0.1);
  EXPECT_EQ(c.latency_s, 0.0);
  EXPECT_EQ(c.unshifted_error_m, 0.0);
  EXPECT_GT(c.mean_error_m[100], 0.0);
}

TEST(TemporalShift, InconsistentInputIsRefused) {
  const auto cmd = sine_command(100, 0.1, 0.5, 0.0);
  EXPECT_THROW(temporal_shift_latency(cmd, sine_command(99, 0.1, 0.5, 0.0), kDt), std::invalid_argument);
  EXPECT_THROW(temporal_shift_latency(cmd, cmd, kDt, 0.2), std::invalid_argument);  // 100 samples <= 200 shifts
  EXPECT_THROW(temporal_shift_latency(cmd, cmd, 0.0), std::invalid_argument);
}

TEST(DisplayedStiffness, KnownSpringsGiveTheirStiffness) {
  for (const double k : {200.0, 1000.0, 5000.0}) {
    // Penetration -5 .. +20 mm; no force before the surface (x < 0), k x after it.
    std::vector<double> x, f;
    for (int i = 0; i <= 2500; ++i) {
      const double xi = -0.005 + 1e-5 * i;
      x.push_back(xi);
      f.push_back(xi > 0.0 ? k * xi : 0.0);
    }
    const StiffnessFit fit = displayed_stiffness(x, f, 1.0);
    EXPECT_NEAR(fit.stiffness_N_m, k, 1e-9 * k) << k;
    EXPECT_NEAR(fit.intercept_N, 0.0, 1e-9) << k;
    EXPECT_NEAR(fit.r2, 1.0, 1e-12) << k;
    // Samples above 1 N: x > 1/k, up to 20 mm in steps of 0.01 mm.
    EXPECT_NEAR(static_cast<double>(fit.samples), (0.020 - 1.0 / k) / 1e-5, 1.0) << k;
  }
}

TEST(DisplayedStiffness, OffsetSurfaceAndNoiseKeepTheSlope) {
  // Surface at 15 mm of a 0..30 mm sweep, k = 1000 N/m, zero-mean deterministic noise of 0.2 N:
  // slope within 1 %.
  std::vector<double> x, f;
  for (int i = 0; i < 3000; ++i) {
    const double xi = 1e-5 * i;
    x.push_back(xi);
    f.push_back((xi > 0.015 ? 1000.0 * (xi - 0.015) : 0.0) + 0.2 * std::sin(1.7 * i));
  }
  const StiffnessFit fit = displayed_stiffness(x, f, 1.0);
  EXPECT_NEAR(fit.stiffness_N_m, 1000.0, 10.0);
  EXPECT_NEAR(fit.intercept_N, -15.0, 0.2);  // 1000 N/m · -15 mm
  // Without the onset the pre-contact half flattens the slope: for x uniform on [0, L] and
  // f = k max(0, x - L/2), cov(x, f) = k L²/24 and var(x) = L²/12, so the slope is k/2.
  EXPECT_NEAR(displayed_stiffness(x, f, -1e9).stiffness_N_m, 500.0, 10.0);
}

TEST(DisplayedStiffness, TooFewContactSamplesAreRefused) {
  EXPECT_THROW(displayed_stiffness({0.0, 0.001}, {0.0, 0.5}, 1.0), std::invalid_argument);
  EXPECT_THROW(displayed_stiffness({0.001, 0.001}, {2.0, 3.0}, 1.0), std::invalid_argument);
  EXPECT_THROW(displayed_stiffness({0.0}, {2.0, 3.0}, 1.0), std::invalid_argument);
}

TEST(BandAmplitude, KnownSinusoidOnATrendGivesItsAmplitudeAndFrequency) {
  // 0.8 at 5.7 Hz (11.4 cycles in 2 s, not on a bin), offset and trend removed by the detrend, a
  // larger 50 Hz component outside the band.
  std::vector<double> x(2000);
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double t = static_cast<double>(i) * kDt;
    x[i] = 0.8 * std::sin(2.0 * M_PI * 5.7 * t + 0.3) + 0.5 + 2.0 * t + 2.0 * std::sin(2.0 * M_PI * 50.0 * t);
  }
  const BandPeak p = band_amplitude(x, kDt, 2.0, 30.0);
  EXPECT_NEAR(p.amplitude, 0.8, 0.008);
  EXPECT_NEAR(p.frequency_hz, 5.7, 0.02);
}

TEST(BandAmplitude, LargestOfTwoInBandAndOnABin) {
  // 0.3 at 12 Hz and 0.5 at 20 Hz, 1 s (both on bins): 0.5 at 20 Hz.
  std::vector<double> x(1000);
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double t = static_cast<double>(i) * kDt;
    x[i] = 0.3 * std::sin(2.0 * M_PI * 12.0 * t) + 0.5 * std::cos(2.0 * M_PI * 20.0 * t);
  }
  const BandPeak p = band_amplitude(x, kDt);
  EXPECT_NEAR(p.amplitude, 0.5, 0.005);
  EXPECT_NEAR(p.frequency_hz, 20.0, 0.02);
  // Only the lower one in a band that excludes 20 Hz.
  const BandPeak q = band_amplitude(x, kDt, 2.0, 15.0);
  EXPECT_NEAR(q.amplitude, 0.3, 0.003);
  EXPECT_NEAR(q.frequency_hz, 12.0, 0.02);
}

TEST(BandAmplitude, BadBandIsRefused) {
  const std::vector<double> x(100, 1.0);
  EXPECT_THROW(band_amplitude(x, kDt, 10.0, 600.0), std::invalid_argument);  // Nyquist 500 Hz
  EXPECT_THROW(band_amplitude(x, kDt, 30.0, 2.0), std::invalid_argument);
  EXPECT_THROW(band_amplitude(std::vector<double>(4, 1.0), kDt), std::invalid_argument);
  // A constant has no amplitude.
  EXPECT_NEAR(band_amplitude(x, kDt).amplitude, 0.0, 1e-12);
}

TEST(FeltForce, FivePercentTooStrongInSteadyContactRampsExcluded) {
  // True force along z: ramp 0 -> 10 N over 550 samples, 10 N for 1000, ramp down over 550.
  // Felt: 1.05 x true on the plateau, 0 on the ramps (which must not count).
  std::vector<Vec3> felt, truth;
  for (int j = 0; j < 2100; ++j) {
    const double f = j < 550 ? 10.0 * j / 550.0 : j < 1550 ? 10.0 : 10.0 * (2100 - j) / 550.0;
    const bool plateau = j >= 550 && j < 1550;
    truth.push_back({0.0, 0.0, f});
    felt.push_back({0.0, 0.0, plateau ? 1.05 * f : 0.0});
  }
  // steady_share 0.15: a sample counts when its ±100 samples stay within 1.5 N of it and above
  // 2 N. The ramps change 1.82 N per 100 samples: none counts. On the plateau, i - 100 must reach
  // 8.5 N or more (j >= 468, 10·468/550 = 8.509 N) and i + 100 likewise (j <= 1632): i in 568..1532.
  const FeltForceError e = felt_force_error(felt, truth, kDt, 2.0, 0.1, 0.15);
  EXPECT_EQ(e.samples, 965u);
  EXPECT_NEAR(e.error_percent, 5.0, 1e-9);
  EXPECT_NEAR(e.bias_percent, 5.0, 1e-9);
}

TEST(FeltForce, WeakerAndTurnedFeltForce) {
  // Felt 0.9 x true in magnitude and turned by 90° (x instead of z): |felt - true| = sqrt(0.81 + 1)
  // x 10 N: error 134.5 %, bias -10 %.
  std::vector<Vec3> felt(1000, Vec3{9.0, 0.0, 0.0}), truth(1000, Vec3{0.0, 0.0, 10.0});
  const FeltForceError e = felt_force_error(felt, truth, kDt);
  EXPECT_EQ(e.samples, 800u);  // 100 .. 899: the window needs 100 samples each side
  EXPECT_NEAR(e.error_percent, 100.0 * std::sqrt(1.81), 1e-9);
  EXPECT_NEAR(e.bias_percent, -10.0, 1e-9);
  // No contact: refused.
  EXPECT_THROW(felt_force_error(felt, std::vector<Vec3>(1000, Vec3{0, 0, 1.0}), kDt), std::invalid_argument);
}
