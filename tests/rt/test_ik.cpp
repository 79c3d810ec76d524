// Fixed-size DLS IK against the forward kinematics, and the avatar->operator torque mapping
// against finite differences of the operator model's FK (virtual work).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "common/alloc_guard.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/ik.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

using namespace telemand::rt;

namespace {

std::unique_ptr<ArmModel> load_left(const std::string& file, const std::string& root) {
  ArmModelSpec s;
  s.urdf_path = std::string(TELEMAND_SOURCE_DIR) + "/config/urdf/" + file;
  s.root_link = root;
  s.base_link = "left_panda_link0";
  s.tip_link = "left_palm";
  s.ft_link = "left_ft_sensor";
  return ArmModel::load(s);
}

std::unique_ptr<ArmModel> avatar() {
  return load_left("avatar.urdf", "avatar_torso");
}
std::unique_ptr<ArmModel> operator_arm() {
  return load_left("operator_station.urdf", "operator_station");
}

// A configuration well inside the limits: mid-range plus a fraction of the half-range.
JointVec random_inside(const JointLimits& lim, std::mt19937& rng, double fraction) {
  std::uniform_real_distribution<double> u(-fraction, fraction);
  JointVec q(lim.q_min_rad.size());
  for (Eigen::Index i = 0; i < q.size(); ++i) {
    const double mid = 0.5 * (lim.q_min_rad[i] + lim.q_max_rad[i]);
    const double half = 0.5 * (lim.q_max_rad[i] - lim.q_min_rad[i]);
    q[i] = mid + u(rng) * half;
  }
  return q;
}

// Pose errors computed here, independently of the solver's own error function.
double pos_err(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B) {
  return (A.translation() - B.translation()).norm();
}
double rot_err(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B) {
  return Eigen::AngleAxisd(A.linear().transpose() * B.linear()).angle();
}

// Body twist of the hand frame for a joint step, from FK alone (central differences of
// log(T(q)^-1 T(q +- h e_i))).
Vector6 fd_body_twist(const ArmModel& m, const JointVec& q, int i, double h) {
  JointVec qp = q, qm = q;
  qp[i] += h;
  qm[i] -= h;
  Eigen::Isometry3d T0, Tp, Tm;
  m.fk(q, T0);
  m.fk(qp, Tp);
  m.fk(qm, Tm);
  const Eigen::Isometry3d dTp = T0.inverse() * Tp, dTm = T0.inverse() * Tm;
  const Eigen::AngleAxisd ap(dTp.linear()), am(dTm.linear());
  Vector6 v;
  v.head<3>() = (dTp.translation() - dTm.translation()) / (2 * h);
  v.tail<3>() = (ap.angle() * ap.axis() - am.angle() * am.axis()) / (2 * h);
  return v;
}

}  // namespace

TEST(DlsIk, ConvergesToReachableGoalsFromPerturbedSeed) {
  const auto m = avatar();
  const int n = m->n_joints();
  ASSERT_EQ(n, 7);
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> perturb(-0.15, 0.15);
  DlsIkParams p;  // defaults: 10 iterations
  int max_it = 0, sum_it = 0;
  const int kTrials = 200;
  std::vector<int> histogram(p.max_iterations + 1, 0);
  for (int t = 0; t < kTrials; ++t) {
    const JointVec q_true = random_inside(m->limits(), rng, 0.7);
    JointVec q_seed = q_true;
    for (int i = 0; i < n; ++i) q_seed[i] += perturb(rng);
    Eigen::Isometry3d T_goal;
    m->fk(q_true, T_goal);
    JointVec q(n);
    const IkResult r = solve_dls_ik(*m, T_goal, q_seed, p, q);
    ASSERT_EQ(r.status, IkStatus::kConverged) << "trial " << t << " pos " << r.err_pos_m << " rot " << r.err_rot_rad;
    Eigen::Isometry3d T;
    m->fk(q, T);
    EXPECT_LT(pos_err(T, T_goal), 1e-4) << t;
    EXPECT_LT(rot_err(T, T_goal), 0.01) << t;
    EXPECT_NEAR(r.err_pos_m, pos_err(T, T_goal), 1e-9);
    for (int i = 0; i < n; ++i) {
      EXPECT_GE(q[i], m->limits().q_min_rad[i]);
      EXPECT_LE(q[i], m->limits().q_max_rad[i]);
    }
    max_it = std::max(max_it, r.iterations);
    sum_it += r.iterations;
    ++histogram[r.iterations];
  }
  std::printf("[ IK       ] %d goals, iterations mean %.2f max %d; histogram:", kTrials,
              static_cast<double>(sum_it) / kTrials, max_it);
  for (std::size_t i = 0; i < histogram.size(); ++i) std::printf(" %zu:%d", i, histogram[i]);
  std::printf("\n");
}

TEST(DlsIk, GoalAtSeedConvergesWithoutIterating) {
  const auto m = avatar();
  std::mt19937 rng(1);
  const JointVec q0 = random_inside(m->limits(), rng, 0.5);
  Eigen::Isometry3d T;
  m->fk(q0, T);
  JointVec q(7);
  const IkResult r = solve_dls_ik(*m, T, q0, DlsIkParams{}, q);
  EXPECT_EQ(r.status, IkStatus::kConverged);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_EQ((q - q0).norm(), 0.0);
}

TEST(DlsIk, UnreachableGoalReturnsMaxIterationsFinite) {
  const auto m = avatar();
  std::mt19937 rng(3);
  const JointVec q0 = random_inside(m->limits(), rng, 0.5);
  Eigen::Isometry3d T;
  m->fk(q0, T);
  T.translation() += Eigen::Vector3d(3.0, 0.0, 0.0);  // 3 m further: beyond the arm's ~0.85 m reach
  DlsIkParams p;
  p.max_iterations = 7;
  JointVec q(7);
  const IkResult r = solve_dls_ik(*m, T, q0, p, q);
  EXPECT_EQ(r.status, IkStatus::kMaxIterations);
  EXPECT_EQ(r.iterations, 7);
  EXPECT_TRUE(q.allFinite());
  EXPECT_TRUE(std::isfinite(r.err_pos_m) && std::isfinite(r.err_rot_rad));
  Eigen::Isometry3d Tq;
  m->fk(q, Tq);
  EXPECT_NEAR(r.err_pos_m, pos_err(Tq, T), 1e-9);
  EXPECT_GT(r.err_pos_m, 2.0);
  // The step limit holds: at most max_iterations * max_step per joint from the seed.
  EXPECT_LE((q - q0).cwiseAbs().maxCoeff(), p.max_iterations * p.max_step_rad + 1e-12);
  for (int i = 0; i < 7; ++i) {
    EXPECT_GE(q[i], m->limits().q_min_rad[i]);
    EXPECT_LE(q[i], m->limits().q_max_rad[i]);
  }
}

TEST(DlsIk, NonFiniteInputsReported) {
  const auto m = avatar();
  JointVec q0 = JointVec::Zero(7);
  q0[3] = -1.5;
  Eigen::Isometry3d T;
  m->fk(q0, T);
  JointVec q(7);
  Eigen::Isometry3d bad = T;
  bad.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solve_dls_ik(*m, bad, q0, DlsIkParams{}, q).status, IkStatus::kNonFinite);
  EXPECT_EQ((q - q0).norm(), 0.0);
  JointVec nan_seed = q0;
  nan_seed[2] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(solve_dls_ik(*m, T, nan_seed, DlsIkParams{}, q).status, IkStatus::kNonFinite);
  EXPECT_TRUE(q.allFinite());
}

TEST(DlsIk, ZeroAllocationsAndTiming) {
  const auto m = avatar();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> perturb(-0.1, 0.1);
  const int kSolves = 1000;
  std::vector<Eigen::Isometry3d> goals(kSolves);
  std::vector<JointVec> seeds(kSolves);
  for (int k = 0; k < kSolves; ++k) {
    const JointVec q_true = random_inside(m->limits(), rng, 0.7);
    m->fk(q_true, goals[k]);
    seeds[k] = q_true;
    for (int i = 0; i < 7; ++i) seeds[k][i] += perturb(rng);
  }
  std::vector<double> us(kSolves);
  JointVec q(7);
  int converged = 0;
  std::uint64_t allocations = 0;
  const DlsIkParams p;
  for (int k = 0; k < kSolves; ++k) {
    telemand::test::AllocGuard guard;
    const auto t0 = std::chrono::steady_clock::now();
    const IkResult r = solve_dls_ik(*m, goals[k], seeds[k], p, q);
    const auto t1 = std::chrono::steady_clock::now();
    allocations += guard.allocations();
    us[k] = std::chrono::duration<double, std::micro>(t1 - t0).count();
    converged += r.status == IkStatus::kConverged ? 1 : 0;
  }
  if (telemand::test::AllocGuard::kActive) {
    EXPECT_EQ(allocations, 0u);
  }
  EXPECT_EQ(converged, kSolves);
  std::sort(us.begin(), us.end());
  std::printf("[ IK time  ] %d solves: median %.1f us, max %.1f us\n", kSolves, us[kSolves / 2], us.back());
}

TEST(AvatarTorqueMapping, RecoversWrenchAndMatchesOperatorVirtualWork) {
  const auto a = avatar();
  const auto o = operator_arm();
  std::mt19937 rng(11);
  const double kLambda = 1e-6;
  for (int trial = 0; trial < 5; ++trial) {
    const JointVec qA = random_inside(a->limits(), rng, 0.6);
    const JointVec qO = random_inside(o->limits(), rng, 0.6);
    Jacobian J_A(6, 7), J_O(6, 7);
    a->jacobian_hand(qA, J_A);
    o->jacobian_hand(qO, J_O);
    Vector6 W0;
    W0 << 3.0, -2.0, 5.0, 0.4, -0.7, 0.25;        // N, Nm in the hand frame
    const JointVec tau_A = J_A.transpose() * W0;  // in the range of J_A^T by construction
    JointVec tau_O(7);
    {
      telemand::test::AllocGuard guard;
      map_avatar_torque_to_operator(J_O, J_A, tau_A, kLambda, tau_O);
      if (telemand::test::AllocGuard::kActive) {
        EXPECT_EQ(guard.allocations(), 0u);
      }
    }
    // Wrench recovered: since J_O^T is injective (rank 6), J_O^T W = tau_O identifies W.
    const Vector6 W = (J_O * J_O.transpose()).ldlt().solve(J_O * tau_O);
    EXPECT_LT((W - W0).norm(), 1e-6) << trial;
    EXPECT_LT((J_A.transpose() * W - tau_A).norm(), 1e-6) << trial;
    // tau_O_i = W0 . (body twist of the operator hand per unit dq_i), twists from FK differences.
    for (int i = 0; i < 7; ++i) {
      const double expected = W0.dot(fd_body_twist(*o, qO, i, 1e-6));
      EXPECT_NEAR(tau_O[i], expected, 1e-5) << "trial " << trial << " joint " << i;
    }
  }
}

TEST(AvatarTorqueMapping, TorqueOutsideRangeIsProjected) {
  // A 7-joint arm has a 1-D null space of J_A: a torque along it produces no hand wrench, so
  // it maps to (almost) nothing on the operator.
  const auto a = avatar();
  const auto o = operator_arm();
  JointVec qA(7);
  qA << 0.1, -0.4, 0.2, -2.0, 0.1, 1.6, 0.3;
  Jacobian J_A(6, 7), J_O(6, 7);
  a->jacobian_hand(qA, J_A);
  o->jacobian_hand(qA, J_O);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(Eigen::MatrixXd(J_A), Eigen::ComputeFullV);
  const JointVec tau_null = svd.matrixV().col(6);
  JointVec tau_O(7);
  map_avatar_torque_to_operator(J_O, J_A, tau_null, 1e-6, tau_O);
  EXPECT_LT(tau_O.norm(), 1e-6);
}

TEST(DlsIk, TracksMovingGoalSeededWithLaggedJoints) {
  // The daemon's use: goal = the operator's hand pose, seed = the latest received avatar joint
  // positions, which lag behind by the network latency (here 50 cycles of a motion sweeping 90%
  // of every joint's range, the fastest joint at up to 3.6 rad/s, above the Panda's 2.6 rad/s).
  const auto m = avatar();
  const JointLimits& L = m->limits();
  const int n = 7;
  auto sweep = [&](int k, JointVec& q) {
    for (int j = 0; j < n; ++j) {
      const double mid = 0.5 * (L.q_min_rad[j] + L.q_max_rad[j]);
      const double half = 0.45 * (L.q_max_rad[j] - L.q_min_rad[j]);
      q[j] = mid + half * std::sin(2e-4 * k * (j + 1));
    }
  };
  JointVec q_goal(n), q_seed(n), q(n);
  int converged = 0, max_it = 0;
  const int kSteps = 10000;
  for (int k = 0; k < kSteps; ++k) {
    sweep(k, q_goal);
    sweep(k - 50, q_seed);
    Eigen::Isometry3d T_goal, T;
    m->fk(q_goal, T_goal);
    const IkResult r = solve_dls_ik(*m, T_goal, q_seed, DlsIkParams{}, q);
    m->fk(q, T);
    if (r.status == IkStatus::kConverged && pos_err(T, T_goal) < 1e-4 && rot_err(T, T_goal) < 0.01) ++converged;
    max_it = std::max(max_it, r.iterations);
  }
  EXPECT_EQ(converged, kSteps);
  std::printf("[ IK track ] %d steps, lag 50 cycles: %d converged, max %d iterations\n", kSteps, converged, max_it);
}
