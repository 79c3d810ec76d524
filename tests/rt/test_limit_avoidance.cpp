// Limit avoidance (paper, "Predictive Limit Avoidance") against hand-computed values.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "common/alloc_guard.hpp"
#include "telemand/rt/limit_avoidance.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

using namespace telemand::rt;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;
// A joint with limits [-1, 2] rad and dq_max = 150 deg/s.
constexpr double kQMin = -1.0;
constexpr double kQMax = 2.0;
constexpr double kDqMax = 150.0 * kDeg;

LimitAvoidanceParams params() {
  LimitAvoidanceParams p;
  p.gamma_p_Nm_rad = 0.3;
  p.gamma_v_Nm_rad_s = 0.7;
  p.d_min_p_rad = 0.5 * kDeg;
  p.d_min_v_rad_s = 2.0 * kDeg;
  p.tau_max_Nm = 50.0;
  return p;
}

JointAvoidance at(double q, double dq, const LimitAvoidanceParams& p = params()) {
  return limit_avoidance_joint(q, dq, kQMin, kQMax, kDqMax, p);
}

}  // namespace

TEST(LimitAvoidance, DefaultsAreThePaperThresholds) {
  const LimitAvoidanceParams p;
  EXPECT_NEAR(p.t_p_rad, 0.17453292519943295, 1e-15);   // 10 deg
  EXPECT_NEAR(p.t_v_rad_s, 0.6981317007977318, 1e-15);  // 40 deg/s
}

TEST(LimitAvoidance, PositionNearLowerLimitPushesPositive) {
  // d_p = 5 deg: tau = 0.3 (1/0.0872665 - 1/0.1745329) = 0.3 * (11.459156 - 5.729578) = 1.7188734
  const JointAvoidance r = at(kQMin + 5.0 * kDeg, 0.0);
  EXPECT_NEAR(r.d_p_rad, 0.08726646259971647, 1e-12);
  EXPECT_NEAR(r.tau_p_Nm, 1.7188733853924696, 1e-9);
  EXPECT_EQ(r.tau_v_Nm, 0.0);
  EXPECT_NEAR(r.tau_Nm, 1.7188733853924696, 1e-9);
}

TEST(LimitAvoidance, PositionNearUpperLimitPushesNegative) {
  // d_p = 2 deg: tau = -0.3 (1/0.0349066 - 1/0.1745329) = -0.3 * (28.647890 - 5.729578) = -6.8754935
  const JointAvoidance r = at(kQMax - 2.0 * kDeg, 0.0);
  EXPECT_NEAR(r.d_p_rad, 0.03490658503988659, 1e-12);
  EXPECT_NEAR(r.tau_Nm, -6.875493541569878, 1e-9);
}

TEST(LimitAvoidance, PositionZeroAtAndBeyondThreshold) {
  EXPECT_EQ(at(kQMin + 10.0 * kDeg, 0.0).tau_Nm, 0.0);
  EXPECT_EQ(at(kQMax - 10.0 * kDeg, 0.0).tau_Nm, 0.0);
  EXPECT_EQ(at(kQMin + 11.0 * kDeg, 0.0).tau_Nm, 0.0);
  EXPECT_EQ(at(0.5, 0.0).tau_Nm, 0.0);
  // Nearer limit chosen: q = 0.4 is 1.4 from q_min and 1.6 from q_max.
  EXPECT_NEAR(at(0.4, 0.0).d_p_rad, 1.4, 1e-12);
  EXPECT_NEAR(at(0.6, 0.0).d_p_rad, 1.4, 1e-12);
}

TEST(LimitAvoidance, VelocityOpposesMotion) {
  // |dq| = 130 deg/s: d_v = 20 deg/s; tau = 0.7 (1/0.3490659 - 1/0.6981317) = 0.7 * (2.8647890 - 1.4323945)
  //      = 1.0026761, against the motion.
  const double mag = 1.0026761414789407;
  const JointAvoidance pos = at(0.5, 130.0 * kDeg);
  EXPECT_NEAR(pos.d_v_rad_s, 20.0 * kDeg, 1e-12);
  EXPECT_NEAR(pos.tau_v_Nm, -mag, 1e-9);
  EXPECT_EQ(pos.tau_p_Nm, 0.0);
  EXPECT_NEAR(pos.tau_Nm, -mag, 1e-9);
  const JointAvoidance neg = at(0.5, -130.0 * kDeg);
  EXPECT_NEAR(neg.tau_Nm, mag, 1e-9);
  // d_v = 40 deg/s exactly and beyond: zero.
  EXPECT_EQ(at(0.5, 110.0 * kDeg).tau_Nm, 0.0);
  EXPECT_EQ(at(0.5, -100.0 * kDeg).tau_Nm, 0.0);
}

TEST(LimitAvoidance, PositionAndVelocityAdd) {
  // Near q_min and moving towards it fast: both push positive.
  const JointAvoidance r = at(kQMin + 5.0 * kDeg, -130.0 * kDeg);
  EXPECT_NEAR(r.tau_Nm, 1.7188733853924696 + 1.0026761414789407, 1e-9);
  // Near q_min but moving away fast (towards q_max): velocity term opposes, they partly cancel.
  const JointAvoidance s = at(kQMin + 5.0 * kDeg, 130.0 * kDeg);
  EXPECT_NEAR(s.tau_Nm, 1.7188733853924696 - 1.0026761414789407, 1e-9);
}

TEST(LimitAvoidance, AlphaRamp) {
  // alpha = clamp(2 min(d_p/t_p, d_v/t_v) - 1, 0, 1) at d = t, 0.75 t, 0.5 t, 0.25 t.
  EXPECT_NEAR(at(kQMin + 10.0 * kDeg, 0.0).alpha, 1.0, 1e-12);
  EXPECT_NEAR(at(kQMin + 7.5 * kDeg, 0.0).alpha, 0.5, 1e-12);
  EXPECT_NEAR(at(kQMin + 5.0 * kDeg, 0.0).alpha, 0.0, 1e-12);
  EXPECT_EQ(at(kQMin + 2.5 * kDeg, 0.0).alpha, 0.0);
  EXPECT_EQ(at(0.5, 0.0).alpha, 1.0);
  // velocity: d_v = 40, 30, 20, 10 deg/s
  EXPECT_NEAR(at(0.5, 110.0 * kDeg).alpha, 1.0, 1e-12);
  EXPECT_NEAR(at(0.5, -120.0 * kDeg).alpha, 0.5, 1e-12);
  EXPECT_NEAR(at(0.5, 130.0 * kDeg).alpha, 0.0, 1e-12);
  EXPECT_EQ(at(0.5, 140.0 * kDeg).alpha, 0.0);
  // The smaller ratio wins: d_p/t_p = 0.9 (alpha 0.8), d_v/t_v = 0.8 (alpha 0.6).
  EXPECT_NEAR(at(kQMax - 9.0 * kDeg, -(150.0 - 32.0) * kDeg).alpha, 0.6, 1e-12);
  EXPECT_NEAR(at(kQMax - 8.0 * kDeg, -(150.0 - 36.0) * kDeg).alpha, 0.6, 1e-12);
}

TEST(LimitAvoidance, FiniteAndBoundedAtAndBeyondLimits) {
  const LimitAvoidanceParams p = params();
  // d clamped to d_min: tau_p = 0.3 (1/0.5deg - 1/10deg) = 0.3 (114.59156 - 5.729578) = 32.658659
  const double tau_p_max = 32.65859432245692;
  for (double q : {kQMin, kQMin - 0.01, kQMin - 3.0, kQMin + 0.1 * kDeg}) {
    const JointAvoidance r = at(q, 0.0, p);
    EXPECT_TRUE(std::isfinite(r.tau_Nm));
    EXPECT_NEAR(r.tau_Nm, tau_p_max, 1e-9) << q;
    EXPECT_EQ(r.alpha, 0.0);
  }
  for (double q : {kQMax, kQMax + 0.01, kQMax + 3.0}) {
    EXPECT_NEAR(at(q, 0.0, p).tau_Nm, -tau_p_max, 1e-9) << q;
  }
  EXPECT_LT(at(kQMax + 0.2, 0.0, p).d_p_rad, 0.0);  // raw distance published, negative beyond
  // Velocity at and beyond dq_max: tau_v = 0.7 (1/2deg - 1/40deg) = 0.7 (28.647890 - 1.4323945) = 19.050847
  for (double dq : {kDqMax, kDqMax + 0.5, 10.0}) {
    EXPECT_NEAR(at(0.5, dq, p).tau_Nm, -19.050846688099873, 1e-9);
    EXPECT_NEAR(at(0.5, -dq, p).tau_Nm, 19.050846688099873, 1e-9);
  }
  // tau_max bounds each part and the sum.
  LimitAvoidanceParams tight = p;
  tight.tau_max_Nm = 5.0;
  EXPECT_EQ(at(kQMin - 1.0, -20.0, tight).tau_Nm, 5.0);
  EXPECT_EQ(at(kQMax + 1.0, 20.0, tight).tau_Nm, -5.0);
  // d_min = 0 still finite (internal floor).
  LimitAvoidanceParams zero = p;
  zero.d_min_p_rad = 0.0;
  zero.d_min_v_rad_s = 0.0;
  const JointAvoidance z = at(kQMin, kDqMax, zero);
  EXPECT_TRUE(std::isfinite(z.tau_Nm));
  EXPECT_LE(std::abs(z.tau_Nm), zero.tau_max_Nm);
  // Non-finite inputs: no torque, alpha 0, never NaN.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const JointAvoidance& r : {at(nan, 0.0), at(0.5, nan), at(INFINITY, -INFINITY)}) {
    EXPECT_EQ(r.tau_Nm, 0.0);
    EXPECT_EQ(r.alpha, 0.0);
    EXPECT_TRUE(std::isfinite(r.d_p_rad) && std::isfinite(r.d_v_rad_s));
  }
}

TEST(LimitAvoidance, VectorFormPerJointAndAllocationFree) {
  JointLimits lim;
  lim.q_min_rad.resize(3);
  lim.q_max_rad.resize(3);
  lim.dq_max_rad_s.resize(3);
  lim.tau_max_Nm.resize(3);
  lim.q_min_rad << kQMin, kQMin, kQMin;
  lim.q_max_rad << kQMax, kQMax, kQMax;
  lim.dq_max_rad_s << kDqMax, kDqMax, kDqMax;
  JointVec q(3), dq(3);
  q << kQMin + 5.0 * kDeg, 0.5, kQMax - 2.0 * kDeg;
  dq << 0.0, 130.0 * kDeg, 0.0;
  LimitAvoidanceOutput out;
  const LimitAvoidanceParams p = params();
  bool ok = false;
  {
    telemand::test::AllocGuard guard;
    ok = limit_avoidance(lim, q, dq, p, out);
    if (telemand::test::AllocGuard::kActive) {
      EXPECT_EQ(guard.allocations(), 0u);
    }
  }
  EXPECT_TRUE(ok);
  ASSERT_EQ(out.tau_Nm.size(), 3);
  EXPECT_NEAR(out.tau_Nm[0], 1.7188733853924696, 1e-9);
  EXPECT_NEAR(out.tau_Nm[1], -1.0026761414789407, 1e-9);
  EXPECT_NEAR(out.tau_Nm[2], -6.875493541569878, 1e-9);
  EXPECT_NEAR(out.alpha[0], 0.0, 1e-12);
  EXPECT_NEAR(out.alpha[1], 0.0, 1e-12);
  EXPECT_NEAR(out.d_p_rad[2], 2.0 * kDeg, 1e-12);
  EXPECT_NEAR(out.d_v_rad_s[1], 20.0 * kDeg, 1e-12);
  q[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(limit_avoidance(lim, q, dq, p, out));
  EXPECT_TRUE(out.tau_Nm.allFinite());
}
