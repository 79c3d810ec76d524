// (f) The virtual human on the operator side: a 6-D spring-damper between the scripted hand pose
// and the handle's palm frame. With the arm held by a stiff joint controller (written here) the
// human's wrench is K (target - palm), and the arm's estimate and the wrist sensor see it.
#include <gtest/gtest.h>
#include <unistd.h>
#include <urdf_parser/urdf_parser.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "sim_test_util.hpp"

namespace telemand::test {
namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;

class ScenarioFile {
 public:
  explicit ScenarioFile(const std::string& text) {
    path_ = std::filesystem::temp_directory_path() / ("telemand_human_" + std::to_string(::getpid()) + "_" +
                                                      std::to_string(counter_++) + ".yaml");
    std::ofstream(path_) << text;
  }
  ~ScenarioFile() { std::filesystem::remove(path_); }
  const std::string& path() const { return path_; }

 private:
  static inline int counter_ = 0;
  std::string path_;
};

// Joint PD around the start pose, gains scaled to each joint's inertia (explicit 1 ms steps).
rt::JointVec hold(const rt::JointVec& q0, const tm_arm_state& s) {
  static const double kp[7] = {600, 600, 600, 600, 100, 100, 50};
  static const double kd[7] = {20, 20, 20, 20, 2, 2, 1};
  rt::JointVec tau(7);
  for (int i = 0; i < 7; ++i) tau(i) = kp[i] * (q0(i) - s.q_rad[i]) - kd[i] * s.dq_rad_s[i];
  return tau;
}

struct Held {
  tm_arm_state state{};
  tm_sim_probe probe{};
  tm_ft_sample ft{};
  tm_glove_state glove{};
};

Held run_held(const std::string& scenario_path, const std::string& options, double seconds) {
  const ArmSpec spec = panda_arm("operator_left");
  SimConfig cfg({spec}, std::string(kIdealSensorOptions) + options, scenario_path);
  auto b = cfg.load();
  EXPECT_TRUE(b->has_device(0, TM_SLOT_GLOVE));
  const rt::JointVec q0 = joint_vec(spec.q.data(), 7);
  Lockstep clock(*b);
  Held h;
  for (int k = 0; k < static_cast<int>(seconds * 1000); ++k) {
    b->read_arm(0, h.state);
    b->write_arm(0, command(hold(q0, h.state)));
    clock.step();
  }
  b->read_arm(0, h.state);
  b->read_probe(0, h.probe);
  b->read_ft(0, h.ft);
  EXPECT_EQ(b->read_glove(0, h.glove), TM_OK);
  return h;
}

TEST(SimOdeHuman, SpringWrenchIsStiffnessTimesOffset) {
  // Target: 5 cm forward, 3 cm right, 2 cm up and 0.1 rad about the common z from the start
  // palm pose, from t = 0 (a step).
  ScenarioFile scn(R"(name: offset
duration_s: 10
hands:
  left:
    frame: start
    keyframes:
      - {t_s: 0, xyz_m: [0.05, -0.03, 0.02], rpy_rad: [0, 0, 0.1], grip: 0.5}
)");
  const Held h = run_held(scn.path(), "", 1.5);

  const ArmSpec spec = panda_arm("operator_left");
  SimConfig cfg({spec});
  auto model = cfg.model(0);
  Eigen::Isometry3d T_start, T;
  model->fk(joint_vec(spec.q.data(), 7), T_start);
  model->fk(joint_vec(h.state.q_rad, 7), T);
  // The "start" frame: offset in the common frame, rotation applied in the common frame.
  const Eigen::Vector3d p_target = T_start.translation() + Eigen::Vector3d(0.05, -0.03, 0.02);
  const Eigen::Matrix3d R_target = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()).toRotationMatrix() * T_start.linear();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(h.probe.p_common_target[i], p_target(i), 1e-9);
  const Eigen::Quaterniond q_probe(h.probe.quat_common_target[0], h.probe.quat_common_target[1],
                                   h.probe.quat_common_target[2], h.probe.quat_common_target[3]);
  EXPECT_LT((q_probe.toRotationMatrix() - R_target).norm(), 1e-9);

  // The arm is held (moved a few mm under the pull) and at rest: the damper adds nothing.
  const Eigen::Vector3d dx = p_target - T.translation();
  const Eigen::AngleAxisd aa(R_target * T.linear().transpose());
  const Eigen::Vector3d dphi = aa.angle() * aa.axis();
  EXPECT_GT(dx.norm(), 0.03);
  const Vec6 F = vec6(h.probe.F_human_common);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(F(i), 400.0 * dx(i), 0.01 * 400.0 * dx.norm() + 0.05) << i;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(F(i + 3), 20.0 * dphi(i), 0.01 * 20.0 * dphi.norm() + 0.005) << i;

  // tau_ext is J^T of the human's wrench at the palm (noise off).
  rt::Jacobian J;
  model->jacobian_root(joint_vec(h.state.q_rad, 7), J);
  const rt::JointVec tau_expected = J.transpose() * F;
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(h.state.tau_ext_Nm[i], tau_expected(i), 0.01 + 0.005 * std::abs(tau_expected(i))) << i;
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(h.state.F_ext_root[i], F(i), i < 3 ? 0.1 : 0.02) << i;

  // The wrist sensor: the human's wrench on the handle plus the handle's weight.
  const auto urdf = urdf::parseURDFFile(spec.urdf);
  const auto hand = urdf->getLink("left_hand");
  const auto& jo = hand->parent_joint->parent_to_joint_origin_transform.position;
  const auto& io = hand->inertial->origin.position;
  const Eigen::Vector3d c(jo.x + io.x, jo.y + io.y, jo.z + io.z);
  const double m = hand->inertial->mass;
  const Eigen::Isometry3d T_root_sensor = T * model->T_hand_sensor();
  const Eigen::Matrix3d R = T_root_sensor.linear();
  const Eigen::Vector3d g_s = R.transpose() * Eigen::Vector3d(0, 0, -9.81);
  const Eigen::Vector3d F_s = R.transpose() * F.head<3>();
  const Eigen::Vector3d p_palm_s = T_root_sensor.inverse() * T.translation();
  const Eigen::Vector3d M_s = R.transpose() * F.tail<3>() + p_palm_s.cross(F_s);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(h.ft.F_sensor[i], F_s(i) + m * g_s(i), 0.05) << i;
  const Eigen::Vector3d M_load = c.cross(m * g_s);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(h.ft.F_sensor[i + 3], M_s(i) + M_load(i), 0.01) << i;

  // Glove: 20 angles = grip x range (index proximal range 1.20 rad).
  EXPECT_NEAR(h.glove.q_rad[5], 0.5 * 1.20, 1e-12);
  EXPECT_GT(h.glove.stamp_ns, 0u);
}

TEST(SimOdeHuman, ForceLimit) {
  ScenarioFile scn("name: far\nduration_s: 5\nhands:\n  left:\n    keyframes:\n      - {t_s: 0, xyz_m: [0.5, 0, 0]}\n");
  const Held h = run_held(scn.path(), "virtual_human: {force_limit_N: 30}\n", 0.3);
  EXPECT_NEAR(vec6(h.probe.F_human_common).head<3>().norm(), 30.0, 1e-9);
}

TEST(SimOdeHuman, WithoutScenarioTheHumanHoldsTheStartPose) {
  const Held h = run_held("", "", 0.5);
  EXPECT_LT(vec6(h.probe.F_human_common).head<3>().norm(), 0.05);
  EXPECT_NEAR(h.glove.q_rad[5], 0.0, 1e-12);
}

TEST(SimOdeHuman, UnheldArmFollowsTheHand) {
  // Zero command: the gravity-compensated arm is dragged along by the human hand (scenario
  // moving 10 cm forward in 1 s) and ends near the target.
  ScenarioFile scn(R"(name: move
duration_s: 4
hands:
  left:
    keyframes:
      - {t_s: 0, xyz_m: [0, 0, 0]}
      - {t_s: 1.0, xyz_m: [0.10, 0, 0]}
)");
  const ArmSpec spec = panda_arm("operator_left");
  SimConfig cfg({spec}, "", scn.path());
  auto b = cfg.load();
  auto model = cfg.model(0);
  Lockstep clock(*b);
  for (int k = 0; k < 3000; ++k) {
    tm_arm_state s{};
    b->read_arm(0, s);
    rt::JointVec tau(7);
    for (int i = 0; i < 7; ++i) tau(i) = -0.5 * s.dq_rad_s[i];
    b->write_arm(0, command(tau));
    clock.step();
  }
  tm_arm_state s{};
  tm_sim_probe p{};
  b->read_arm(0, s);
  b->read_probe(0, p);
  Eigen::Isometry3d T;
  model->fk(joint_vec(s.q_rad, 7), T);
  const Eigen::Vector3d target(p.p_common_target[0], p.p_common_target[1], p.p_common_target[2]);
  EXPECT_LT((T.translation() - target).norm(), 0.01);
}

}  // namespace
}  // namespace telemand::test
