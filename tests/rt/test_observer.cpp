// Oscillation observer (paper, "Oscillation Observer") against independent values: a direct
// Hann-windowed DFT computed here in long double, the analytic Hann response of a bin-centred
// sinusoid, and hand-computed clamp / rate-limit values.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <deque>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

#include "common/alloc_guard.hpp"
#include "telemand/rt/observer.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

namespace {

using telemand::rt::ObserverParams;
using telemand::rt::OscillationObserver;

// X_k = Σ_{n=0}^{N−1} w[n] x[n] e^{−j2πkn/N}, w[n] = 0.5 − 0.5 cos(2πn/N), x[0] the oldest of
// the last N samples (the convention documented in observer.hpp).
std::complex<long double> direct_hann_dft(const std::vector<double>& x, int N, int k) {
  const long double pi = std::numbers::pi_v<long double>;
  std::complex<long double> sum(0.0L, 0.0L);
  const std::size_t start = x.size() - static_cast<std::size_t>(N);
  for (int n = 0; n < N; ++n) {
    const long double w = 0.5L - 0.5L * std::cos(2.0L * pi * n / N);
    const long double phi = -2.0L * pi * static_cast<long double>(k) * n / N;
    sum += w * static_cast<long double>(x[start + static_cast<std::size_t>(n)]) *
           std::complex<long double>(std::cos(phi), std::sin(phi));
  }
  return sum;
}

double rel_error(std::complex<double> got, std::complex<long double> want) {
  const std::complex<long double> g(got.real(), got.imag());
  return static_cast<double>(std::abs(g - want) / std::abs(want));
}

// The default bin (ObserverParams::bin): the paper's 5.7 Hz at N 512, 1 kHz.
constexpr int kDefaultBin = 3;

// A sinusoid of amplitude A at bin k of a length-N window: x(t) = A cos(2πkt/N + phase).
double tone(double A, int k, int N, long t, double phase) {
  return A * std::cos(2.0 * std::numbers::pi * k * static_cast<double>(t % N) / N + phase);
}

ObserverParams params_with(int N, int k) {
  ObserverParams p;
  p.window_length = N;
  p.bin = k;
  return p;
}

TEST(OscillationObserver, WindowedBinMatchesDirectHannDftOfLastNSamples) {
  for (const auto& [N, k] : {std::pair{512, 4}, std::pair{64, 5}, std::pair{1024, 4}}) {
    OscillationObserver obs;
    obs.configure(params_with(N, k));
    std::mt19937_64 rng(42);
    std::normal_distribution<double> noise(0.0, 10.0);
    std::vector<double> xs[3];
    const long total = 3L * N + 77;  // crosses several rebase points
    for (long t = 1; t <= total; ++t) {
      Eigen::Vector3d f(noise(rng), noise(rng) + 5.0, 3.0 * noise(rng));
      for (int a = 0; a < 3; ++a) xs[a].push_back(f[a]);
      obs.update(f);
      // Check just before, at and after a rebase, and in the middle of a block.
      if (t >= N && (t % N == N - 1 || t % N == 0 || t % N == 1 || t % N == N / 2 || t == total)) {
        for (int a = 0; a < 3; ++a) {
          EXPECT_LT(rel_error(obs.windowed_bin(a), direct_hann_dft(xs[a], N, k)), 1e-9)
              << "N " << N << " k " << k << " t " << t << " axis " << a;
        }
      }
    }
  }
}

TEST(OscillationObserver, BinCentredSinusoidGivesAmplitudeTimesNOver4) {
  const int N = 512;
  const double A = 2.0;
  OscillationObserver obs;  // defaults: N 512, k 3, 1 ms
  // The paper's "4th frequency (ca. 5.7 Hz)" counted from DC: k = 3, 3 / (512 · 1 ms) = 5.859375 Hz.
  EXPECT_EQ(obs.params().bin, 3);
  EXPECT_DOUBLE_EQ(obs.bin_frequency_hz(), 5.859375);
  EXPECT_EQ(OscillationObserver::bin_for_frequency(5.7, 512, 1e-3), 3);     // round(2.918)
  EXPECT_EQ(OscillationObserver::bin_for_frequency(7.8125, 512, 1e-3), 4);  // the former default
  EXPECT_EQ(OscillationObserver::bin_for_frequency(5.7, 1024, 1e-3), 6);    // round(5.837)
  for (long t = 0; t < 3 * N; ++t) {
    obs.update(Eigen::Vector3d(tone(A, kDefaultBin, N, t, 0.3), 0.0, 0.0));
    if (t >= N - 1) {
      // Hann coherent gain 0.5 times the N/2 of a real cosine's positive-frequency half.
      ASSERT_NEAR(obs.amplitude().x(), A * N / 4.0, 1e-9 * A * N) << "t " << t;
      ASSERT_NEAR(obs.amplitude().y(), 0.0, 1e-12);
      ASSERT_NEAR(obs.v(), A * N / 4.0, 1e-9 * A * N);
    }
  }
}

TEST(OscillationObserver, HannLeakageOfBinCentredToneIntoNeighbours) {
  // Analytic Hann response at integer offsets from the tone: ±1 bin → −0.25 of N/2 → A·N/8;
  // ±2 bins and beyond → exactly 0 (the periodic Hann window has three non-zero DFT taps).
  const int N = 512;
  const double A = 3.0;
  for (const auto& [bin, expected] : {std::pair{3, A * N / 8.0}, std::pair{5, A * N / 8.0}, std::pair{6, 0.0},
                                      std::pair{2, 0.0}, std::pair{9, 0.0}}) {
    OscillationObserver obs;
    obs.configure(params_with(N, bin));
    for (long t = 0; t < 2 * N + 100; ++t) obs.update(Eigen::Vector3d(0.0, 0.0, tone(A, 4, N, t, -1.1)));
    EXPECT_NEAR(obs.amplitude().z(), expected, 1e-9 * A * N) << "bin " << bin;
  }
}

TEST(OscillationObserver, VIsEuclideanNormOverAxes) {
  const int N = 512;
  const double a = 1.5, b = 2.0;
  OscillationObserver obs;
  for (long t = 0; t < 2 * N + 33; ++t) {
    obs.update(Eigen::Vector3d(tone(a, kDefaultBin, N, t, 0.0), tone(b, kDefaultBin, N, t, 2.0), 0.0));
  }
  EXPECT_NEAR(obs.amplitude().x(), 128.0 * a, 1e-8);
  EXPECT_NEAR(obs.amplitude().y(), 128.0 * b, 1e-8);
  EXPECT_NEAR(obs.v(), 128.0 * 2.5, 1e-8);  // 128 · sqrt(1.5² + 2²)
  // 320 lies between 163 and 500: target 1 − (320 − 163) / 337.
  EXPECT_NEAR(obs.target_beta(obs.v()), 1.0 - 157.0 / 337.0, 1e-10);
}

TEST(OscillationObserver, AmplitudeScaleAppliesBeforeThresholds) {
  ObserverParams p;
  p.amplitude_scale = 1.0 / 512.0;  // the paper's plot units
  OscillationObserver obs;
  obs.configure(p);
  for (long t = 0; t < 1024; ++t) obs.update(Eigen::Vector3d(tone(4.0, kDefaultBin, 512, t, 0.0), 0.0, 0.0));
  EXPECT_NEAR(obs.v(), 1.0, 1e-10);  // 4 · 512 / 4 / 512
}

TEST(OscillationObserver, ClampAndScaleOfTarget) {
  OscillationObserver obs;
  EXPECT_EQ(obs.target_beta(0.0), 1.0);
  EXPECT_EQ(obs.target_beta(100.0), 1.0);
  EXPECT_EQ(obs.target_beta(163.0), 1.0);
  EXPECT_NEAR(obs.target_beta(247.25), 0.75, 1e-12);  // 163 + 337/4
  EXPECT_NEAR(obs.target_beta(331.5), 0.5, 1e-12);    // midpoint
  EXPECT_NEAR(obs.target_beta(415.75), 0.25, 1e-12);
  EXPECT_EQ(obs.target_beta(500.0), 0.0);
  EXPECT_EQ(obs.target_beta(10000.0), 0.0);
  EXPECT_EQ(obs.target_beta(std::nan("")), 1.0);
}

TEST(OscillationObserver, RateLimitFullRemovalTakes800AndRestore1700Samples) {
  OscillationObserver obs;
  for (int i = 1; i <= 800; ++i) {
    const double beta = obs.apply_v(1000.0);
    ASSERT_NEAR(beta, 1.0 - i / 800.0, 1e-12) << "removal sample " << i;
    if (i < 800) {
      ASSERT_GT(beta, 0.0) << i;
    }
  }
  EXPECT_EQ(obs.beta(), 0.0);
  EXPECT_EQ(obs.apply_v(1000.0), 0.0);
  for (int i = 1; i <= 1700; ++i) {
    const double beta = obs.apply_v(0.0);
    ASSERT_NEAR(beta, i / 1700.0, 1e-12) << "restore sample " << i;
    if (i < 1700) {
      ASSERT_LT(beta, 1.0) << i;
    }
  }
  EXPECT_EQ(obs.beta(), 1.0);
  // Toward an intermediate target: limited, then exactly the target.
  for (int i = 0; i < 200; ++i) obs.apply_v(331.5);  // target 0.5, reached after 400
  EXPECT_NEAR(obs.beta(), 0.75, 1e-12);
  for (int i = 0; i < 300; ++i) obs.apply_v(331.5);
  EXPECT_DOUBLE_EQ(obs.beta(), 0.5);
}

TEST(OscillationObserver, StepOfStrongOscillationEndToEnd) {
  const int N = 512;
  OscillationObserver obs;
  long first_below = -1, first_zero = -1;
  long t = 0;
  for (; t < 3000; ++t) {  // |X_4| = 128 · 100 ≫ 500
    const double beta = obs.update(Eigen::Vector3d(tone(100.0, kDefaultBin, N, t, 0.0), 0.0, 0.0));
    if (beta < 1.0 && first_below < 0) first_below = t;
    if (beta == 0.0 && first_zero < 0) first_zero = t;
  }
  ASSERT_GE(first_below, 0);
  ASSERT_GE(first_zero, 0);
  EXPECT_NEAR(static_cast<double>(first_zero - first_below + 1), 800.0, 1.0);  // 0.8 s
  long first_above = -1, first_one = -1;
  for (long s = 0; s < 4000; ++s) {
    const double beta = obs.update(Eigen::Vector3d::Zero());
    if (beta > 0.0 && first_above < 0) first_above = s;
    if (beta == 1.0 && first_one < 0) first_one = s;
  }
  ASSERT_GE(first_above, 0);
  ASSERT_GE(first_one, 0);
  EXPECT_NEAR(static_cast<double>(first_one - first_above + 1), 1700.0, 1.0);  // 1.7 s
}

TEST(OscillationObserver, DisabledKeepsBetaOneButObserves) {
  ObserverParams p;
  p.enabled = false;
  OscillationObserver obs;
  obs.configure(p);
  for (long t = 0; t < 2000; ++t) {
    ASSERT_EQ(obs.update(Eigen::Vector3d(tone(100.0, kDefaultBin, 512, t, 0.0), 0.0, 0.0)), 1.0);
  }
  EXPECT_NEAR(obs.v(), 12800.0, 1e-6);
}

TEST(OscillationObserver, LongRunErrorStaysBounded) {
  // 2·10^6 samples (33 min at 1 kHz) of large noise with an offset, then a small tone at the default bin.
  const int N = 512;
  OscillationObserver obs;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 200.0);
  std::deque<double> last;  // the last N x-samples, for the direct DFT
  const long kNoise = 2'000'000;
  for (long t = 0; t < kNoise; ++t) {
    const double x = 50.0 + noise(rng);
    obs.update(Eigen::Vector3d(x, -x, 0.5 * x));
    last.push_back(x);
    if (last.size() > static_cast<std::size_t>(N)) last.pop_front();
  }
  const std::vector<double> window(last.begin(), last.end());
  EXPECT_LT(rel_error(obs.windowed_bin(0), direct_hann_dft(window, N, kDefaultBin)), 1e-9);
  const double A = 0.5;  // |X_3| = 64, far below the noise's ~1e3
  for (long t = 0; t < 2 * N + 211; ++t) {
    obs.update(Eigen::Vector3d(tone(A, kDefaultBin, N, t, 0.7), 0.0, 0.0));
  }
  EXPECT_NEAR(obs.amplitude().x(), A * N / 4.0, 1e-9 * A * N);
  EXPECT_NEAR(obs.amplitude().y(), 0.0, 1e-9 * A * N);
  EXPECT_NEAR(obs.amplitude().z(), 0.0, 1e-9 * A * N);
}

TEST(OscillationObserver, RebaseForgetsASpikeWithinTwoWindows) {
  // A plain sliding DFT keeps the rounding residue of a huge sample (~1e15 · eps · N ≈ 0.1 here)
  // forever after it has left the window; the rebase replaces the bins by a direct sum of a
  // block that no longer contains it, at the latest 2N samples after the spike.
  const int N = 512;
  const double A = 1.0;
  OscillationObserver obs;
  long t = 0;
  for (; t < 700; ++t) obs.update(Eigen::Vector3d(tone(A, kDefaultBin, N, t, 0.2), 0.0, 0.0));
  obs.update(Eigen::Vector3d(1e15, 1e15, -1e15));
  ++t;
  for (long end = t + 2 * N; t < end; ++t) obs.update(Eigen::Vector3d(tone(A, kDefaultBin, N, t, 0.2), 0.0, 0.0));
  EXPECT_NEAR(obs.amplitude().x(), A * N / 4.0, 1e-9 * A * N);
  EXPECT_NEAR(obs.amplitude().y(), 0.0, 1e-9 * A * N);
  EXPECT_NEAR(obs.amplitude().z(), 0.0, 1e-9 * A * N);
}

TEST(OscillationObserver, NonFiniteSamplesCountAsZero) {
  OscillationObserver obs;
  for (long t = 0; t < 700; ++t) {
    const double x = (t == 300) ? std::nan("") : tone(1.0, kDefaultBin, 512, t, 0.0);
    obs.update(Eigen::Vector3d(x, t == 301 ? INFINITY : 0.0, 0.0));
    ASSERT_TRUE(std::isfinite(obs.v()));
    ASSERT_TRUE(std::isfinite(obs.beta()));
  }
  EXPECT_EQ(obs.nonfinite_samples(), 2u);
}

TEST(OscillationObserver, ConfigureRejectsBadParams) {
  OscillationObserver obs;
  auto rejects = [&](auto mutate, const char* field) {
    ObserverParams p;
    mutate(p);
    try {
      obs.configure(p);
      ADD_FAILURE() << field << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  rejects([](ObserverParams& p) { p.window_length = 2048; }, "window_length");
  rejects([](ObserverParams& p) { p.window_length = 2; }, "window_length");
  rejects([](ObserverParams& p) { p.bin = 0; }, "bin");
  rejects([](ObserverParams& p) { p.bin = 256; }, "bin");
  rejects([](ObserverParams& p) { p.v_max = 100.0; }, "v_max");
  rejects([](ObserverParams& p) { p.v_min = -1.0; }, "v_min");
  rejects([](ObserverParams& p) { p.amplitude_scale = 0.0; }, "amplitude_scale");
  rejects([](ObserverParams& p) { p.removal_time_s = -1.0; }, "removal_time_s");
  rejects([](ObserverParams& p) { p.restore_time_s = NAN; }, "restore_time_s");
  rejects([](ObserverParams& p) { p.sample_period_s = 0.0; }, "sample_period_s");
}

TEST(OscillationObserver, UpdateAllocatesNothing) {
  if (!telemand::test::AllocGuard::kActive) GTEST_SKIP() << "allocation counting off under sanitizers";
  OscillationObserver obs;
  obs.configure(ObserverParams{});
  double sum = 0.0;
  {
    telemand::test::AllocGuard guard;
    obs.reset();
    for (long t = 0; t < 5000; ++t) {
      sum += obs.update(Eigen::Vector3d(tone(3.0, kDefaultBin, 512, t, 0.0), 1.0, -2.0));
      sum += obs.v() + obs.amplitude().sum() + obs.windowed_bin(2).real();
    }
    EXPECT_EQ(guard.allocations(), 0u);
  }
  EXPECT_TRUE(std::isfinite(sum));
}

TEST(OscillationObserver, BenchmarkUpdateThreeAxes) {
  OscillationObserver obs;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<Eigen::Vector3d> in(4096);
  for (auto& f : in) f = Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  const int kIters = 1'000'000;
  double sum = 0.0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < kIters; ++i) sum += obs.update(in[static_cast<std::size_t>(i) & 4095]) + obs.v();
  const auto t1 = std::chrono::steady_clock::now();
  const double ns = std::chrono::duration<double, std::nano>(t1 - t0).count() / kIters;
  std::printf("[ bench    ] OscillationObserver::update (3 axes, N 512): %.1f ns/call\n", ns);
  EXPECT_TRUE(std::isfinite(sum));  // printed, not asserted (noisy VM)
}

}  // namespace
