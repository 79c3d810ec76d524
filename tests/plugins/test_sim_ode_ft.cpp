// sim_ode wrist F/T sensor through the plugin: (b) a resting hand reads its weight m g and the
// moment c x m g, computed here from the URDF's hand inertial; bias; (c) 500 Hz and noise std.
#include <gtest/gtest.h>
#include <unistd.h>
#include <urdf_parser/urdf_parser.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "sim_test_util.hpp"

namespace telemand::test {
namespace {

struct Load {
  double m_kg = 0.0;
  Eigen::Vector3d c_sensor = Eigen::Vector3d::Zero();  // CoM in the sensor (ft_link) frame
};

Eigen::Isometry3d pose(const urdf::Pose& p) {
  double x, y, z, w;
  p.rotation.getQuaternion(x, y, z, w);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(w, x, y, z).toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return T;
}

// The load the sensor carries: the one link with mass below ft_link (joint origin * inertial
// origin), read from the URDF with urdfdom.
Load hand_load(const std::string& urdf, const std::string& ft_link, const std::string& hand_link) {
  const auto model = urdf::parseURDFFile(urdf);
  const auto hand = model->getLink(hand_link);
  EXPECT_EQ(hand->parent_joint->parent_link_name, ft_link);
  Load l;
  l.m_kg = hand->inertial->mass;
  l.c_sensor = pose(hand->parent_joint->parent_to_joint_origin_transform) * pose(hand->inertial->origin).translation();
  return l;
}

// Sensor orientation in the root frame from the host's arm model (not from the simulation).
Eigen::Matrix3d R_root_sensor(const SimConfig& cfg, std::size_t i, const double* q) {
  auto model = cfg.model(i);
  Eigen::Isometry3d T_root_hand;
  model->fk(joint_vec(q, model->n_joints()), T_root_hand);
  return (T_root_hand * model->T_hand_sensor()).linear();
}

Eigen::Matrix<double, 6, 1> expected_reading(const Load& l, const Eigen::Matrix3d& R_root_sensor) {
  const Eigen::Vector3d g_s = R_root_sensor.transpose() * Eigen::Vector3d(0, 0, -9.81);
  Eigen::Matrix<double, 6, 1> W;
  W << l.m_kg * g_s, l.c_sensor.cross(l.m_kg * g_s);
  return W;
}

void check_resting_reading(const ArmSpec& spec, const std::string& hand_link, const std::string& options) {
  SCOPED_TRACE(spec.name);
  SimConfig cfg({spec}, std::string(kIdealSensorOptions) + options);
  auto b = cfg.load();
  Lockstep clock(*b);
  for (int k = 0; k < 300; ++k) clock.step();
  tm_ft_sample ft{};
  ASSERT_EQ(b->read_ft(0, ft), TM_OK);
  tm_arm_state s{};
  b->read_arm(0, s);
  const Load load = hand_load(spec.urdf, spec.ft, hand_link);
  const Eigen::Matrix<double, 6, 1> W = expected_reading(load, R_root_sensor(cfg, 0, s.q_rad));
  const auto got = vec6(ft.F_sensor);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(got(i), W(i), 2e-3) << "force " << i;
  for (int i = 3; i < 6; ++i) EXPECT_NEAR(got(i), W(i), 2e-4) << "torque " << i - 3;
  EXPECT_NEAR(got.head<3>().norm(), load.m_kg * 9.81, 2e-3);
}

// (b) The hanging hand: F = m g and M = c x m g in the sensor frame.
TEST(SimOdeFt, RestingHandReadsItsWeightAndMoment) {
  check_resting_reading(test_arm("one", "avatar", {0.3, 0.6, 0.9, 0.2, -0.8, 0.1}), "hand", kNoTable);
  check_resting_reading(test_arm("one", "avatar", {-1.0, 1.2, -0.4, 1.5, 1.1, -2.0}), "hand", kNoTable);
  check_resting_reading(panda_arm("avatar_left"), "left_hand", "");
  check_resting_reading(panda_arm("avatar_right"), "right_hand", "");
  check_resting_reading(panda_arm("operator_left"), "left_hand", "");
}

TEST(SimOdeFt, DefaultToolWhenNothingHangsBelowTheSensor) {
  // The test arm without hand and palm: the simulation makes up a 0.3 kg sphere at 0.03 m on the
  // sensor's z axis (options arm.default_tool_*), and gravity compensation carries it.
  std::ifstream in(source_path("tests/plugins/data/test_arm.urdf"));
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  text = text.substr(0, text.find("  <joint name=\"ft_to_hand\"")) + "</robot>\n";
  const std::string path = std::filesystem::temp_directory_path() / ("telemand_bare_" + std::to_string(::getpid()) + ".urdf");
  std::ofstream(path) << text;
  ArmSpec spec = test_arm("bare", "avatar", {0.3, 0.6, 0.9, 0.2, -0.8, 0.1}, "ft", "ft");
  spec.urdf = path;
  SimConfig cfg({spec}, std::string(kIdealSensorOptions) + kNoTable);
  auto b = cfg.load();
  Lockstep clock(*b);
  for (int k = 0; k < 500; ++k) clock.step();
  tm_ft_sample ft{};
  b->read_ft(0, ft);
  tm_arm_state s{};
  b->read_arm(0, s);
  const Eigen::Matrix<double, 6, 1> W = expected_reading(Load{0.3, Eigen::Vector3d(0, 0, 0.03)}, R_root_sensor(cfg, 0, s.q_rad));
  const auto got = vec6(ft.F_sensor);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(got(i), W(i), i < 3 ? 2e-3 : 2e-4) << i;
  // Gravity compensation includes the made-up tool: the arm holds still.
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(s.q_rad[i], spec.q[static_cast<std::size_t>(i)], 1e-3) << i;
  std::filesystem::remove(path);
}

// Bias on: the mean over many samples is bias + load. With the per-start offset and drift set to
// zero the bias is the nominal one.
TEST(SimOdeFt, MeanReadingIsBiasPlusLoad) {
  const ArmSpec spec = test_arm("one", "avatar", {0.3, 0.6, 0.9, 0.2, -0.8, 0.1});
  SimConfig cfg({spec}, std::string(kNoTable) +
                            "ft_sensor: {bias: true, bias_nominal: [1.5, -2.0, 3.0, 0.05, -0.04, 0.02],\n"
                            "            bias_offset_std: [0, 0], bias_drift_std: [0, 0]}\n");
  auto b = cfg.load();
  Lockstep clock(*b);
  for (int k = 0; k < 100; ++k) clock.step();
  Eigen::Matrix<double, 6, 1> sum = Eigen::Matrix<double, 6, 1>::Zero();
  int n = 0;
  std::uint64_t last_seq = 0;
  for (int k = 0; k < 5000; ++k) {
    clock.step();
    tm_ft_sample ft{};
    b->read_ft(0, ft);
    if (ft.seq == last_seq) continue;
    last_seq = ft.seq;
    sum += vec6(ft.F_sensor);
    ++n;
  }
  tm_arm_state s{};
  b->read_arm(0, s);
  Eigen::Matrix<double, 6, 1> bias;
  bias << 1.5, -2.0, 3.0, 0.05, -0.04, 0.02;
  const Eigen::Matrix<double, 6, 1> W = expected_reading(hand_load(spec.urdf, "ft", "hand"), R_root_sensor(cfg, 0, s.q_rad)) + bias;
  const Eigen::Matrix<double, 6, 1> mean = sum / n;
  const double noise[6] = {0.035, 0.035, 0.15, 0.002, 0.002, 0.001};
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(mean(i), W(i), 5 * noise[i] / std::sqrt(n) + (i < 3 ? 2e-3 : 2e-4)) << i;
}

TEST(SimOdeFt, RandomBiasDependsOnTheSeed) {
  const ArmSpec spec = test_arm("one", "avatar", {0.3, 0.6, 0.9, 0.2, -0.8, 0.1});
  const std::string opts = std::string(kNoTable) + "ft_sensor: {noise_scale: 0, bias_drift_std: [0, 0]}\n";
  auto reading = [&](std::uint64_t seed) {
    SimConfig cfg({spec}, opts, "", seed);
    auto b = cfg.load();
    Lockstep clock(*b);
    for (int k = 0; k < 10; ++k) clock.step();
    tm_ft_sample ft{};
    b->read_ft(0, ft);
    return vec6(ft.F_sensor);
  };
  const auto a = reading(1), a2 = reading(1), c = reading(2);
  EXPECT_EQ(a, a2);
  EXPECT_GT((a - c).head<3>().norm(), 1e-3);  // offset std 1 N per axis by default
}

// (c) New samples every 2 ms: stamp and sequence advance at 500 Hz, not at the 1 kHz step.
TEST(SimOdeFt, SampleRateIs500Hz) {
  SimConfig cfg({panda_arm("avatar_left")});
  auto b = cfg.load();
  Lockstep clock(*b);
  std::uint64_t first_seq = 0, last_seq = 0, last_stamp = 0;
  int changes = 0;
  for (int k = 0; k < 1000; ++k) {
    clock.step();
    tm_ft_sample ft{};
    ASSERT_EQ(b->read_ft(0, ft), TM_OK);
    if (k == 0) {
      first_seq = ft.seq;
    } else if (ft.seq != last_seq) {
      ++changes;
      EXPECT_EQ(ft.seq, last_seq + 1);
      EXPECT_EQ(ft.stamp_ns - last_stamp, 2'000'000u);
      EXPECT_LE(ft.stamp_ns, clock.now_ns());
    }
    last_seq = ft.seq;
    last_stamp = ft.stamp_ns;
  }
  EXPECT_EQ(changes, 499);
  EXPECT_EQ(last_seq - first_seq, 499u);
}

// (c) Noise: per-axis standard deviation within 10 % of the configured one (bias off, arm still).
TEST(SimOdeFt, NoiseStdMatchesTheOption) {
  SimConfig cfg({test_arm("one", "avatar", {0.3, 0.6, 0.9, 0.2, -0.8, 0.1})},
                std::string(kNoTable) + "ft_sensor: {bias: false, noise_std: [0.035, 0.035, 0.15, 0.002, 0.002, 0.001]}\n");
  auto b = cfg.load();
  Lockstep clock(*b);
  for (int k = 0; k < 100; ++k) clock.step();
  Eigen::Matrix<double, 6, 1> sum = Eigen::Matrix<double, 6, 1>::Zero(), sum2 = sum;
  int n = 0;
  std::uint64_t last_seq = 0;
  for (int k = 0; k < 6000; ++k) {
    clock.step();
    tm_ft_sample ft{};
    b->read_ft(0, ft);
    if (ft.seq == last_seq) continue;
    last_seq = ft.seq;
    const auto x = vec6(ft.F_sensor);
    sum += x;
    sum2 += x.cwiseProduct(x);
    ++n;
  }
  const double expected[6] = {0.035, 0.035, 0.15, 0.002, 0.002, 0.001};
  for (int i = 0; i < 6; ++i) {
    const double mean = sum(i) / n;
    const double sd = std::sqrt(sum2(i) / n - mean * mean);
    EXPECT_NEAR(sd, expected[i], 0.1 * expected[i]) << i;
  }
}

}  // namespace
}  // namespace telemand::test
