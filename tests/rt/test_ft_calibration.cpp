// F/T sensor calibration (paper, "Force-Torque Sensor Calibration"): least-squares core against a
// hand-worked case and an independent QR solve, recovery from noisy samples against the predicted
// estimator covariance, refusals, the sample accumulator, and the generated pose set against an
// independent urdfdom/Eigen kinematic chain.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <vector>

#include "common/alloc_guard.hpp"
#include "model_reference.hpp"
#include "telemand/rt/ft_calibration.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

using namespace telemand::rt;

namespace {

constexpr double kDeg = M_PI / 180.0;

// Sensor noise per sample (HARDWARE.md, OnRobot HEX-E): Fx, Fy, Fz (N), Tx, Ty, Tz (Nm).
const Vector6 kNoiseStd = (Vector6() << 0.035, 0.035, 0.15, 0.002, 0.002, 0.001).finished();

// A reading generated straight from the model equations (not through correct_wrench).
Vector6 reading(const FtCalibration& truth, const Eigen::Vector3d& g) {
  const Eigen::Vector3d w = truth.load_mass_kg * g;
  Vector6 F;
  F.head<3>() = truth.bias_force_N + w;
  F.tail<3>() = truth.bias_torque_Nm + truth.load_com_sensor_m.cross(w);
  return F;
}

FtCalibration some_truth() {
  FtCalibration t;
  t.bias_force_N = Eigen::Vector3d(1.2, -0.8, 2.5);
  t.bias_torque_Nm = Eigen::Vector3d(0.04, -0.03, 0.015);
  t.load_mass_kg = 1.3;
  t.load_com_sensor_m = Eigen::Vector3d(0.004, -0.003, 0.095);
  return t;
}

// 20 gravity vectors of 9.81 m/s^2 from random rotations (seeded).
std::vector<Eigen::Vector3d> random_gravity(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  std::vector<Eigen::Vector3d> g;
  for (int i = 0; i < n; ++i) g.push_back(9.81 * Eigen::Vector3d(nd(rng), nd(rng), nd(rng)).normalized());
  return g;
}

// Independent least squares: the full 6n x 10 design matrix, column-pivoting Householder QR.
Eigen::VectorXd qr_solve(const std::vector<FtPoseMeasurement>& poses) {
  const int n = static_cast<int>(poses.size());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(6 * n, 10);
  Eigen::VectorXd b(6 * n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& g = poses[static_cast<std::size_t>(i)].g_sensor;
    A.block(6 * i, 0, 3, 3).setIdentity();
    A.block(6 * i, 6, 3, 1) = g;
    A.block(6 * i + 3, 3, 3, 3).setIdentity();
    // t = b_t + c x (m g): c x w = -w x c; rows of -[g]x written out.
    A(6 * i + 3, 8) = g.z();
    A(6 * i + 3, 9) = -g.y();
    A(6 * i + 4, 7) = -g.z();
    A(6 * i + 4, 9) = g.x();
    A(6 * i + 5, 7) = g.y();
    A(6 * i + 5, 8) = -g.x();
    b.segment(6 * i, 6) = poses[static_cast<std::size_t>(i)].F_sensor_mean;
  }
  return A.colPivHouseholderQr().solve(b);
}

std::unique_ptr<ArmModel> avatar_arm(bool right) {
  ArmModelSpec s;
  s.urdf_path = std::string(TELEMAND_SOURCE_DIR) + "/config/urdf/avatar.urdf";
  s.root_link = "avatar_torso";
  const std::string p = right ? "right_" : "left_";
  s.base_link = p + "panda_link0";
  s.tip_link = p + "palm";
  s.ft_link = p + "ft_sensor";
  return ArmModel::load(s);
}

// q_initial of config/telemand.yaml (arms.avatar_*.q_initial).
JointVec q_initial(bool right) {
  JointVec q(7);
  if (right) {
    q << -1.703111, -0.590478, 0.428922, -2.762773, 2.411194, 1.614012, -0.588355;
  } else {
    q << 1.142086, -0.511067, 0.077323, -2.700917, -2.293203, 1.828640, 2.321242;
  }
  return q;
}

// Corners of the avatar hand's collision box (config/urdf/avatar.urdf, <link name="*_hand">: box
// 0.085 x 0.095 x 0.21 centred at (0.0175, 0, 0.105) in the hand link; the palm frame sits at
// (0.02, 0, 0.1) of it, same axes) in the palm (hand) frame.
std::vector<Eigen::Vector3d> hand_box_corners() {
  std::vector<Eigen::Vector3d> pts;
  for (int a : {-1, 1}) {
    for (int b : {-1, 1}) {
      for (int c : {-1, 1}) pts.emplace_back(0.0175 - 0.02 + a * 0.0425, b * 0.0475, 0.105 - 0.1 + c * 0.105);
    }
  }
  return pts;
}

}  // namespace

// ------------------------------------------------------------------ least squares ----

// Six poses with gravity (|g| = 10) along +-x, +-y, +-z. Truth: b_f = (1, -2, 3) N,
// b_t = (0.1, 0.2, -0.3) Nm, m = 0.5 kg, c = (0.01, 0.02, 0.1) m, so m g = 5 N along the axis.
// Readings worked by hand, t = b_t + c x (m g):
//   +x: f = (6, -2, 3),  c x (5,0,0) = (0, 0.5, -0.1)   -> t = (0.1, 0.7, -0.4)
//   -x: f = (-4, -2, 3), c x (-5,0,0) = (0, -0.5, 0.1)  -> t = (0.1, -0.3, -0.2)
//   +y: f = (1, 3, 3),   c x (0,5,0) = (-0.5, 0, 0.05)  -> t = (-0.4, 0.2, -0.25)
//   -y: f = (1, -7, 3),  c x (0,-5,0) = (0.5, 0, -0.05) -> t = (0.6, 0.2, -0.35)
//   +z: f = (1, -2, 8),  c x (0,0,5) = (0.1, -0.05, 0)  -> t = (0.2, 0.15, -0.3)
//   -z: f = (1, -2, -2), c x (0,0,-5) = (-0.1, 0.05, 0) -> t = (0.0, 0.25, -0.3)
// For this set the equilibrated normal matrix is the identity (the +- pairs cancel every cross
// term; sum |g|^2 I - g g^T = 400 I for the m c block): condition 1. The unit directions have mean 0
// and scatter I/3: spread asin(sqrt(2/3)) = 54.7356 deg.
TEST(FtCalibrationSolve, HandWorkedSixAxisCase) {
  auto pose = [](double gx, double gy, double gz, std::array<double, 6> F) {
    FtPoseMeasurement p;
    p.g_sensor = Eigen::Vector3d(gx, gy, gz);
    for (int i = 0; i < 6; ++i) p.F_sensor_mean[i] = F[static_cast<std::size_t>(i)];
    return p;
  };
  const std::vector<FtPoseMeasurement> poses = {
      pose(10, 0, 0, {6, -2, 3, 0.1, 0.7, -0.4}),  pose(-10, 0, 0, {-4, -2, 3, 0.1, -0.3, -0.2}),
      pose(0, 10, 0, {1, 3, 3, -0.4, 0.2, -0.25}), pose(0, -10, 0, {1, -7, 3, 0.6, 0.2, -0.35}),
      pose(0, 0, 10, {1, -2, 8, 0.2, 0.15, -0.3}), pose(0, 0, -10, {1, -2, -2, 0.0, 0.25, -0.3}),
  };
  const FtSolveResult r = solve_ft_calibration(poses, FtSolveLimits{});
  ASSERT_TRUE(r.ok()) << r.reason.data();
  EXPECT_NEAR((r.estimate.bias_force_N - Eigen::Vector3d(1, -2, 3)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((r.estimate.bias_torque_Nm - Eigen::Vector3d(0.1, 0.2, -0.3)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(r.estimate.load_mass_kg, 0.5, 1e-12);
  EXPECT_NEAR((r.estimate.load_com_sensor_m - Eigen::Vector3d(0.01, 0.02, 0.1)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(r.condition, 1.0, 1e-12);
  EXPECT_NEAR(r.direction_spread_rad, std::asin(std::sqrt(2.0 / 3.0)), 1e-12);
  EXPECT_NEAR(r.direction_spread_rad / kDeg, 54.7356, 1e-4);
  EXPECT_LT(r.rms_force_N, 1e-12);
  EXPECT_LT(r.rms_torque_Nm, 1e-12);
  EXPECT_EQ(r.n_poses, 6);
}

TEST(FtCalibrationSolve, NoiseFreeSyntheticDataIsRecoveredExactly) {
  for (unsigned seed : {1u, 2u, 3u, 4u}) {
    FtCalibration truth = some_truth();
    truth.load_com_sensor_m += Eigen::Vector3d(0.01 * seed, -0.02, 0.003 * seed);
    std::vector<FtPoseMeasurement> poses;
    for (const auto& g : random_gravity(20, seed)) poses.push_back({g, reading(truth, g)});
    telemand::test::AllocGuard guard;
    const FtSolveResult r = solve_ft_calibration(poses, FtSolveLimits{});
    EXPECT_EQ(guard.allocations(), 0u);
    ASSERT_TRUE(r.ok()) << r.reason.data();
    EXPECT_LT((r.estimate.bias_force_N - truth.bias_force_N).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((r.estimate.bias_torque_Nm - truth.bias_torque_Nm).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT(std::abs(r.estimate.load_mass_kg - truth.load_mass_kg), 1e-9);
    EXPECT_LT((r.estimate.load_com_sensor_m - truth.load_com_sensor_m).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT(r.rms_force_N, 1e-9);
    EXPECT_LT(r.rms_torque_Nm, 1e-10);
    // The corrected wrench at every pose is zero: the estimate is what correct_wrench consumes.
    for (const auto& p : poses) {
      EXPECT_LT(correct_wrench(p.F_sensor_mean, r.estimate, p.g_sensor, Eigen::Isometry3d::Identity()).norm(), 1e-9);
    }
  }
}

TEST(FtCalibrationSolve, MatchesAnIndependentQrSolveOnNoisyData) {
  std::mt19937 rng(7);
  std::normal_distribution<double> nd(0.0, 1.0);
  const FtCalibration truth = some_truth();
  std::vector<FtPoseMeasurement> poses;
  for (const auto& g : random_gravity(20, 11)) {
    Vector6 F = reading(truth, g);
    for (int k = 0; k < 6; ++k) F[k] += 0.05 * kNoiseStd[k] * nd(rng) * 10.0;
    poses.push_back({g, F});
  }
  const FtSolveResult r = solve_ft_calibration(poses, FtSolveLimits{});
  ASSERT_TRUE(r.ok()) << r.reason.data();
  const Eigen::VectorXd x = qr_solve(poses);
  EXPECT_LT((r.estimate.bias_force_N - x.segment<3>(0)).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT((r.estimate.bias_torque_Nm - x.segment<3>(3)).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_NEAR(r.estimate.load_mass_kg, x[6], 1e-10);
  EXPECT_LT((r.estimate.load_com_sensor_m - x.segment<3>(7) / x[6]).cwiseAbs().maxCoeff(), 1e-10);
  // Residual RMS recomputed here from the QR solution.
  double sf = 0.0, st = 0.0;
  for (const auto& p : poses) {
    const Eigen::Vector3d w = x[6] * p.g_sensor;
    sf += (p.F_sensor_mean.head<3>() - x.segment<3>(0) - w).squaredNorm();
    st += (p.F_sensor_mean.tail<3>() - x.segment<3>(3) + p.g_sensor.cross(Eigen::Vector3d(x.segment<3>(7))))
              .squaredNorm();
  }
  EXPECT_NEAR(r.rms_force_N, std::sqrt(sf / 20.0), 1e-10);
  EXPECT_NEAR(r.rms_torque_Nm, std::sqrt(st / 20.0), 1e-10);
}

// Noisy samples as the sensor gives them (HARDWARE.md noise per sample, 100 samples per pose), on
// the pose set generated for the right avatar arm, gravity from the independent reference chain.
// Tolerance: 4 standard deviations of the estimator, predicted by linear error propagation
// cov(x) = P A^T S A P, P = (A^T A)^-1, S = diag(noise^2 / 100), computed here with dynamic Eigen;
// 300 repetitions also check that the estimator is unbiased and its spread is the predicted one.
TEST(FtCalibrationSolve, RecoversBiasMassAndComFromNoisySamples) {
  const auto model = avatar_arm(true);
  const FtPoseSet set = generate_ft_poses(*model, q_initial(true), FtPoseSetParams{}, hand_box_corners());
  const telemand::test::ReferenceChain sensor_chain(model->spec().urdf_path, "avatar_torso", "right_ft_sensor");
  std::vector<Eigen::Vector3d> g;
  for (const JointVec& q : set.poses) {
    const Eigen::Isometry3d T = sensor_chain.tip(Eigen::VectorXd(q));
    g.push_back(T.linear().transpose() * Eigen::Vector3d(0, 0, -9.81));
  }
  // Predicted standard deviations of [b_f, b_t, m, m c] (then c by first-order propagation).
  const int n = static_cast<int>(g.size());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(6 * n, 10);
  Eigen::VectorXd s2(6 * n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& gi = g[static_cast<std::size_t>(i)];
    A.block(6 * i, 0, 3, 3).setIdentity();
    A.block(6 * i, 6, 3, 1) = gi;
    A.block(6 * i + 3, 3, 3, 3).setIdentity();
    Eigen::Matrix3d S;
    S << 0, -gi.z(), gi.y(), gi.z(), 0, -gi.x(), -gi.y(), gi.x(), 0;
    A.block(6 * i + 3, 7, 3, 3) = -S;
    for (int k = 0; k < 6; ++k) s2[6 * i + k] = kNoiseStd[k] * kNoiseStd[k] / 100.0;
  }
  const Eigen::MatrixXd P = (A.transpose() * A).inverse();
  const Eigen::MatrixXd cov = P * A.transpose() * s2.asDiagonal() * A * P;
  const FtCalibration truth = some_truth();
  // c = (m c) / m: dc = (d(mc) - c dm) / m.
  Eigen::MatrixXd Jc = Eigen::MatrixXd::Zero(3, 10);
  Jc.block(0, 7, 3, 3) = Eigen::Matrix3d::Identity() / truth.load_mass_kg;
  Jc.col(6) = -truth.load_com_sensor_m / truth.load_mass_kg;
  const Eigen::Matrix3d cov_c = Jc * cov * Jc.transpose();
  Eigen::VectorXd sd(13);
  for (int k = 0; k < 10; ++k) sd[k] = std::sqrt(cov(k, k));
  for (int k = 0; k < 3; ++k) sd[10 + k] = std::sqrt(cov_c(k, k));
  std::printf("predicted sd: b_f %.4f %.4f %.4f N, b_t %.5f %.5f %.5f Nm, m %.5f kg, c %.2e %.2e %.2e m\n", sd[0],
              sd[1], sd[2], sd[3], sd[4], sd[5], sd[6], sd[10], sd[11], sd[12]);

  std::mt19937 rng(42);
  std::normal_distribution<double> nd(0.0, 1.0);
  constexpr int kTrials = 300;
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(13), sum_sq = Eigen::VectorXd::Zero(13);
  FtSampleAccumulator acc;
  JointVec q_dummy = JointVec::Zero(7);
  for (int trial = 0; trial < kTrials; ++trial) {
    std::vector<FtPoseMeasurement> poses;
    for (const auto& gi : g) {
      const Vector6 F0 = reading(truth, gi);
      acc.start(100, 7);
      std::uint64_t seq = 0;
      while (!acc.complete()) {
        Vector6 F = F0;
        for (int k = 0; k < 6; ++k) F[k] += kNoiseStd[k] * nd(rng);
        acc.add(++seq, F, q_dummy);
      }
      poses.push_back({gi, acc.mean()});
    }
    const FtSolveResult r = solve_ft_calibration(poses, FtSolveLimits{});
    ASSERT_TRUE(r.ok()) << r.reason.data();
    Eigen::VectorXd e(13);
    e.segment<3>(0) = r.estimate.bias_force_N - truth.bias_force_N;
    e.segment<3>(3) = r.estimate.bias_torque_Nm - truth.bias_torque_Nm;
    e[6] = r.estimate.load_mass_kg - truth.load_mass_kg;
    e.segment<3>(7) =
        r.estimate.load_mass_kg * r.estimate.load_com_sensor_m - truth.load_mass_kg * truth.load_com_sensor_m;
    e.segment<3>(10) = r.estimate.load_com_sensor_m - truth.load_com_sensor_m;
    for (int k = 0; k < 13; ++k) {
      ASSERT_LT(std::abs(e[k]), 4.5 * sd[k]) << "component " << k << " trial " << trial;
    }
    sum += e;
    sum_sq += e.cwiseProduct(e);
    if (trial == 0) {
      // Stated tolerances of one calibration (docs/calibration.md).
      EXPECT_LT(e.segment<3>(0).cwiseAbs().maxCoeff(), 0.02);     // N
      EXPECT_LT(e.segment<3>(3).cwiseAbs().maxCoeff(), 0.0005);   // Nm
      EXPECT_LT(std::abs(e[6]), 0.003);                           // kg
      EXPECT_LT(e.segment<3>(10).cwiseAbs().maxCoeff(), 0.0005);  // m
      std::printf("one calibration: residual RMS %.4f N / %.5f Nm, condition %.2f\n", r.rms_force_N, r.rms_torque_Nm,
                  r.condition);
    }
  }
  for (int k = 0; k < 13; ++k) {
    const double mean = sum[k] / kTrials;
    const double sd_emp = std::sqrt(sum_sq[k] / kTrials - mean * mean);
    EXPECT_LT(std::abs(mean), 4.0 * sd[k] / std::sqrt(kTrials)) << "bias of component " << k;
    EXPECT_GT(sd_emp / sd[k], 0.8) << "component " << k;
    EXPECT_LT(sd_emp / sd[k], 1.2) << "component " << k;
  }
}

// ------------------------------------------------------------------ refusals ----

TEST(FtCalibrationSolve, RefusesPosesOfOneOrientation) {
  const FtCalibration truth = some_truth();
  const Eigen::Vector3d g(1.0, -2.0, -9.5);
  std::vector<FtPoseMeasurement> poses(20, FtPoseMeasurement{g, reading(truth, g)});
  const FtSolveResult r = solve_ft_calibration(poses, FtSolveLimits{});
  EXPECT_EQ(r.status, FtSolveStatus::kPoorSpread);
  EXPECT_NEAR(r.direction_spread_rad, 0.0, 1e-6);
  EXPECT_GT(r.condition, 1e6);
  EXPECT_NE(std::string(r.reason.data()).find("spread 0.0 deg"), std::string::npos) << r.reason.data();
}

TEST(FtCalibrationSolve, RefusesTooLittleSpreadAndAnIllConditionedSet) {
  // Directions within 3 deg of one axis: spread about 2 deg < 10 deg.
  const FtCalibration truth = some_truth();
  std::vector<FtPoseMeasurement> poses;
  for (int i = 0; i < 20; ++i) {
    const double a = 3.0 * kDeg * std::cos(0.7 * i), b = 3.0 * kDeg * std::sin(1.3 * i);
    const Eigen::Vector3d g = 9.81 * Eigen::Vector3d(std::sin(a), std::sin(b), -1.0).normalized();
    poses.push_back({g, reading(truth, g)});
  }
  FtSolveResult r = solve_ft_calibration(poses, FtSolveLimits{});
  EXPECT_EQ(r.status, FtSolveStatus::kPoorSpread);
  EXPECT_LT(r.direction_spread_rad, 3.0 * kDeg);
  // Allowing that spread, the condition bound refuses it instead.
  FtSolveLimits lim;
  lim.min_direction_spread_rad = 0.0;
  r = solve_ft_calibration(poses, lim);
  EXPECT_EQ(r.status, FtSolveStatus::kIllConditioned);
  EXPECT_GT(r.condition, lim.max_condition);
  EXPECT_NE(std::string(r.reason.data()).find("condition number"), std::string::npos) << r.reason.data();
}

TEST(FtCalibrationSolve, RefusesAnInconsistentDataSet) {
  // Pose 8 was taken while something pushed the hand with 3 N: over the residual bound.
  const FtCalibration truth = some_truth();
  std::vector<FtPoseMeasurement> poses;
  for (const auto& g : random_gravity(20, 5)) poses.push_back({g, reading(truth, g)});
  poses[7].F_sensor_mean.head<3>() += Eigen::Vector3d(0.0, 3.0, 0.0);
  const FtSolveResult r = solve_ft_calibration(poses, FtSolveLimits{});
  EXPECT_EQ(r.status, FtSolveStatus::kResidualTooLarge);
  EXPECT_GT(r.rms_force_N, FtSolveLimits{}.max_rms_force_N);
  EXPECT_EQ(r.worst_pose, 7);
  EXPECT_NE(std::string(r.reason.data()).find("worst pose 8"), std::string::npos) << r.reason.data();
  // Under a looser bound the same data is accepted (the bound is what refuses it).
  FtSolveLimits loose;
  loose.max_rms_force_N = 10.0;
  loose.max_rms_torque_Nm = 10.0;
  EXPECT_TRUE(solve_ft_calibration(poses, loose).ok());
}

TEST(FtCalibrationSolve, RefusesTooFewPosesNonFiniteInputAndNegativeMass) {
  const FtCalibration truth = some_truth();
  std::vector<FtPoseMeasurement> poses;
  for (const auto& g : random_gravity(20, 9)) poses.push_back({g, reading(truth, g)});
  EXPECT_EQ(solve_ft_calibration(std::span(poses).first(3), FtSolveLimits{}).status, FtSolveStatus::kTooFewPoses);
  auto bad = poses;
  bad[4].F_sensor_mean[2] = std::nan("");
  EXPECT_EQ(solve_ft_calibration(bad, FtSolveLimits{}).status, FtSolveStatus::kNonFinite);
  FtCalibration negative = truth;
  negative.load_mass_kg = -0.4;
  std::vector<FtPoseMeasurement> neg;
  for (const auto& p : poses) neg.push_back({p.g_sensor, reading(negative, p.g_sensor)});
  EXPECT_EQ(solve_ft_calibration(neg, FtSolveLimits{}).status, FtSolveStatus::kBadMass);
}

// ------------------------------------------------------------------ accumulator ----

TEST(FtSampleAccumulator, AveragesOnlyNewSensorSamples) {
  FtSampleAccumulator acc;
  telemand::test::AllocGuard guard;
  acc.start(3, 2);
  JointVec q(2);
  Vector6 F = Vector6::Zero();
  // seq 1: F = 1, q = (0, 1); seq 1 again (ignored); seq 2: F = 2, q = (0, 2); seq 4: F = 6, q = (0, 6).
  F.setConstant(1.0);
  q << 0.0, 1.0;
  EXPECT_FALSE(acc.add(1, F, q));
  F.setConstant(100.0);
  EXPECT_FALSE(acc.add(1, F, q));
  F.setConstant(2.0);
  q << 0.0, 2.0;
  EXPECT_FALSE(acc.add(2, F, q));
  F.setConstant(6.0);
  q << 0.0, 6.0;
  EXPECT_TRUE(acc.add(4, F, q));
  EXPECT_TRUE(acc.complete());
  EXPECT_EQ(acc.count(), 3);
  // Mean 3, sample variance ((1-3)^2 + (2-3)^2 + (6-3)^2) / 2 = 7.
  EXPECT_NEAR((acc.mean() - Vector6::Constant(3.0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((acc.std_dev() - Vector6::Constant(std::sqrt(7.0))).norm(), 0.0, 1e-12);
  EXPECT_NEAR(acc.q_mean()[1], 3.0, 1e-12);
  // Full: further samples change nothing.
  F.setConstant(1000.0);
  EXPECT_TRUE(acc.add(5, F, q));
  EXPECT_NEAR(acc.mean()[0], 3.0, 1e-12);
  EXPECT_EQ(guard.allocations(), 0u);
}

// ------------------------------------------------------------------ pose set ----

TEST(FtPoseSet, GravityInSensorMatchesTheReferenceChain) {
  const auto model = avatar_arm(true);
  const telemand::test::ReferenceChain ref(model->spec().urdf_path, "avatar_torso", "right_ft_sensor");
  JointVec q = q_initial(true);
  for (int k = 0; k < 5; ++k) {
    q[4 + k % 3] += 0.3;
    const Eigen::Vector3d g_ref = ref.tip(Eigen::VectorXd(q)).linear().transpose() * Eigen::Vector3d(0, 0, -9.81);
    EXPECT_LT((gravity_in_sensor_at(*model, q) - g_ref).norm(), 1e-9);
  }
}

TEST(FtPoseSet, TwentyWellSpreadPosesAboveTheStartHeightInsideTheLimits) {
  for (const bool right : {true, false}) {
    const auto model = avatar_arm(right);
    const std::string p = right ? "right_" : "left_";
    const telemand::test::ReferenceChain palm(model->spec().urdf_path, "avatar_torso", p + "palm");
    const telemand::test::ReferenceChain sensor(model->spec().urdf_path, "avatar_torso", p + "ft_sensor");
    const JointVec q0 = q_initial(right);
    const FtPoseSetParams params;
    const auto corners = hand_box_corners();
    const FtPoseSet set = generate_ft_poses(*model, q0, params, corners);
    ASSERT_EQ(set.poses.size(), 20u);
    ASSERT_EQ(set.via.size(), 20u);
    EXPECT_LT((set.poses[0] - set.q_lift).norm(), 1e-12);
    const Eigen::Isometry3d T_palm0 = palm.tip(Eigen::VectorXd(q0));
    const Eigen::Isometry3d T_sensor0 = sensor.tip(Eigen::VectorXd(q0));
    double lowest0 = 1e9;
    for (const auto& c : corners) lowest0 = std::min(lowest0, (T_palm0 * c).z());
    // Lifted by 10 cm.
    EXPECT_NEAR(palm.tip(Eigen::VectorXd(set.q_lift)).translation().z() - T_palm0.translation().z(), params.lift_m,
                1e-4);
    const JointLimits& lim = model->limits();
    auto check = [&](const JointVec& q, const char* what) {
      const Eigen::Isometry3d T_palm = palm.tip(Eigen::VectorXd(q));
      EXPECT_GE(T_palm.translation().z(), T_palm0.translation().z() - 0.02 - 1e-9) << p << what;
      EXPECT_GE(sensor.tip(Eigen::VectorXd(q)).translation().z(), T_sensor0.translation().z() - 0.02 - 1e-9)
          << p << what;
      for (const auto& c : corners) EXPECT_GE((T_palm * c).z(), lowest0 - 0.02 - 1e-9) << p << what;
      // The table top is 0.11 m below the start palm (docs/sim_ode.md); the hand box starts 4.3 cm
      // above it and keeps at least 2 cm.
      for (const auto& c : corners) EXPECT_GT((T_palm * c).z(), T_palm0.translation().z() - 0.11 + 0.02) << p << what;
      // Own side of the mid-plane y = 0, at least 8 cm from it (or as close as it started).
      const double side = right ? -1.0 : 1.0;
      for (const auto& c : corners) {
        EXPECT_GE(side * (T_palm * c).y(), std::min(0.08, side * (T_palm0 * c).y()) - 1e-9) << p << what;
      }
    };
    for (std::size_t i = 0; i < set.poses.size(); ++i) {
      const JointVec& q = set.poses[i];
      for (int j = 0; j < 7; ++j) {
        EXPECT_GE(q[j], lim.q_min_rad[j] + params.joint_margin_rad - 1e-9) << p << " pose " << i << " joint " << j;
        EXPECT_LE(q[j], lim.q_max_rad[j] - params.joint_margin_rad + 1e-9) << p << " pose " << i << " joint " << j;
      }
      // Only the last three joints differ from the lifted configuration.
      EXPECT_LT((q.head<4>() - set.q_lift.head<4>()).norm(), 1e-12);
      check(q, " pose");
      // The joint-space path from the previous pose (through its via configurations), finely sampled.
      JointVec from = i == 0 ? set.q_lift : set.poses[i - 1];
      for (const JointVec& v : set.via[i]) {
        for (int s = 1; s <= 50; ++s) check(from + (s / 50.0) * (v - from), " via path");
        from = v;
      }
      for (int s = 1; s < 50; ++s) check(from + (s / 50.0) * (q - from), " path");
    }
    JointVec from = set.poses.back();
    for (const JointVec& v : set.via_back) {
      for (int s = 1; s <= 50; ++s) check(from + (s / 50.0) * (v - from), " via back");
      from = v;
    }
    for (int s = 1; s < 50; ++s) check(from + (s / 50.0) * (set.q_lift - from), " way back");
    for (int s = 1; s < 50; ++s) check(q0 + (s / 50.0) * (set.q_lift - q0), " lift");
    std::printf("%s: spread %.1f deg, condition %.2f, clearance %.3f m\n", p.c_str(), set.direction_spread_rad / kDeg,
                set.condition, set.min_clearance_m);
    EXPECT_GT(set.direction_spread_rad, 30.0 * kDeg);
    EXPECT_LT(set.condition, 5.0);
    // Independent check of the spread: the smallest eigenvalue of sum u u^T (uncentred) shows the
    // directions span 3D.
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (const JointVec& q : set.poses) {
      const Eigen::Vector3d u = sensor.tip(Eigen::VectorXd(q)).linear().transpose() * Eigen::Vector3d(0, 0, -1);
      C += u * u.transpose() / 20.0;
    }
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C).eigenvalues()[0], 0.1) << p;
  }
}

// The daemon starts from wherever the arm is (tracking leaves it near, not at, q_initial): sets from
// perturbed starts exist, and every travelled segment keeps the palm, sensor and hand box above the
// bound (sampled finely here, with the independent chain).
TEST(FtPoseSet, PerturbedStartsGiveCheckedRoutes) {
  const auto model = avatar_arm(true);
  const telemand::test::ReferenceChain palm(model->spec().urdf_path, "avatar_torso", "right_palm");
  const auto corners = hand_box_corners();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.08, 0.08);
  int with_via = 0;
  for (int trial = 0; trial < 6; ++trial) {
    JointVec q0 = q_initial(true);
    for (int j = 0; j < 7; ++j) q0[j] += u(rng);
    const FtPoseSet set = generate_ft_poses(*model, q0, FtPoseSetParams{}, corners);
    ASSERT_EQ(set.poses.size(), 20u);
    double low0 = 1e9;
    const Eigen::Isometry3d T0 = palm.tip(Eigen::VectorXd(q0));
    for (const auto& c : corners) low0 = std::min(low0, (T0 * c).z());
    auto lowest = [&](const JointVec& q) {
      const Eigen::Isometry3d T = palm.tip(Eigen::VectorXd(q));
      double low = 1e9;
      for (const auto& c : corners) low = std::min(low, (T * c).z());
      return low;
    };
    std::vector<JointVec> route{q0, set.q_lift};
    for (std::size_t i = 0; i < 20; ++i) {
      with_via += set.via[i].empty() ? 0 : 1;
      for (const auto& v : set.via[i]) route.push_back(v);
      route.push_back(set.poses[i]);
    }
    for (const auto& v : set.via_back) route.push_back(v);
    route.push_back(set.q_lift);
    route.push_back(q0);
    for (std::size_t k = 1; k < route.size(); ++k) {
      for (int s = 0; s <= 40; ++s) {
        const JointVec q = route[k - 1] + (s / 40.0) * (route[k] - route[k - 1]);
        ASSERT_GE(lowest(q), low0 - 0.02 - 1e-9) << "trial " << trial << " segment " << k;
      }
    }
    EXPECT_GT(set.direction_spread_rad, 30.0 * kDeg);
  }
  std::printf("poses reached through via configurations: %d of 120\n", with_via);
}

TEST(FtPoseSet, RefusesImpossibleRequests) {
  const auto model = avatar_arm(true);
  FtPoseSetParams p;
  p.lift_m = 5.0;  // out of reach
  EXPECT_THROW(generate_ft_poses(*model, q_initial(true), p), ModelError);
  p = FtPoseSetParams{};
  p.n_poses = 3;
  EXPECT_THROW(generate_ft_poses(*model, q_initial(true), p), ModelError);
  JointVec q = q_initial(true);
  q[3] = 0.5;  // beyond the joint 4 limit (-0.0698)
  EXPECT_THROW(generate_ft_poses(*model, q, FtPoseSetParams{}), ModelError);
}

TEST(FtPoseSet, ToolCheckPointsAreTheHandBoxCorners) {
  // The only collision primitive beyond right_ft_sensor is the hand box; the palm link has none.
  const auto model = avatar_arm(true);
  const std::vector<Eigen::Vector3d> pts = tool_check_points(*model);
  const std::vector<Eigen::Vector3d> expected = hand_box_corners();
  ASSERT_EQ(pts.size(), expected.size());
  for (const auto& e : expected) {
    double best = 1e9;
    for (const auto& p : pts) best = std::min(best, (p - e).norm());
    EXPECT_LT(best, 1e-12) << e.transpose();
  }
}
