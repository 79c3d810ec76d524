// ArmModel: Jacobians against finite differences of FK, gravity against the potential-energy
// gradient of an independent urdfdom+Eigen chain, mass matrix against link Jacobians, Coriolis
// against finite differences of the mass matrix, sensor/hand frames by hand, zero allocations in
// the queries, and the configured arms (config/telemand.yaml): working pose and demo workspace
// reachable by IK with margin to every joint limit, operator and avatar palms coinciding, and the
// avatar hand (not the forearm or wrist) the lowest part of each avatar arm near the table.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <kdl/chain.hpp>
#include <kdl/chainiksolverpos_lma.hpp>
#include <kdl/jntarray.hpp>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <urdf_parser/urdf_parser.h>
#include <vector>

#include "common/alloc_guard.hpp"
#include "rt/model_reference.hpp"
#include "telemand/rt/arm_model.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

namespace {

using telemand::rt::ArmModel;
using telemand::rt::ArmModelSpec;
using telemand::rt::Jacobian;
using telemand::rt::JointMat;
using telemand::rt::JointVec;
using telemand::test::ReferenceChain;
using telemand::test::rot_log;

const std::string kSrc = TELEMAND_SOURCE_DIR;
const std::string kConfig = kSrc + "/config/telemand.yaml";
constexpr double kDeg = M_PI / 180.0;

ArmModelSpec spec_for(const std::string& urdf, const std::string& root, const std::string& tip,
                      const std::string& base = "") {
  ArmModelSpec s;
  s.urdf_path = urdf;
  s.root_link = root;
  s.base_link = base.empty() ? root : base;
  s.tip_link = tip;
  return s;
}

Eigen::Vector3d vec3(const YAML::Node& n) { return {n[0].as<double>(), n[1].as<double>(), n[2].as<double>()}; }

struct ConfiguredArm {
  ArmModelSpec spec;
  JointVec q_initial, q_null;
  std::string side;
};

// Reads arms.<name> exactly as documented in config/telemand.yaml (urdf relative to the file).
ConfiguredArm configured_arm(const std::string& name) {
  const YAML::Node arm = YAML::LoadFile(kConfig)["arms"][name];
  ConfiguredArm c;
  c.side = arm["side"].as<std::string>();
  c.spec.urdf_path = kSrc + "/config/" + arm["urdf"].as<std::string>();
  c.spec.root_link = arm["root_link"].as<std::string>();
  c.spec.base_link = arm["base_link"].as<std::string>();
  c.spec.tip_link = arm["tip_link"].as<std::string>();
  c.spec.ft_link = arm["ft_link"].as<std::string>();
  c.spec.hand_xyz = vec3(arm["hand_xyz"]);
  c.spec.hand_rpy = vec3(arm["hand_rpy"]);
  const auto read_q = [&](const char* key) {
    JointVec q(static_cast<int>(arm[key].size()));
    for (int i = 0; i < q.size(); ++i) q(i) = arm[key][i].as<double>();
    return q;
  };
  c.q_initial = read_q("q_initial");
  c.q_null = read_q("q_null");
  return c;
}

const char* const kArmNames[] = {"operator_left", "operator_right", "avatar_left", "avatar_right"};

// Models under test: the four configured arms plus the stand-alone Panda, the 6-joint test arm
// and the mixed-joint test model (prismatic, continuous, oblique axes).
struct Case {
  std::string label;
  ArmModelSpec spec;
};

std::vector<Case> all_cases() {
  std::vector<Case> cases;
  for (const char* n : kArmNames) cases.push_back({n, configured_arm(n).spec});
  cases.push_back({"panda_palm", spec_for(kSrc + "/config/urdf/panda_arm.urdf", "panda_link0", "palm")});
  cases.push_back({"arm6", spec_for(kSrc + "/tests/data/arm6.urdf", "base_link", "tool")});
  cases.push_back({"joint_types", spec_for(kSrc + "/tests/data/joint_types.urdf", "base", "tool")});
  return cases;
}

JointVec random_q(const ArmModel& m, std::mt19937& rng, double margin_rad = 0.05) {
  JointVec q(m.n_joints());
  for (int i = 0; i < m.n_joints(); ++i) {
    double lo = m.limits().q_min_rad(i), hi = m.limits().q_max_rad(i);
    if (std::isinf(lo)) lo = -M_PI;
    if (std::isinf(hi)) hi = M_PI;
    q(i) = std::uniform_real_distribution<double>(lo + margin_rad, hi - margin_rad)(rng);
  }
  return q;
}

Eigen::VectorXd dyn(const JointVec& v) { return Eigen::VectorXd(v); }

// ---------------------------------------------------------------------------------------------
TEST(ArmModelJacobian, RootAndHandMatchFiniteDifferences) {
  std::mt19937 rng(2024);
  const double h = 1e-6;
  for (const auto& c : all_cases()) {
    const auto m = ArmModel::load(c.spec);
    const int n = m->n_joints();
    for (int trial = 0; trial < 5; ++trial) {
      const JointVec q = random_q(*m, rng);
      Jacobian J_root, J_hand;
      m->jacobian_root(q, J_root);
      m->jacobian_hand(q, J_hand);
      ASSERT_EQ(J_root.cols(), n);
      Eigen::Isometry3d T;
      m->fk(q, T);
      for (int i = 0; i < n; ++i) {
        JointVec qp = q, qm = q;
        qp(i) += h;
        qm(i) -= h;
        Eigen::Isometry3d Tp, Tm;
        m->fk(qp, Tp);
        m->fk(qm, Tm);
        const Eigen::Vector3d v_root = (Tp.translation() - Tm.translation()) / (2 * h);
        const Eigen::Vector3d w_root = rot_log(Tp.linear() * Tm.linear().transpose()) / (2 * h);
        // Body-frame angular velocity straight from R^T dR, not by rotating w_root.
        const Eigen::Vector3d w_hand = rot_log(Tm.linear().transpose() * Tp.linear()) / (2 * h);
        const Eigen::Vector3d v_hand = T.linear().transpose() * v_root;
        EXPECT_LT((J_root.col(i).head<3>() - v_root).norm(), 1e-6) << c.label << " joint " << i;
        EXPECT_LT((J_root.col(i).tail<3>() - w_root).norm(), 1e-6) << c.label << " joint " << i;
        EXPECT_LT((J_hand.col(i).head<3>() - v_hand).norm(), 1e-6) << c.label << " joint " << i;
        EXPECT_LT((J_hand.col(i).tail<3>() - w_hand).norm(), 1e-6) << c.label << " joint " << i;
      }
    }
  }
}

// tau_g = dV/dq, V = -sum m_j g . p_cj from the independent chain. The avatar arms have tilted
// bases (gravity not along link0's z); the 6-joint and mixed-joint models are included too.
TEST(ArmModelDynamics, GravityMatchesPotentialEnergyGradient) {
  std::mt19937 rng(99);
  for (const auto& c : all_cases()) {
    const auto m = ArmModel::load(c.spec);
    const ReferenceChain ref(c.spec.urdf_path, c.spec.root_link, c.spec.tip_link);
    ASSERT_EQ(ref.n(), m->n_joints()) << c.label;
    for (int trial = 0; trial < 5; ++trial) {
      const JointVec q = random_q(*m, rng);
      JointVec tau;
      m->gravity(q, tau);
      const Eigen::VectorXd tau_ref = ref.gravity_fd(dyn(q), c.spec.gravity_root);
      EXPECT_LT((dyn(tau) - tau_ref).cwiseAbs().maxCoeff(), 1e-6)
          << c.label << "\n model " << tau.transpose() << "\n ref   " << tau_ref.transpose();
    }
  }
}

TEST(ArmModelDynamics, GravityWithTiltedGravityVectorAndLoad) {
  // Panda to the flange with a 1.2 kg load beyond it, and gravity along an oblique axis.
  ArmModelSpec s = spec_for(kSrc + "/config/urdf/panda_arm.urdf", "panda_link0", "panda_link8");
  s.gravity_root = Eigen::Vector3d(2.0, -3.0, -8.0);
  s.load_mass_kg = 1.2;
  s.load_com_tip = Eigen::Vector3d(0.01, -0.02, 0.09);
  const auto m = ArmModel::load(s);
  const ReferenceChain ref(s.urdf_path, s.root_link, s.tip_link);
  std::mt19937 rng(5);
  for (int trial = 0; trial < 5; ++trial) {
    const JointVec q = random_q(*m, rng);
    JointVec tau;
    m->gravity(q, tau);
    const Eigen::VectorXd tau_ref = ref.gravity_fd(dyn(q), s.gravity_root, s.load_mass_kg, s.load_com_tip);
    EXPECT_LT((dyn(tau) - tau_ref).cwiseAbs().maxCoeff(), 1e-6);
  }
}

// The sensor + hand beyond the flange, given as a load on panda_link8, must hold the arm exactly
// as the model down to the palm does (gravity depends only on mass and CoM). Load from the URDF
// numbers by hand: sensor 0.347 kg at z = 0.02 in link8, SVH-type hand 1.3 kg at
// z = 0.02 + 0.02 + 0.075 = 0.115 (the -45 deg sensor turn leaves z unchanged).
TEST(ArmModelDynamics, LoadOnFlangeEqualsHandInUrdf) {
  const std::string urdf = kSrc + "/config/urdf/panda_arm.urdf";
  const auto palm = ArmModel::load(spec_for(urdf, "panda_link0", "palm"));
  ArmModelSpec s = spec_for(urdf, "panda_link0", "panda_link8");
  s.load_mass_kg = 0.347 + 1.3;
  s.load_com_tip = Eigen::Vector3d(0, 0, (0.347 * 0.02 + 1.3 * 0.115) / (0.347 + 1.3));
  const auto flange = ArmModel::load(s);
  std::mt19937 rng(6);
  for (int trial = 0; trial < 5; ++trial) {
    const JointVec q = random_q(*palm, rng);
    JointVec tau_palm, tau_flange;
    palm->gravity(q, tau_palm);
    flange->gravity(q, tau_flange);
    EXPECT_LT((tau_palm - tau_flange).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(ArmModelDynamics, MassMatrixMatchesLinkJacobiansAndIsPositiveDefinite) {
  std::mt19937 rng(31);
  for (const auto& c : all_cases()) {
    const auto m = ArmModel::load(c.spec);
    const ReferenceChain ref(c.spec.urdf_path, c.spec.root_link, c.spec.tip_link);
    for (int trial = 0; trial < 3; ++trial) {
      const JointVec q = random_q(*m, rng);
      JointMat M;
      m->mass(q, M);
      const Eigen::MatrixXd M_ref = ref.mass_fd(dyn(q));
      EXPECT_LT((Eigen::MatrixXd(M) - M_ref).cwiseAbs().maxCoeff(), 1e-6) << c.label << "\n" << M << "\n\n" << M_ref;
      EXPECT_LT((M - M.transpose()).cwiseAbs().maxCoeff(), 1e-12) << c.label;
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig{Eigen::MatrixXd(M)};
      EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0) << c.label;
    }
  }
}

// Lagrange: C(q, dq) dq = Mdot dq - 1/2 d/dq (dq^T M dq), both by central differences of M(q).
TEST(ArmModelDynamics, CoriolisMatchesMassMatrixDerivatives) {
  std::mt19937 rng(77);
  const double h = 1e-6;
  for (const auto& c : all_cases()) {
    const auto m = ArmModel::load(c.spec);
    const int n = m->n_joints();
    for (int trial = 0; trial < 3; ++trial) {
      const JointVec q = random_q(*m, rng, 0.1);
      JointVec dq(n);
      for (int i = 0; i < n; ++i) dq(i) = std::uniform_real_distribution<double>(-1.5, 1.5)(rng);
      JointVec tau_c;
      m->coriolis(q, dq, tau_c);

      JointMat Mp, Mm;
      m->mass(q + h * dq, Mp);
      m->mass(q - h * dq, Mm);
      const Eigen::VectorXd Mdot_dq = (Eigen::MatrixXd(Mp) - Eigen::MatrixXd(Mm)) / (2 * h) * dyn(dq);
      Eigen::VectorXd grad(n);
      for (int i = 0; i < n; ++i) {
        JointVec qp = q, qm = q;
        qp(i) += h;
        qm(i) -= h;
        m->mass(qp, Mp);
        m->mass(qm, Mm);
        grad(i) = (dq.dot(Mp * dq) - dq.dot(Mm * dq)) / (2 * h);
      }
      const Eigen::VectorXd expected = Mdot_dq - 0.5 * grad;
      EXPECT_LT((dyn(tau_c) - expected).cwiseAbs().maxCoeff(), 1e-6)
          << c.label << "\n model " << tau_c.transpose() << "\n fd    " << expected.transpose();
      // Passivity-type identity: dq^T (C dq) = 1/2 dq^T Mdot dq.
      EXPECT_NEAR(dq.dot(tau_c), 0.5 * dq.dot(Mdot_dq), 1e-6) << c.label;
      // Quadratic in dq.
      JointVec tau_c2;
      m->coriolis(q, 2.0 * dq, tau_c2);
      EXPECT_LT((tau_c2 - 4.0 * tau_c).cwiseAbs().maxCoeff(), 1e-9) << c.label;
    }
  }
}

// ---- frames by hand, from the URDF numbers ----
TEST(ArmModelFrames, SensorInHandFrame) {
  {
    // Avatar left: palm 0.09 beyond the hand mount, which is 0.02 beyond the sensor frame, and
    // 0.015 off the flange axis toward the palm side (+x).
    const auto m = ArmModel::load(configured_arm("avatar_left").spec);
    EXPECT_LT((m->T_hand_sensor().translation() - Eigen::Vector3d(-0.015, 0, -0.11)).norm(), 1e-12);
    EXPECT_LT((m->T_hand_sensor().linear() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  }
  {
    // Operator left: palm at (0, -0.08, 0.09) in the handle frame.
    const auto m = ArmModel::load(configured_arm("operator_left").spec);
    EXPECT_LT((m->T_hand_sensor().translation() - Eigen::Vector3d(0, 0.08, -0.11)).norm(), 1e-12);
  }
  {
    // Flange as tip and hand frame, sensor beyond it: 0.02 along z, turned -45 deg about z.
    ArmModelSpec s = spec_for(kSrc + "/config/urdf/panda_arm.urdf", "panda_link0", "panda_link8");
    s.ft_link = "ft_sensor";
    const auto m = ArmModel::load(s);
    EXPECT_LT((m->T_hand_sensor().translation() - Eigen::Vector3d(0, 0, 0.02)).norm(), 1e-12);
    const Eigen::Matrix3d Rz = Eigen::AngleAxisd(-M_PI / 4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    EXPECT_LT((m->T_hand_sensor().linear() - Rz).norm(), 1e-12);
    // ft_link "" = tip_link.
    s.ft_link = "";
    EXPECT_LT((ArmModel::load(s)->T_hand_sensor().matrix() - Eigen::Matrix4d::Identity()).norm(), 1e-12);
  }
}

TEST(ArmModelFrames, HandOffsetAfterTip) {
  const std::string urdf = kSrc + "/config/urdf/panda_arm.urdf";
  ArmModelSpec s = spec_for(urdf, "panda_link0", "panda_link8");
  s.hand_xyz = Eigen::Vector3d(0.01, -0.02, 0.15);
  s.hand_rpy = Eigen::Vector3d(0.1, -0.2, 0.3);
  const auto m = ArmModel::load(s);
  // URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll).
  Eigen::Isometry3d T_tip_hand = Eigen::Isometry3d::Identity();
  T_tip_hand.linear() = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()) *
                         Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()))
                            .toRotationMatrix();
  T_tip_hand.translation() = s.hand_xyz;
  std::mt19937 rng(8);
  for (int trial = 0; trial < 5; ++trial) {
    const JointVec q = random_q(*m, rng);
    Eigen::Isometry3d T_hand, T_tip;
    m->fk(q, T_hand);
    m->fk_tip(q, T_tip);
    EXPECT_LT(((T_tip * T_tip_hand).matrix() - T_hand.matrix()).norm(), 1e-12);
  }
  EXPECT_LT((m->T_hand_tip().matrix() - T_tip_hand.inverse().matrix()).norm(), 1e-12);
}

// The avatar's common frame is the midpoint between the shoulders (joint 2 of each arm, the
// Panda's shoulder, 0.333 m up link0's z); the shoulders are under 0.9 m apart.
TEST(ArmModelFrames, AvatarShouldersAroundCommonFrame) {
  Eigen::Vector3d shoulder[2];
  for (int s = 0; s < 2; ++s) {
    const auto m = ArmModel::load(configured_arm(s == 0 ? "avatar_left" : "avatar_right").spec);
    shoulder[s] = m->T_root_base() * Eigen::Vector3d(0, 0, 0.333);
  }
  EXPECT_LT((0.5 * (shoulder[0] + shoulder[1])).norm(), 1e-6);
  EXPECT_LT((shoulder[0] - shoulder[1]).norm(), 0.9);
  EXPECT_GT(shoulder[0].y(), 0.0);  // left arm on the left
}

// ---- realtime contract: no heap allocation in any query after load ----
TEST(ArmModelRealtime, QueriesDoNotAllocate) {
  for (const auto& c : all_cases()) {
    const auto m = ArmModel::load(c.spec);
    const int n = m->n_joints();
    JointVec q = JointVec::Constant(n, 0.3), dq = JointVec::Constant(n, 0.2), tau;
    Eigen::Isometry3d T;
    Jacobian J;
    JointMat M;
    // No warm-up: even the first queries after load must not allocate.
    telemand::test::AllocGuard guard;
    for (int k = 0; k < 3; ++k) {
      m->fk(q, T);
      m->fk_tip(q, T);
      m->jacobian_root(q, J);
      m->jacobian_hand(q, J);
      m->gravity(q, tau);
      m->coriolis(q, dq, tau);
      m->mass(q, M);
      q(0) += 0.01;
    }
    EXPECT_EQ(guard.allocations(), 0u) << c.label;
    EXPECT_EQ(guard.deallocations(), 0u) << c.label;
  }
}

// Time per call, for the report (no assertion: the VM is noisy).
TEST(ArmModelRealtime, TimePerCall) {
  const auto m = ArmModel::load(configured_arm("avatar_left").spec);
  JointVec q = configured_arm("avatar_left").q_initial, dq = JointVec::Constant(7, 0.3), tau;
  Eigen::Isometry3d T;
  Jacobian J;
  JointMat M;
  const int kN = 20000;
  const auto time_ns = [&](auto&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < kN; ++k) {
      q(0) = 0.1 + 1e-6 * k;
      f();
    }
    return std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count() / kN;
  };
  const double t_fk = time_ns([&] { m->fk(q, T); });
  const double t_jr = time_ns([&] { m->jacobian_root(q, J); });
  const double t_jh = time_ns([&] { m->jacobian_hand(q, J); });
  const double t_g = time_ns([&] { m->gravity(q, tau); });
  const double t_c = time_ns([&] { m->coriolis(q, dq, tau); });
  const double t_m = time_ns([&] { m->mass(q, M); });
  std::printf("ArmModel ns/call (7 joints): fk %.0f, jacobian_root %.0f, jacobian_hand %.0f, gravity %.0f, "
              "coriolis %.0f, mass %.0f\n",
              t_fk, t_jr, t_jh, t_g, t_c, t_m);
  RecordProperty("fk_ns", static_cast<int>(t_fk));
  RecordProperty("mass_ns", static_cast<int>(t_m));
}

// ---- configured arms: working pose and demo workspace ----
// The common working pose (config/telemand.yaml `arms:` header): palms at (0.38, +-0.20, -0.35) m,
// palm facing down and the approach pitched 15 deg down toward the table: R = Ry(90 deg + 15 deg),
// i.e. z_hand = (cos15, 0, -sin15), x_hand = (-sin15, 0, -cos15).
constexpr double kApproachPitchRad = 15.0 * kDeg;
Eigen::Isometry3d working_pose(bool left, const Eigen::Vector3d& offset = Eigen::Vector3d::Zero()) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(M_PI / 2 + kApproachPitchRad, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.38, left ? 0.20 : -0.20, -0.35) + offset;
  return T;
}

TEST(ArmConfig, WorkingPoseRotationByHand) {
  const Eigen::Matrix3d R = working_pose(true).linear();
  const double c = std::cos(15 * kDeg), s = std::sin(15 * kDeg);
  EXPECT_LT((R.col(2) - Eigen::Vector3d(c, 0, -s)).norm(), 1e-12);   // approach: forward, 15 deg down
  EXPECT_LT((R.col(0) - Eigen::Vector3d(-s, 0, -c)).norm(), 1e-12);  // palm normal: down, slightly back
  EXPECT_LT((R.col(1) - Eigen::Vector3d(0, 1, 0)).norm(), 1e-12);
}

double min_limit_distance(const ArmModel& m, const JointVec& q) {
  double d = 1e9;
  for (int i = 0; i < m.n_joints(); ++i) {
    d = std::min({d, q(i) - m.limits().q_min_rad(i), m.limits().q_max_rad(i) - q(i)});
  }
  return d;
}

TEST(ArmConfig, InitialConfigurationsPutPalmsAtTheCommonWorkingPose) {
  Eigen::Isometry3d palm[4];
  for (int a = 0; a < 4; ++a) {
    const ConfiguredArm c = configured_arm(kArmNames[a]);
    const auto m = ArmModel::load(c.spec);
    ASSERT_EQ(c.q_initial.size(), m->n_joints()) << kArmNames[a];
    ASSERT_EQ(c.q_null.size(), m->n_joints()) << kArmNames[a];
    m->fk(c.q_initial, palm[a]);
    const bool left = std::string(kArmNames[a]).find("left") != std::string::npos;
    const Eigen::Isometry3d T_goal = working_pose(left);
    EXPECT_LT((palm[a].translation() - T_goal.translation()).norm(), 1e-4) << kArmNames[a];
    EXPECT_LT(Eigen::AngleAxisd(palm[a].linear() * T_goal.linear().transpose()).angle(), 0.05 * kDeg) << kArmNames[a];
    EXPECT_GE(min_limit_distance(*m, c.q_initial), 10 * kDeg) << kArmNames[a];
    EXPECT_GE(min_limit_distance(*m, c.q_null), 10 * kDeg) << kArmNames[a];
  }
  // Operator and avatar palms of one side coincide in their common frames (1 mm, 0.5 deg).
  for (int side = 0; side < 2; ++side) {
    const Eigen::Isometry3d& op = palm[side];
    const Eigen::Isometry3d& av = palm[2 + side];
    EXPECT_LT((op.translation() - av.translation()).norm(), 1e-3) << kArmNames[side];
    EXPECT_LT(Eigen::AngleAxisd(op.linear() * av.linear().transpose()).angle(), 0.5 * kDeg) << kArmNames[side];
  }
}

// From the working pose: +0.20 m forward, +-0.15 m sideways, -0.15 m down (the avatar presses
// onto a table) and the corners of that box, and back. KDL's LMA solver seeded with q_initial
// (the continuous motion from the working pose), palm orientation kept; every joint at least
// 10 deg from its limits.
TEST(ArmConfig, DemoWorkspaceReachableWithJointLimitMargin) {
  const std::vector<Eigen::Vector3d> offsets = {
      {0.20, 0, 0},  {0, 0.15, 0},     {0, -0.15, 0},     {0, 0, -0.15},     {0.20, 0.15, 0},
      {0.20, -0.15, 0}, {0.20, 0, -0.15}, {0.20, 0.15, -0.15}, {0.20, -0.15, -0.15}, {0, 0.15, -0.15},
      {0, -0.15, -0.15}, {0, 0, 0}};
  for (const char* name : kArmNames) {
    const ConfiguredArm c = configured_arm(name);
    const auto m = ArmModel::load(c.spec);
    const int n = m->n_joints();
    const bool left = std::string(name).find("left") != std::string::npos;
    KDL::ChainIkSolverPos_LMA ik(m->chain(), 1e-12, 2000);
    double worst = 1e9;
    for (const auto& off : offsets) {
      const Eigen::Isometry3d T_goal = working_pose(left, off);
      KDL::Frame F_goal;
      for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k) F_goal.M(r, k) = T_goal.linear()(r, k);
        F_goal.p(r) = T_goal.translation()(r);
      }
      KDL::JntArray q_seed(static_cast<unsigned>(n)), q_out(static_cast<unsigned>(n));
      for (int i = 0; i < n; ++i) q_seed(i) = c.q_initial(i);
      ik.CartToJnt(q_seed, F_goal, q_out);
      JointVec q(n);
      for (int i = 0; i < n; ++i) q(i) = q_out(i);
      Eigen::Isometry3d T;
      m->fk(q, T);
      EXPECT_LT((T.translation() - T_goal.translation()).norm(), 1e-6) << name << " offset " << off.transpose();
      EXPECT_LT(Eigen::AngleAxisd(T.linear() * T_goal.linear().transpose()).angle(), 1e-6)
          << name << " offset " << off.transpose();
      const double d = min_limit_distance(*m, q);
      EXPECT_GE(d, 10 * kDeg) << name << " offset " << off.transpose() << " q " << q.transpose();
      worst = std::min(worst, d);
    }
    std::printf("%s: smallest joint-limit distance over the workspace %.1f deg\n", name, worst / kDeg);
  }
}


// ---- avatar hands: the hand, not the forearm or wrist, reaches lowest (touches the table) ----
// Lowest point (root-frame z) of one URDF collision primitive whose frame is T_root_geom.
// Sphere: centre - r. Cylinder (axis a = local z, unit): the lowest rim point lies |a_z| L/2
// below the centre along the axis and r sqrt(1 - a_z^2) below it across. Box: sum over the
// local axes of half-size times |R(2, i)| (support function of the box in -z).
double lowest_z(const urdf::Geometry& g, const Eigen::Isometry3d& T_root_geom) {
  const double zc = T_root_geom.translation().z();
  const Eigen::Matrix3d& R = T_root_geom.linear();
  switch (g.type) {
    case urdf::Geometry::SPHERE:
      return zc - static_cast<const urdf::Sphere&>(g).radius;
    case urdf::Geometry::CYLINDER: {
      const auto& c = static_cast<const urdf::Cylinder&>(g);
      const double az = R(2, 2);
      return zc - std::abs(az) * 0.5 * c.length - c.radius * std::sqrt(std::max(0.0, 1.0 - az * az));
    }
    case urdf::Geometry::BOX: {
      const auto& b = static_cast<const urdf::Box&>(g);
      return zc - 0.5 * (std::abs(R(2, 0)) * b.dim.x + std::abs(R(2, 1)) * b.dim.y + std::abs(R(2, 2)) * b.dim.z);
    }
    default:
      throw std::runtime_error("lowest_z: unsupported collision geometry");
  }
}

TEST(AvatarHandLowest, LowestPointOfPrimitivesByHand) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0.1, 0.2, 0.5);
  urdf::Sphere sph;
  sph.radius = 0.04;
  EXPECT_NEAR(lowest_z(sph, T), 0.46, 1e-12);
  // Cylinder r = 0.05, L = 0.2, tilted 30 deg from the vertical: 0.1 cos30 + 0.05 sin30 below the centre.
  urdf::Cylinder cyl;
  cyl.radius = 0.05;
  cyl.length = 0.2;
  T.linear() = Eigen::AngleAxisd(M_PI / 6, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_NEAR(lowest_z(cyl, T), 0.5 - 0.1 * std::cos(M_PI / 6) - 0.05 * 0.5, 1e-12);
  // Box 0.2 x 0.1 x 0.4 turned 90 deg about x: its y half-size (0.05) points down.
  urdf::Box box;
  box.dim = urdf::Vector3(0.2, 0.1, 0.4);
  T.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_NEAR(lowest_z(box, T), 0.45, 1e-12);
  // Same box turned 45 deg about y: (0.1 + 0.2) / sqrt(2) below the centre.
  T.linear() = Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_NEAR(lowest_z(box, T), 0.5 - 0.3 / std::sqrt(2.0), 1e-12);
}

// Lowest collision point per link on the chain root -> palm, link frames from the independent
// urdfdom+Eigen reference chain (not from KDL).
std::map<std::string, double> lowest_per_link(const urdf::ModelInterface& model, const ReferenceChain& ref,
                                              const JointVec& q) {
  std::map<std::string, double> out;
  const auto frames = ref.frames(dyn(q));
  for (std::size_t j = 0; j < ref.links().size(); ++j) {
    const auto link = model.getLink(ref.links()[j].name);
    for (const auto& col : link->collision_array) {
      const double z = lowest_z(*col->geometry, frames[j] * telemand::test::to_iso(col->origin));
      const auto it = out.find(link->name);
      out[link->name] = it == out.end() ? z : std::min(it->second, z);
    }
  }
  return out;
}

// reach_press keyframe offsets (config/scenarios/reach_press.yaml, relative to the start pose,
// common frame) at the start height: start, forward, forward + sideways.
std::vector<Eigen::Vector3d> reach_press_level_offsets(const char* side) {
  const YAML::Node sc = YAML::LoadFile(kSrc + "/config/scenarios/reach_press.yaml");
  std::vector<Eigen::Vector3d> out;
  for (const auto& kf : sc["hands"][side]["keyframes"]) {
    const Eigen::Vector3d off = vec3(kf["xyz_m"]);
    if (std::abs(off.z()) > 1e-9) continue;
    bool seen = false;
    for (const auto& o : out) seen = seen || (o - off).norm() < 1e-9;
    if (!seen) out.push_back(off);
  }
  return out;
}

// The avatar presses onto a table below its hands (sim_ode: table top ~0.11 m below the start
// palms). The wrist F/T sensor measures the contact only if the hand touches first: at
// q_initial and at every reach_press pose lowered by 0, 5 and 10 cm (KDL LMA from q_initial), the
// hand's lowest collision point must lie at least 3 cm below that of every arm link
// (panda_link0..7 and the sensor).
TEST(AvatarHandLowest, HandIsAtLeast3cmBelowEveryArmLink) {
  for (const char* name : {"avatar_left", "avatar_right"}) {
    const ConfiguredArm c = configured_arm(name);
    const auto m = ArmModel::load(c.spec);
    const auto model = urdf::parseURDFFile(c.spec.urdf_path);
    ASSERT_TRUE(model);
    const ReferenceChain ref(c.spec.urdf_path, c.spec.root_link, c.spec.tip_link);
    const bool left = std::string(name) == "avatar_left";
    const std::string prefix = left ? "left_" : "right_";
    const std::string hand = prefix + "hand";
    KDL::ChainIkSolverPos_LMA ik(m->chain(), 1e-12, 2000);
    const int n = m->n_joints();

    std::vector<std::pair<std::string, JointVec>> poses = {{"q_initial", c.q_initial}};
    for (const Eigen::Vector3d& level : reach_press_level_offsets(left ? "left" : "right")) {
      for (const double dz : {0.0, -0.05, -0.10}) {
        const Eigen::Vector3d off = level + Eigen::Vector3d(0, 0, dz);
        const Eigen::Isometry3d T_goal = working_pose(left, off);
        KDL::Frame F_goal;
        for (int r = 0; r < 3; ++r) {
          for (int k = 0; k < 3; ++k) F_goal.M(r, k) = T_goal.linear()(r, k);
          F_goal.p(r) = T_goal.translation()(r);
        }
        KDL::JntArray q_seed(static_cast<unsigned>(n)), q_out(static_cast<unsigned>(n));
        for (int i = 0; i < n; ++i) q_seed(i) = c.q_initial(i);
        ik.CartToJnt(q_seed, F_goal, q_out);
        JointVec q(n);
        for (int i = 0; i < n; ++i) q(i) = q_out(i);
        // The reference chain's palm must be where the IK put it (KDL and urdfdom agree).
        EXPECT_LT((ref.tip(dyn(q)).translation() - T_goal.translation()).norm(), 1e-6) << name << " " << off.transpose();
        std::ostringstream label;
        label << "offset (" << off.transpose() << ")";
        poses.emplace_back(label.str(), q);
      }
    }
    double worst = 1e9;
    for (const auto& [label, q] : poses) {
      const auto low = lowest_per_link(*model, ref, q);
      ASSERT_EQ(low.count(hand), 1u) << hand << " has no collision geometry";
      std::string arm_link;
      double arm_z = 1e9;
      for (const auto& [link, z] : low) {
        if (link == hand) continue;
        if (z < arm_z) {
          arm_z = z;
          arm_link = link;
        }
      }
      const double margin = arm_z - low.at(hand);
      EXPECT_GE(margin, 0.03) << name << " " << label << ": hand lowest z " << low.at(hand) << ", " << arm_link
                              << " lowest z " << arm_z;
      worst = std::min(worst, margin);
    }
    std::printf("%s: hand at least %.3f m below every arm link over q_initial and %zu reach_press poses\n", name,
                worst, poses.size() - 1);
  }
}

}  // namespace
