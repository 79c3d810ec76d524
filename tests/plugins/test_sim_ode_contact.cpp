// (e) An avatar hand pressed onto the table by a commanded wrench (tau = J^T F, written here): in
// static equilibrium the true contact wrench equals -F, the wrist sensor (bias off, load removed
// with the URDF hand inertial) sees the same wrench, and the arm's external-wrench estimate agrees.
#include <gtest/gtest.h>
#include <urdf_parser/urdf_parser.h>

#include <cmath>
#include <cstdio>

#include "sim_test_util.hpp"

namespace telemand::test {
namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;

Eigen::Vector3d rotation_error(const Eigen::Matrix3d& R_goal, const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R_goal * R.transpose());
  return aa.angle() * aa.axis();
}

struct PressResult {
  Vec6 F_cmd = Vec6::Zero();        // commanded wrench on the hand (root frame, at the palm)
  Vec6 F_contact = Vec6::Zero();    // probe: true contact wrench on the arm
  Vec6 F_ext = Vec6::Zero();        // arm estimate F_ext_root
  Vec6 F_sensor = Vec6::Zero();     // wrist reading, sensor frame
  Eigen::Matrix3d R_root_sensor = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_palm_sensor = Eigen::Vector3d::Zero();  // palm origin in the sensor frame
  double palm_z_min = 0.0;
};

PressResult press(const ArmSpec& spec, double F_down_N) {
  SimConfig cfg({spec}, std::string(kIdealSensorOptions));

  auto b = cfg.load();
  auto model = cfg.model(0);
  const int n = model->n_joints();
  const rt::JointVec q0 = joint_vec(spec.q.data(), n);
  Eigen::Isometry3d T0;
  model->fk(q0, T0);
  Lockstep clock(*b);
  PressResult r;
  r.palm_z_min = T0.translation().z();
  int averaged = 0;
  for (int k = 0; k < 3200; ++k) {
    const double t = k * 1e-3;
    tm_arm_state s{};
    b->read_arm(0, s);
    const rt::JointVec q = joint_vec(s.q_rad, n), dq = joint_vec(s.dq_rad_s, n);
    Eigen::Isometry3d T;
    model->fk(q, T);
    rt::Jacobian J;
    model->jacobian_root(q, J);
    const Vec6 V = J * dq;
    Vec6 F;
    Eigen::Vector3d p_goal = T0.translation();
    p_goal.z() -= 0.12 * std::min(1.0, t / 1.0);  // down into the table
    F.head<3>() = 800.0 * (p_goal - T.translation()) - 80.0 * V.head<3>();
    F.tail<3>() = 30.0 * rotation_error(T0.linear(), T.linear()) - 2.0 * V.tail<3>();
    if (t >= 1.5) F.z() = -F_down_N - 80.0 * V.z();  // pure force along z
    // Null space: hold the elbow near the start without adding any wrench at the hand.
    const Eigen::MatrixXd Jd = J;
    const Eigen::MatrixXd N =
        Eigen::MatrixXd::Identity(n, n) - Jd.transpose() * (Jd * Jd.transpose()).inverse() * Jd;  // 0 for 6 joints
    const Eigen::VectorXd tau = Jd.transpose() * F + N * (5.0 * (q0 - q) - 1.0 * dq);
    b->write_arm(0, command(rt::JointVec(tau)));
    clock.step();
    r.palm_z_min = std::min(r.palm_z_min, T.translation().z());
    if (t >= 3.0) {
      tm_sim_probe p{};
      b->read_probe(0, p);
      tm_arm_state s1{};
      b->read_arm(0, s1);
      tm_ft_sample ft{};
      b->read_ft(0, ft);
      r.F_cmd += F;
      r.F_contact += vec6(p.F_contact_common);
      r.F_ext += vec6(s1.F_ext_root);
      r.F_sensor += vec6(ft.F_sensor);
      ++averaged;
      const Eigen::Isometry3d T_root_sensor = T * model->T_hand_sensor();
      r.R_root_sensor = T_root_sensor.linear();
      r.p_palm_sensor = T_root_sensor.inverse() * T.translation();
    }
  }
  r.F_cmd /= averaged;
  r.F_contact /= averaged;
  r.F_ext /= averaged;
  r.F_sensor /= averaged;
  return r;
}

void print(const char* what, const Vec6& w) {
  std::printf("  %-10s [%7.2f %7.2f %7.2f | %7.3f %7.3f %7.3f]\n", what, w(0), w(1), w(2), w(3), w(4), w(5));
}

// Static equilibrium: the environment pushes back with exactly the commanded wrench, and the
// arm's own estimate (J^T of every contact, damped pseudo-inverse back to the palm) agrees.
void check_contact_and_estimate(const PressResult& r, double F_down) {
  print("commanded", r.F_cmd);
  print("contact", r.F_contact);
  print("F_ext", r.F_ext);
  EXPECT_NEAR(r.F_cmd.z(), -F_down, 0.5);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.F_contact(i), -r.F_cmd(i), 0.3) << "force " << i;
  for (int i = 3; i < 6; ++i) EXPECT_NEAR(r.F_contact(i), -r.F_cmd(i), 0.05) << "torque " << i - 3;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.F_ext(i), r.F_contact(i), 0.5) << "F_ext force " << i;
  for (int i = 3; i < 6; ++i) EXPECT_NEAR(r.F_ext(i), r.F_contact(i), 0.1) << "F_ext torque " << i - 3;
}

// The wrist sensor minus the hand's load (URDF inertial, gravity in the sensor frame) equals the
// contact wrench moved to the sensor origin and frame, when only the hand touches.
void check_sensor(const PressResult& r, const ArmSpec& spec, const std::string& hand_link) {
  const auto model = urdf::parseURDFFile(spec.urdf);
  const auto hand = model->getLink(hand_link);
  const auto& jp = hand->parent_joint->parent_to_joint_origin_transform;
  double x, y, z, w;
  jp.rotation.getQuaternion(x, y, z, w);
  const Eigen::Matrix3d R_sensor_hand = Eigen::Quaterniond(w, x, y, z).toRotationMatrix();
  const auto& io = hand->inertial->origin.position;
  const double m = hand->inertial->mass;
  const Eigen::Vector3d c = Eigen::Vector3d(jp.position.x, jp.position.y, jp.position.z) +
                            R_sensor_hand * Eigen::Vector3d(io.x, io.y, io.z);
  const Eigen::Vector3d g_s = r.R_root_sensor.transpose() * Eigen::Vector3d(0, 0, -9.81);
  Vec6 load;
  load << m * g_s, c.cross(m * g_s);
  const Vec6 ext_s = r.F_sensor - load;
  const Eigen::Vector3d F_s = r.R_root_sensor.transpose() * r.F_contact.head<3>();
  const Eigen::Vector3d M_s = r.R_root_sensor.transpose() * r.F_contact.tail<3>() + r.p_palm_sensor.cross(F_s);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(ext_s(i), F_s(i), 0.3) << "sensor force " << i;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(ext_s(i + 3), M_s(i), 0.05) << "sensor torque " << i;
}

// A general 6-joint arm with its box hand pointing down: only the hand touches the table.
TEST(SimOdeContact, HandPressedOntoTheTableInStaticEquilibrium) {
  const ArmSpec spec = test_arm("test_arm", "avatar", {0.0, 0.9, 1.6, 0.0, 0.6416, 0.0});
  const PressResult r = press(spec, 20.0);
  check_contact_and_estimate(r, 20.0);
  check_sensor(r, spec, "hand");
}

// The avatar Pandas pressing palm-down: with the shipped URDFs the wrist (link 7 and the sensor
// housing, wider than the hand's collision box) touches the table next to the hand, so the
// sensor sees only part of the force; contact and estimate must still agree.
TEST(SimOdeContact, PandaPressingPalmDown) {
  for (const char* name : {"avatar_left", "avatar_right"}) {
    SCOPED_TRACE(name);
    std::printf("%s\n", name);
    const PressResult r = press(panda_arm(name), 25.0);
    check_contact_and_estimate(r, 25.0);
  }
}

}  // namespace
}  // namespace telemand::test
