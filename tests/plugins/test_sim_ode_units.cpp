// Unit tests of sim_ode internals compiled into this test: the F/T sensor electronics model
// (Butterworth low-pass against its analytic response, sample rate, bias, noise) and the option
// parser. (c) of the sim_ode test list.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "telemand/sim_ode/ft_sensor_model.hpp"
#include "telemand/sim_ode/options.hpp"

namespace telemand::sim_ode {
namespace {

FtOptions ideal(double lowpass_hz = 15.0) {
  FtOptions o;
  o.lowpass_hz = lowpass_hz;
  o.noise_scale = 0.0;
  o.bias = false;
  o.resolution = {0.0, 0.0};
  return o;
}

// Step response of the continuous 2nd-order Butterworth low-pass (zeta = 1/sqrt 2):
// y(t) = 1 - exp(-zeta w t) (cos(wd t) + zeta / sqrt(1 - zeta^2) sin(wd t)), wd = w sqrt(1 - zeta^2).
double butterworth_step(double t, double fc) {
  const double w = 2.0 * std::numbers::pi * fc;
  const double zeta = 1.0 / std::numbers::sqrt2;
  const double wd = w * std::sqrt(1.0 - zeta * zeta);
  return 1.0 - std::exp(-zeta * w * t) * (std::cos(wd * t) + zeta / std::sqrt(1.0 - zeta * zeta) * std::sin(wd * t));
}

TEST(FtSensorModel, LowPassStepResponseMatchesTheAnalyticButterworth) {
  FtSensorModel m;
  m.configure(ideal(15.0), 1);
  Vector6 zero = Vector6::Zero(), unit = Vector6::Ones();
  std::uint64_t t = 0;
  // At rest (the filter starts in steady state), then a unit step at t = 100 ms.
  for (; t < 100'000'000; t += 1'000'000) m.update(t, zero);
  const std::uint64_t t_step = t;
  double max_err = 0.0, y_63 = -1.0;
  for (; t < t_step + 200'000'000; t += 1'000'000) {
    if (!m.update(t, unit)) continue;
    // The input sequence is 0, 0.5 (the 2-sample mean straddling the step), 1, ...; the bilinear
    // transform treats the input as piecewise linear between samples, i.e. as a ramp centred on
    // the sample at t_step: compare against a continuous step at t_step.
    const double t_rel = static_cast<double>(t - t_step) * 1e-9;
    const double y = m.sample().F_sensor[2];
    max_err = std::max(max_err, std::abs(y - butterworth_step(t_rel, 15.0)));
    if (y_63 < 0 && y >= 1.0 - std::exp(-1.0)) y_63 = t_rel;
  }
  EXPECT_LT(max_err, 0.015);
  RecordProperty("max_err", std::to_string(max_err));
  std::printf("step response: max deviation from the analytic Butterworth %.4f, 63%% at %.2f ms\n", max_err, y_63 * 1e3);
  EXPECT_NEAR(m.sample().F_sensor[0], 1.0, 1e-5);  // unit DC gain
  // The analytic response reaches 63 % at 1.93 / w = 20.4 ms... solve numerically:
  double t63 = 0.0;
  while (butterworth_step(t63, 15.0) < 1.0 - std::exp(-1.0)) t63 += 1e-5;
  EXPECT_NEAR(y_63, t63, 2.5e-3);
}

TEST(FtSensorModel, MinusThreeDecibelsAtTheCutoff) {
  FtSensorModel m;
  m.configure(ideal(15.0), 1);
  double peak = 0.0;
  for (std::uint64_t k = 0; k < 4000; ++k) {
    const double t = static_cast<double>(k) * 1e-3;
    Vector6 x = Vector6::Constant(std::sin(2 * std::numbers::pi * 15.0 * t));
    if (m.update(k * 1'000'000, x) && t > 2.0) peak = std::max(peak, std::abs(m.sample().F_sensor[0]));
  }
  // The 2-sample average before the filter adds cos(pi * 15 Hz * 1 ms) = 0.9989.
  EXPECT_NEAR(peak, std::sqrt(0.5) * std::cos(std::numbers::pi * 15.0 * 1e-3), 0.01);
}

TEST(FtSensorModel, SamplesAt500HzWithIncreasingSequence) {
  FtSensorModel m;
  m.configure(ideal(), 1);
  int samples = 0;
  std::uint64_t last_stamp = 0, last_seq = 0;
  for (std::uint64_t t = 1'000'000; t <= 1'000'000'000; t += 1'000'000) {
    if (!m.update(t, Vector6::Zero())) continue;
    ++samples;
    if (samples > 1) {
      EXPECT_EQ(m.sample().stamp_ns - last_stamp, 2'000'000u);
    }
    EXPECT_EQ(m.sample().seq, last_seq + 1);
    last_stamp = m.sample().stamp_ns;
    last_seq = m.sample().seq;
  }
  EXPECT_EQ(samples, 500);
}

TEST(FtSensorModel, BiasNoiseAndQuantisation) {
  FtOptions o = ideal();
  o.bias = true;
  o.bias_offset_std = {0.0, 0.0};
  o.bias_drift_std = {0.0, 0.0};
  o.noise_scale = 1.0;
  o.resolution = {1e-4, 1e-5};
  FtSensorModel m;
  m.configure(o, 42);
  Vector6 load;
  load << 1.0, -2.0, -7.0, 0.1, 0.2, -0.05;
  Vector6 sum = Vector6::Zero(), sum2 = Vector6::Zero();
  int n = 0;
  for (std::uint64_t t = 0; t < 20'000'000'000; t += 1'000'000) {
    if (!m.update(t, load)) continue;
    Vector6 y;
    for (int i = 0; i < 6; ++i) {
      y(i) = m.sample().F_sensor[i];
      const double res = i < 3 ? 1e-4 : 1e-5;
      EXPECT_NEAR(std::round(y(i) / res) * res, y(i), 1e-12);
    }
    sum += y;
    sum2 += y.cwiseProduct(y);
    ++n;
  }
  const Vector6 mean = sum / n;
  const Vector6 var = sum2 / n - mean.cwiseProduct(mean);
  for (int i = 0; i < 6; ++i) {
    const double expected_mean = load(i) + o.bias_nominal[static_cast<std::size_t>(i)];
    const double sigma = o.noise_std[static_cast<std::size_t>(i)];
    EXPECT_NEAR(mean(i), expected_mean, 5 * sigma / std::sqrt(n)) << i;
    EXPECT_NEAR(std::sqrt(var(i)), sigma, 0.05 * sigma) << i;
  }
}

TEST(FtSensorModel, BiasOffsetIsDrawnPerStartFromTheSeed) {
  FtOptions o = ideal();
  o.bias = true;
  FtSensorModel a, b, c;
  a.configure(o, 7);
  b.configure(o, 7);
  c.configure(o, 8);
  EXPECT_EQ(a.bias(), b.bias());
  EXPECT_NE(a.bias(), c.bias());
  Vector6 nominal;
  for (int i = 0; i < 6; ++i) nominal(i) = o.bias_nominal[static_cast<std::size_t>(i)];
  EXPECT_GT((a.bias() - nominal).head<3>().norm(), 1e-3);
  EXPECT_LT((a.bias() - nominal).head<3>().norm(), 6.0 * o.bias_offset_std[0]);
}

std::string option_error(const std::string& yaml) {
  try {
    parse_options(yaml);
  } catch (const OptionError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(SimOptions, EmptyTextGivesDefaults) {
  const SimOptions o = parse_options("");
  EXPECT_DOUBLE_EQ(o.world.step_s, 0.001);
  EXPECT_DOUBLE_EQ(o.contact.stiffness_N_m, 2e5);
  EXPECT_DOUBLE_EQ(o.ft.lowpass_hz, 15.0);
  EXPECT_DOUBLE_EQ(o.ft.noise_std[2], 0.15);
  EXPECT_DOUBLE_EQ(o.human.K_t_N_m, 400.0);
  EXPECT_DOUBLE_EQ(o.avatar_world.root_xyz_m.z(), 1.10);
  EXPECT_DOUBLE_EQ(o.avatar_world.vase.mass_kg, 0.4);
}

TEST(SimOptions, ValuesAreRead) {
  const SimOptions o = parse_options(R"(
contact: {stiffness_N_m: 1.0e5, mu: 0.5}
ft_sensor: {noise_std: [1, 2, 3, 4, 5, 6], bias: false}
avatar_world:
  table: {top_z_m: -0.5, center_xy_m: [0.6, 0.0]}
  vase: {xy_m: [0.5, 0.1], enabled: false}
virtual_human: {K_t_N_m: 300, hands: {op_a: right}}
)");
  EXPECT_DOUBLE_EQ(o.contact.stiffness_N_m, 1e5);
  EXPECT_DOUBLE_EQ(o.contact.mu, 0.5);
  EXPECT_DOUBLE_EQ(o.ft.noise_std[5], 6.0);
  EXPECT_FALSE(o.ft.bias);
  ASSERT_TRUE(o.avatar_world.table.top_z_m.has_value());
  EXPECT_DOUBLE_EQ(*o.avatar_world.table.top_z_m, -0.5);
  EXPECT_DOUBLE_EQ(o.avatar_world.table.center_xy_m->x(), 0.6);
  EXPECT_FALSE(o.avatar_world.vase.enabled);
  EXPECT_DOUBLE_EQ(o.avatar_world.vase.xy_m->y(), 0.1);
  EXPECT_DOUBLE_EQ(o.human.K_t_N_m, 300.0);
  EXPECT_EQ(o.human.hand_of.at("op_a"), "right");
}

// (h) Bad options: the error names the key, what was expected and what was found.
TEST(SimOptions, ErrorsNameTheKey) {
  struct Case {
    const char* yaml;
    const char* expected;
  };
  const Case cases[] = {
      {"contact:\n  stifness_N_m: 1\n",
       "sim_ode options:2:3: contact.stifness_N_m: unknown key; did you mean 'stiffness_N_m'?"},
      {"contakt: {}\n", "sim_ode options:1:1: contakt: unknown key"},
      {"contact: {mu: abc}\n", "sim_ode options:1:15: contact.mu: expected a finite number in [0, 10], found \"abc\""},
      {"contact: {mu: -1}\n", "contact.mu: expected a finite number in [0, 10], found \"-1\""},
      {"contact: 3\n", "sim_ode options:1:10: contact: expected a map of keys, found \"3\""},
      {"arm: {friction: coulomb}\n", "arm.friction: expected one of auto, gaz, viscous, none, found \"coulomb\""},
      {"ft_sensor: {noise_std: [1, 2]}\n",
       "ft_sensor.noise_std: expected a list of 6 finite numbers in [0, 100], found a list of 2 entries"},
      {"ft_sensor: {noise_std: [1, 2, 3, x, 5, 6]}\n",
       "ft_sensor.noise_std[3]: expected a finite number in [0, 100], found \"x\""},
      {"ft_sensor: {bias: maybe}\n", "ft_sensor.bias: expected true or false, found \"maybe\""},
      {"ft_sensor: {lowpass_hz: 300}\n",
       "ft_sensor.lowpass_hz: expected a number below half of ft_sensor.rate_hz (250)"},
      {"avatar_world: {table: {size_xy_m: [1]}}\n",
       "avatar_world.table.size_xy_m: expected a list of 2 finite numbers in [0.01, 20]"},
      {"avatar_world: {vase: {colour: red}}\n", "avatar_world.vase.colour: unknown key"},
      {"avatar_world: {hole_part: {size_m: [0.05, 0.06, 0.04]}}\n",
       "avatar_world.hole_part.size_m: expected [outer side, hole side, height]"},
      {"virtual_human: {hands: {op_a: middle}}\n",
       "virtual_human.hands.op_a: expected one of left, right, found \"middle\""},
      {"world: {max_substeps: 2.5}\n", "world.max_substeps: expected an integer in [1, 1000], found \"2.5\""},
      {"[1, 2]\n", "sim_ode options:1:1: (top level): expected a map of keys, found a list of 2 entries"},
      {"contact: {mu: [}\n", "expected valid YAML, found a syntax error"},
  };
  for (const Case& c : cases) {
    const std::string msg = option_error(c.yaml);
    EXPECT_NE(msg.find(c.expected), std::string::npos) << "yaml: " << c.yaml << "message: " << msg;
  }
}

}  // namespace
}  // namespace telemand::sim_ode
