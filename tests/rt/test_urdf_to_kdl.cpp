// URDF -> KDL conversion and ArmModel kinematics against independent references: Franka's
// modified-DH flange poses (reference file computed outside the project), a modified-DH FK
// written here, hand calculations on a simple 6-DoF arm, and a urdfdom+Eigen reference chain.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <cmath>
#include <kdl/chain.hpp>
#include <kdl/frames.hpp>
#include <kdl/rigidbodyinertia.hpp>
#include <kdl/tree.hpp>
#include <random>
#include <string>

#include "rt/model_reference.hpp"
#include "telemand/rt/arm_model.hpp"

namespace {

using telemand::rt::ArmModel;
using telemand::rt::ArmModelSpec;
using telemand::rt::JointVec;
using telemand::rt::ModelError;

const std::string kSrc = TELEMAND_SOURCE_DIR;
const std::string kPandaUrdf = kSrc + "/config/urdf/panda_arm.urdf";

ArmModelSpec spec_for(const std::string& urdf, const std::string& root, const std::string& tip,
                      const std::string& base = "") {
  ArmModelSpec s;
  s.urdf_path = urdf;
  s.root_link = root;
  s.base_link = base.empty() ? root : base;
  s.tip_link = tip;
  return s;
}

double rotation_error(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  return Eigen::AngleAxisd(A * B.transpose()).angle();
}

// Franka's modified DH (Craig): T_{i-1,i} = RotX(alpha) TransX(a) RotZ(theta) TransZ(d).
Eigen::Isometry3d panda_dh_flange(const JointVec& q) {
  struct Dh {
    double a, d, alpha;
  };
  const Dh dh[8] = {{0, 0.333, 0},        {0, 0, -M_PI / 2},     {0, 0.316, M_PI / 2}, {0.0825, 0, M_PI / 2},
                    {-0.0825, 0.384, -M_PI / 2}, {0, 0, M_PI / 2}, {0.088, 0, M_PI / 2}, {0, 0.107, 0}};
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 8; ++i) {
    const double theta = i < 7 ? q(i) : 0.0;
    T = T * Eigen::AngleAxisd(dh[i].alpha, Eigen::Vector3d::UnitX()) * Eigen::Translation3d(dh[i].a, 0, 0) *
        Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()) * Eigen::Translation3d(0, 0, dh[i].d);
  }
  return T;
}

TEST(UrdfToKdl, PandaFlangeMatchesReferenceFile) {
  const YAML::Node ref = YAML::LoadFile(kSrc + "/tests/data/panda_flange_fk.yaml");
  const auto model = ArmModel::load(spec_for(kPandaUrdf, "panda_link0", "panda_link8"));
  ASSERT_EQ(model->n_joints(), 7);
  int checked = 0;
  for (const auto& entry : ref) {
    const std::string name = entry.first.as<std::string>();
    const YAML::Node& node = entry.second;
    JointVec q(7);
    for (int i = 0; i < 7; ++i) q(i) = node["q"][i].as<double>();
    Eigen::Vector3d p_ref;
    Eigen::Matrix3d R_ref;
    for (int r = 0; r < 3; ++r) {
      p_ref(r) = node["position"][r].as<double>();
      for (int c = 0; c < 3; ++c) R_ref(r, c) = node["rotation"][r][c].as<double>();
    }
    Eigen::Isometry3d T;
    model->fk_tip(q, T);
    EXPECT_LT((T.translation() - p_ref).norm(), 1e-6) << name;
    // The file has 6 decimals: the rotation matrix entries are within 5e-7 each.
    EXPECT_LT((T.linear() - R_ref).cwiseAbs().maxCoeff(), 1e-6) << name;
    ++checked;
  }
  EXPECT_EQ(checked, 6);
}

TEST(UrdfToKdl, PandaMatchesModifiedDhAtRandomConfigurations) {
  const auto model = ArmModel::load(spec_for(kPandaUrdf, "panda_link0", "panda_link8"));
  std::mt19937 rng(12345);
  const auto& lim = model->limits();
  for (int trial = 0; trial < 200; ++trial) {
    JointVec q(7);
    for (int i = 0; i < 7; ++i) {
      q(i) = std::uniform_real_distribution<double>(lim.q_min_rad(i), lim.q_max_rad(i))(rng);
    }
    Eigen::Isometry3d T;
    model->fk_tip(q, T);
    const Eigen::Isometry3d T_dh = panda_dh_flange(q);
    ASSERT_LT((T.translation() - T_dh.translation()).norm(), 1e-12) << "trial " << trial;
    ASSERT_LT(rotation_error(T.linear(), T_dh.linear()), 1e-12) << "trial " << trial;
  }
}

TEST(UrdfToKdl, PandaLimitsFromUrdf) {
  const auto model = ArmModel::load(spec_for(kPandaUrdf, "panda_link0", "panda_link8"));
  const double q_min[7] = {-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973};
  const double q_max[7] = {2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973};
  const double dq_max[7] = {2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61};
  const double tau_max[7] = {87, 87, 87, 87, 12, 12, 12};
  const auto& l = model->limits();
  for (int i = 0; i < 7; ++i) {
    EXPECT_DOUBLE_EQ(l.q_min_rad(i), q_min[i]);
    EXPECT_DOUBLE_EQ(l.q_max_rad(i), q_max[i]);
    EXPECT_DOUBLE_EQ(l.dq_max_rad_s(i), dq_max[i]);
    EXPECT_DOUBLE_EQ(l.tau_max_Nm(i), tau_max[i]);
    EXPECT_EQ(model->joint_names()[static_cast<std::size_t>(i)], "panda_joint" + std::to_string(i + 1));
  }
}

TEST(UrdfToKdl, TreeHasEveryLink) {
  const KDL::Tree tree = telemand::rt::urdf_to_kdl_tree(kSrc + "/config/urdf/avatar.urdf");
  EXPECT_EQ(tree.getRootSegment()->first, "avatar_torso");
  EXPECT_EQ(tree.getNrOfJoints(), 14u);
  for (const char* side : {"left_", "right_"}) {
    for (const char* l : {"panda_link0", "panda_link7", "panda_link8", "ft_sensor", "hand", "palm"}) {
      EXPECT_EQ(tree.getSegments().count(std::string(side) + l), 1u) << side << l;
    }
  }
}

// KDL's convention, which the conversion relies on: RigidBodyInertia(m, c, Ic) takes Ic about
// the CoM and keeps the inertia about the segment origin: I_o = Ic + m (|c|^2 1 - c c^T).
TEST(UrdfToKdl, KdlRigidBodyInertiaTakesInertiaAboutCom) {
  const double m = 2.0;
  const KDL::Vector c(0.1, -0.2, 0.3);
  const KDL::RigidBodyInertia I(m, c, KDL::RotationalInertia(0.01, 0.02, 0.03, 0.001, 0.002, 0.003));
  const KDL::RotationalInertia I_o = I.getRotationalInertia();
  // Hand calculation: |c|^2 = 0.14; Ixx_o = 0.01 + 2 (0.14 - 0.01) = 0.27, Iyy_o = 0.02 + 2 (0.14 - 0.04)
  // = 0.22, Izz_o = 0.03 + 2 (0.14 - 0.09) = 0.13, Ixy_o = 0.001 - 2 (0.1 * -0.2) = 0.041,
  // Ixz_o = 0.002 - 2 (0.1 * 0.3) = -0.058, Iyz_o = 0.003 - 2 (-0.2 * 0.3) = 0.123.
  EXPECT_NEAR(I_o.data[0], 0.27, 1e-12);
  EXPECT_NEAR(I_o.data[4], 0.22, 1e-12);
  EXPECT_NEAR(I_o.data[8], 0.13, 1e-12);
  EXPECT_NEAR(I_o.data[1], 0.041, 1e-12);
  EXPECT_NEAR(I_o.data[2], -0.058, 1e-12);
  EXPECT_NEAR(I_o.data[5], 0.123, 1e-12);
  EXPECT_NEAR(I.getMass(), m, 1e-15);
  EXPECT_NEAR((I.getCOG() - c).Norm(), 0.0, 1e-15);
}

// Inertial <origin rpy> rotates the inertia axes: the segment must hold R Ic R^T about the CoM.
TEST(UrdfToKdl, RotatedInertialIsExpressedInLinkAxes) {
  const std::string file = kSrc + "/tests/data/joint_types.urdf";
  const KDL::Tree tree = telemand::rt::urdf_to_kdl_tree(file);
  const telemand::test::ReferenceChain ref(file, "base", "tool");
  for (const auto& l : ref.links()) {
    const KDL::RigidBodyInertia& I = GetTreeElementSegment(tree.getSegments().at(l.name)).getInertia();
    EXPECT_NEAR(I.getMass(), l.m, 1e-12) << l.name;
    const KDL::Vector c = I.getCOG();
    EXPECT_LT((Eigen::Vector3d(c.x(), c.y(), c.z()) - l.com).norm(), 1e-12) << l.name;
    const KDL::RotationalInertia Io = I.getRotationalInertia();
    Eigen::Matrix3d I_origin;
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 3; ++k) I_origin(r, k) = Io.data[r * 3 + k];
    }
    const Eigen::Matrix3d expected =
        l.I_com + l.m * (l.com.squaredNorm() * Eigen::Matrix3d::Identity() - l.com * l.com.transpose());
    EXPECT_LT((I_origin - expected).cwiseAbs().maxCoeff(), 1e-12) << l.name;
  }
  // One entry by hand: link "lb" has diag(0.004, 0.006, 0.002) in axes rotated by roll 1.0 about x:
  // Iyy' = 0.006 cos^2 + 0.002 sin^2, Iyz' = (0.006 - 0.002) sin cos.
  const auto& lb = ref.links()[1];
  ASSERT_EQ(lb.name, "lb");
  EXPECT_NEAR(lb.I_com(1, 1), 0.006 * std::pow(std::cos(1.0), 2) + 0.002 * std::pow(std::sin(1.0), 2), 1e-15);
  EXPECT_NEAR(lb.I_com(1, 2), 0.004 * std::sin(1.0) * std::cos(1.0), 1e-15);
}

// Oblique revolute axis behind a rotated origin, prismatic, continuous and fixed joints in
// between: ArmModel FK against the urdfdom+Eigen reference chain.
TEST(UrdfToKdl, MixedJointTypesMatchReferenceChain) {
  const std::string file = kSrc + "/tests/data/joint_types.urdf";
  const auto model = ArmModel::load(spec_for(file, "base", "tool"));
  ASSERT_EQ(model->n_joints(), 3);
  const telemand::test::ReferenceChain ref(file, "base", "tool");
  ASSERT_EQ(ref.n(), 3);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    JointVec q(3);
    q << u(rng), 0.3 * u(rng), 4.0 * u(rng);
    Eigen::Isometry3d T;
    model->fk(q, T);
    const Eigen::Isometry3d T_ref = ref.tip(q);
    ASSERT_LT((T.translation() - T_ref.translation()).norm(), 1e-12);
    ASSERT_LT(rotation_error(T.linear(), T_ref.linear()), 1e-12);
  }
  const auto& l = model->limits();
  EXPECT_DOUBLE_EQ(l.q_min_rad(0), -1.5);
  EXPECT_DOUBLE_EQ(l.q_max_rad(1), 0.4);
  EXPECT_TRUE(std::isinf(l.q_min_rad(2)) && l.q_min_rad(2) < 0);  // continuous
  EXPECT_TRUE(std::isinf(l.q_max_rad(2)) && l.q_max_rad(2) > 0);
  EXPECT_DOUBLE_EQ(l.dq_max_rad_s(2), 4.0);
  EXPECT_DOUBLE_EQ(l.tau_max_Nm(1), 200.0);
}

// A different (6-joint) arm loads through the same API; FK against hand calculations.
TEST(UrdfToKdl, SixJointArmMatchesHandCalculation) {
  const auto model = ArmModel::load(spec_for(kSrc + "/tests/data/arm6.urdf", "base_link", "tool"));
  ASSERT_EQ(model->n_joints(), 6);
  Eigen::Isometry3d T;
  JointVec q = JointVec::Zero(6);
  model->fk(q, T);
  // Straight up: 0.1 + 0.2 + 0.4 + 0.3 + 0.1 + 0.1 + 0.05.
  EXPECT_LT((T.translation() - Eigen::Vector3d(0, 0, 1.25)).norm(), 1e-12);
  EXPECT_LT(rotation_error(T.linear(), Eigen::Matrix3d::Identity()), 1e-12);

  // j1 = 90 deg turns the arm to face +y, j2 = 90 deg lays it down: the remaining 0.95 m of arm
  // above joint 2 (at 0.3 m) point along world +y; tool z = world +y, tool x = world -z... :
  // R = Rz(90) Ry(90).
  q << M_PI / 2, M_PI / 2, 0, 0, 0, 0;
  model->fk(q, T);
  EXPECT_LT((T.translation() - Eigen::Vector3d(0, 0.95, 0.3)).norm(), 1e-12);
  const Eigen::Matrix3d R1 = (Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()) *
                              Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()))
                                 .toRotationMatrix();
  EXPECT_LT(rotation_error(T.linear(), R1), 1e-12);
  EXPECT_LT((T.linear().col(2) - Eigen::Vector3d(0, 1, 0)).norm(), 1e-12);

  // Elbow (j3) 90 deg forward, wrist (j5) -90 deg back: forearm horizontal along +x from
  // (0, 0, 0.7), wrist at x = 0.4, tool pointing up again at (0.4, 0, 0.85).
  q << 0, 0, M_PI / 2, 0, -M_PI / 2, 0;
  model->fk(q, T);
  EXPECT_LT((T.translation() - Eigen::Vector3d(0.4, 0, 0.85)).norm(), 1e-12);
  EXPECT_LT(rotation_error(T.linear(), Eigen::Matrix3d::Identity()), 1e-12);
}

// ---- errors name the file and the link/joint at fault ----
void expect_model_error(const ArmModelSpec& spec, const std::vector<std::string>& needles) {
  try {
    (void)ArmModel::load(spec);
    ADD_FAILURE() << "expected ModelError";
  } catch (const ModelError& e) {
    const std::string what = e.what();
    for (const auto& n : needles) EXPECT_NE(what.find(n), std::string::npos) << "'" << n << "' not in: " << what;
  }
}

TEST(UrdfToKdlErrors, MissingFile) {
  const std::string file = kSrc + "/tests/data/does_not_exist.urdf";
  expect_model_error(spec_for(file, "a", "b"), {file, "not found"});
}

TEST(UrdfToKdlErrors, MalformedXml) {
  const std::string file = kSrc + "/tests/data/malformed.urdf";
  expect_model_error(spec_for(file, "base", "l1"), {file, "parse"});
}

TEST(UrdfToKdlErrors, UnknownTipListsAvailableLinks) {
  expect_model_error(spec_for(kPandaUrdf, "panda_link0", "panda_link9"),
                     {kPandaUrdf, "tip_link 'panda_link9' not found", "panda_link8", "palm"});
}

TEST(UrdfToKdlErrors, UnknownRoot) {
  expect_model_error(spec_for(kPandaUrdf, "torso", "panda_link8", "panda_link0"), {kPandaUrdf, "root_link 'torso'"});
}

TEST(UrdfToKdlErrors, FloatingJoint) {
  const std::string file = kSrc + "/tests/data/floating_joint.urdf";
  expect_model_error(spec_for(file, "world_link", "arm"), {file, "free_base", "body", "floating"});
}

TEST(UrdfToKdlErrors, TooManyJoints) {
  const std::string file = kSrc + "/tests/data/arm9.urdf";
  expect_model_error(spec_for(file, "l0", "l9"), {file, "9 moving joints", "at most 8"});
  EXPECT_EQ(ArmModel::load(spec_for(file, "l0", "l8"))->n_joints(), 8);
}

TEST(UrdfToKdlErrors, RootEqualsTip) {
  expect_model_error(spec_for(kPandaUrdf, "panda_link3", "panda_link3"), {kPandaUrdf, "panda_link3"});
}

TEST(UrdfToKdlErrors, TipNotBelowRoot) {
  expect_model_error(spec_for(kPandaUrdf, "panda_link5", "panda_link2"), {kPandaUrdf, "panda_link2", "not below"});
}

TEST(UrdfToKdlErrors, BaseNotOnChain) {
  const std::string file = kSrc + "/config/urdf/avatar.urdf";
  expect_model_error(spec_for(file, "avatar_torso", "left_palm", "right_panda_link0"),
                     {file, "base_link 'right_panda_link0'", "does not lie between"});
  expect_model_error(spec_for(file, "avatar_torso", "left_palm", "left_panda_link2"),
                     {file, "left_panda_joint1", "moves"});
}

TEST(UrdfToKdlErrors, FtLinkNotRigidToHand) {
  ArmModelSpec s = spec_for(kPandaUrdf, "panda_link0", "palm");
  s.ft_link = "panda_link6";
  expect_model_error(s, {kPandaUrdf, "ft_link 'panda_link6'", "not rigidly attached", "panda_joint7"});
  s.ft_link = "no_such_sensor";
  expect_model_error(s, {kPandaUrdf, "ft_link 'no_such_sensor' not found"});
}

}  // namespace
