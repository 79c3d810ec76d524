// rt::ParamRamp: values move linearly from the value in use to the target over the set time
// (hand-computed points), discrete values switch at once, a new target mid-ramp starts where the
// ramp is (no jump), matrices stay positive definite, and step() allocates nothing.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "common/alloc_guard.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/param_ramp.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

namespace demo {
// A parameter set as the controllers have them: gains, a matrix, a flag, a count.
struct Gains {
  double k = 0.0;
  telemand::rt::Matrix6 S = telemand::rt::Matrix6::Identity();
  telemand::rt::JointVec q;
  bool enabled = false;
  int iterations = 0;
};
inline void param_lerp(const Gains& a, const Gains& b, double s, Gains& out) noexcept {
  using telemand::rt::param_lerp;
  param_lerp(a.k, b.k, s, out.k);
  param_lerp(a.S, b.S, s, out.S);
  param_lerp(a.q, b.q, s, out.q);
  param_lerp(a.enabled, b.enabled, s, out.enabled);
  param_lerp(a.iterations, b.iterations, s, out.iterations);
}
}  // namespace demo

using telemand::rt::ParamRamp;

TEST(ParamRamp, LinearOverTheDuration) {
  ParamRamp<double> r;
  r.reset(2.0);
  r.start(4.0, 1.0);
  EXPECT_DOUBLE_EQ(r.current(), 2.0);  // the first cycle of the ramp still uses the old value
  for (int i = 0; i < 250; ++i) r.step(1e-3);
  EXPECT_NEAR(r.current(), 2.5, 1e-12);  // 2 + 2 * 0.25
  for (int i = 0; i < 500; ++i) r.step(1e-3);
  EXPECT_NEAR(r.current(), 3.5, 1e-12);
  EXPECT_TRUE(r.active());
  for (int i = 0; i < 250; ++i) r.step(1e-3);
  EXPECT_DOUBLE_EQ(r.current(), 4.0);
  EXPECT_FALSE(r.step(1e-3));
  EXPECT_DOUBLE_EQ(r.current(), 4.0);
}

TEST(ParamRamp, ZeroDurationSwitchesAtOnce) {
  ParamRamp<double> r;
  r.reset(1.0);
  r.start(3.0, 0.0);
  EXPECT_DOUBLE_EQ(r.current(), 3.0);
  EXPECT_FALSE(r.active());
}

TEST(ParamRamp, NewTargetMidRampStartsFromTheValueInUse) {
  ParamRamp<double> r;
  r.reset(0.0);
  r.start(10.0, 1.0);
  for (int i = 0; i < 400; ++i) r.step(1e-3);  // at 4.0
  const double before = r.current();
  EXPECT_NEAR(before, 4.0, 1e-12);
  r.start(0.0, 2.0);
  EXPECT_DOUBLE_EQ(r.current(), before);  // no jump
  r.step(1e-3);
  EXPECT_NEAR(r.current(), 4.0 - 4.0 * 1e-3 / 2.0, 1e-12);
  // The per-step change never exceeds |target - start| * dt / duration.
  double prev = r.current(), max_step = 0.0;
  while (r.step(1e-3)) {
    max_step = std::max(max_step, std::abs(r.current() - prev));
    prev = r.current();
  }
  EXPECT_LE(max_step, 4.0 * 1e-3 / 2.0 + 1e-12);
  EXPECT_DOUBLE_EQ(r.current(), 0.0);
}

TEST(ParamRamp, DiscreteValuesSwitchAtTheStartMatricesStayPositiveDefinite) {
  demo::Gains a, b;
  a.S = telemand::rt::Matrix6(telemand::rt::Vector6(1000, 1000, 1000, 60, 60, 60).asDiagonal());
  // A non-diagonal SPD target: B = L L^T + I.
  telemand::rt::Matrix6 L = telemand::rt::Matrix6::Zero();
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j <= i; ++j) L(i, j) = 1.0 + i - 0.5 * j;
  }
  b.S = L * L.transpose() * 10.0 + telemand::rt::Matrix6::Identity();
  a.q = telemand::rt::JointVec::Constant(7, 0.0);
  b.q = telemand::rt::JointVec::Constant(7, 1.0);
  b.enabled = true;
  b.iterations = 5;
  b.k = 1.0;
  ParamRamp<demo::Gains> r;
  r.reset(a);
  r.start(b, 0.5);
  EXPECT_TRUE(r.current().enabled);
  EXPECT_EQ(r.current().iterations, 5);
  EXPECT_DOUBLE_EQ(r.current().k, 0.0);
  for (int i = 0; i < 500; ++i) {
    r.step(1e-3);
    const double s = std::min(1.0, (i + 1) * 1e-3 / 0.5);
    if (i % 50 == 0 || i == 499) {
      EXPECT_NEAR(r.current().k, s, 1e-9);
      EXPECT_NEAR(r.current().q[3], s, 1e-9);
      EXPECT_NEAR(r.current().S(2, 4), s * b.S(2, 4), 1e-6);
      const Eigen::SelfAdjointEigenSolver<telemand::rt::Matrix6> eig(r.current().S);
      EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
    }
  }
  EXPECT_FALSE(r.active());
}

TEST(ParamRamp, StepAllocatesNothing) {
  if (!telemand::test::AllocGuard::kActive) GTEST_SKIP() << "allocation guard inactive under sanitizers";
  demo::Gains a, b;
  a.q = telemand::rt::JointVec::Zero(7);
  b.q = telemand::rt::JointVec::Ones(7);
  ParamRamp<demo::Gains> r;
  r.reset(a);
  telemand::test::AllocGuard guard;
  r.start(b, 0.1);
  for (int i = 0; i < 200; ++i) r.step(1e-3);
  EXPECT_EQ(guard.allocations(), 0u);
}
