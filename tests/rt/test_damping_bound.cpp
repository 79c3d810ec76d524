// The damping bounds of control_common.hpp (docs/control.md "Damping and the control period")
// against hand-worked matrices.
#include <gtest/gtest.h>

#include <cmath>

#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/control_common.hpp"

using namespace telemand::rt;

namespace {
constexpr double kDt = 1e-3;
}  // namespace

// D = diag(d), J = I, M = diag(m): A D = diag(d_i / m_i), so D'_ii = min(d_i, share m_i / dt).
TEST(DampingBound, CartesianDiagonalByHand) {
  Matrix6 D = Vector6(80, 80, 80, 4, 4, 4).asDiagonal();
  Jacobian J = Jacobian::Identity(6, 6);
  JointMat M = JointVec((JointVec(6) << 1.0, 1.0, 1.0, 1e-3, 1e-4, 1.0).finished()).asDiagonal();
  Matrix6 D_out;
  ASSERT_TRUE(bound_cartesian_damping(D, J, M, kDt, 0.5, D_out));
  const Vector6 expected(80, 80, 80, 0.5, 0.05, 4);  // 4 > 0.5·1e-3/1e-3; 4 > 0.5·1e-4/1e-3
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) EXPECT_NEAR(D_out(i, j), i == j ? expected[i] : 0.0, 1e-9) << i << "," << j;
  }
  // Within the bound: D itself, and false.
  M.diagonal().setOnes();
  EXPECT_FALSE(bound_cartesian_damping(D, J, M, kDt, 0.5, D_out));
  EXPECT_EQ(D_out, D);
}

// B = 8 I on M = R diag(1, 2e-4) R^T (R a rotation by 30 deg): the modes are R's columns with
// M^-1 B eigenvalues 8 and 40000 /s; the second is lowered to 0.5/dt = 500, i.e. its damping to
// 500 · 2e-4 = 0.1 Nms/rad: B' = R diag(8, 0.1) R^T.
TEST(DampingBound, JointPerModeByHand) {
  const double c = std::cos(0.5236), s = std::sin(0.5236);
  JointMat R(2, 2);
  R << c, -s, s, c;
  JointMat Md(2, 2), Bd(2, 2);
  Md << 1.0, 0.0, 0.0, 2e-4;
  Bd << 8.0, 0.0, 0.0, 0.1;
  const JointMat M = R * Md * R.transpose();
  JointMat B = 8.0 * JointMat::Identity(2, 2);
  ASSERT_TRUE(bound_joint_damping(B, M, kDt, 0.5));
  const JointMat expected = R * Bd * R.transpose();
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 2; ++j) EXPECT_NEAR(B(i, j), expected(i, j), 1e-9) << i << "," << j;
  }
  JointMat B2 = 0.1 * JointMat::Identity(2, 2);  // 0.1/2e-4 · dt = 0.5: on the bound, unchanged
  EXPECT_FALSE(bound_joint_damping(B2, M, kDt, 0.5 + 1e-9));
}
