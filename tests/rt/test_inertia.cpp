// rt inertia math (telemand/rt/inertia.hpp) against hand-computed values: the parallel-axis
// theorem when lumping bodies, a box rotated and moved, a URDF <inertial> with a rotated origin,
// and the conversion to and from KDL's inertia about the segment origin.
#include "telemand/rt/inertia.hpp"

#include <gtest/gtest.h>
#include <urdf_model/link.h>

#include <cmath>
#include <numbers>

namespace telemand::rt {
namespace {

void expect_matrix(const Eigen::Matrix3d& got, const Eigen::Matrix3d& want, double tol = 1e-12) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(got(r, c), want(r, c), tol) << "(" << r << ", " << c << ")";
  }
}

Eigen::Matrix3d diag(double a, double b, double c) {
  return Eigen::Vector3d(a, b, c).asDiagonal();
}

Inertia point(double m, const Eigen::Vector3d& c) {
  Inertia in;
  in.m_kg = m;
  in.c = c;
  return in;
}

// A 12 kg box of 1 x 2 x 3 m about its centre: I = m/12 (b^2 + c^2, a^2 + c^2, a^2 + b^2).
Inertia box() {
  Inertia in;
  in.m_kg = 12.0;
  in.I_c = diag(13.0, 10.0, 5.0);
  return in;
}

TEST(Inertia, TwoPointMassesLumpByTheParallelAxisTheorem) {
  // 1 kg at x = +1 and 1 kg at x = -1: CoM at 0, each adds m (|d|^2 1 - d d^T) = diag(0, 1, 1).
  const Inertia s = combined(point(1.0, {1, 0, 0}), point(1.0, {-1, 0, 0}));
  EXPECT_DOUBLE_EQ(s.m_kg, 2.0);
  EXPECT_NEAR(s.c.norm(), 0.0, 1e-15);
  expect_matrix(s.I_c, diag(0.0, 2.0, 2.0));
}

TEST(Inertia, UnequalBodiesMoveToTheCommonCentreOfMass) {
  // 2 kg with I_c = 1 at the origin and 1 kg at y = 3: CoM at y = 1. The first moves by
  // d = (0, -1, 0): + 2 diag(1, 0, 1); the second by d = (0, 2, 0): + 1 diag(4, 0, 4).
  Inertia a = point(2.0, {0, 0, 0});
  a.I_c = Eigen::Matrix3d::Identity();
  const Inertia s = combined(a, point(1.0, {0, 3, 0}));
  EXPECT_DOUBLE_EQ(s.m_kg, 3.0);
  EXPECT_NEAR((s.c - Eigen::Vector3d(0, 1, 0)).norm(), 0.0, 1e-15);
  expect_matrix(s.I_c, diag(7.0, 1.0, 7.0));
  // Off-axis: 1 kg at (1, 1, 0) and 1 kg at (-1, -1, 0): d d^T has xy terms, I_xy = -m dx dy each.
  const Inertia t = combined(point(1.0, {1, 1, 0}), point(1.0, {-1, -1, 0}));
  Eigen::Matrix3d want;
  want << 2, -2, 0, -2, 2, 0, 0, 0, 4;
  expect_matrix(t.I_c, want);
}

TEST(Inertia, MasslessBodiesOnlyAddTheirInertias) {
  Inertia a, b;
  a.I_c = diag(1, 2, 3);
  b.I_c = diag(0.5, 0.5, 0.5);
  const Inertia s = combined(a, b);
  EXPECT_EQ(s.m_kg, 0.0);
  expect_matrix(s.I_c, diag(1.5, 2.5, 3.5));
}

TEST(Inertia, RotatedAndMovedBox) {
  // 90 deg about z swaps the x and y axes: diag(13, 10, 5) -> diag(10, 13, 5); the CoM moves.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(1, 2, 3);
  const Inertia r = transformed(box(), T);
  EXPECT_DOUBLE_EQ(r.m_kg, 12.0);
  EXPECT_NEAR((r.c - Eigen::Vector3d(1, 2, 3)).norm(), 0.0, 1e-15);
  expect_matrix(r.I_c, diag(10.0, 13.0, 5.0));
  // 45 deg about z: I_xx = I_yy = (13 + 10) / 2, I_xy = (13 - 10) sin cos = 1.5.
  Eigen::Isometry3d R45 = Eigen::Isometry3d::Identity();
  R45.linear() = Eigen::AngleAxisd(std::numbers::pi / 4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Matrix3d want;
  want << 11.5, 1.5, 0, 1.5, 11.5, 0, 0, 0, 5;
  expect_matrix(transformed(box(), R45).I_c, want);
}

TEST(Inertia, UrdfInertialWithARotatedOrigin) {
  urdf::Inertial u;
  u.mass = 12.0;
  u.ixx = 13.0;
  u.iyy = 10.0;
  u.izz = 5.0;
  u.origin.position = urdf::Vector3(0.1, -0.2, 0.3);
  u.origin.rotation.setFromRPY(0.0, 0.0, std::numbers::pi / 2);  // <inertial> axes turned 90 deg about z
  const Inertia in = urdf_inertia(u);
  EXPECT_DOUBLE_EQ(in.m_kg, 12.0);
  EXPECT_NEAR((in.c - Eigen::Vector3d(0.1, -0.2, 0.3)).norm(), 0.0, 1e-15);
  expect_matrix(in.I_c, diag(10.0, 13.0, 5.0));
}

TEST(Inertia, KdlKeepsTheInertiaAboutTheSegmentOrigin) {
  // 2 kg at y = 1 with I_c = 1: about the origin I_c + m (|c|^2 1 - c c^T) = diag(3, 1, 3).
  Inertia a = point(2.0, {0, 1, 0});
  a.I_c = Eigen::Matrix3d::Identity();
  const KDL::RigidBodyInertia k = kdl_inertia(a);
  EXPECT_DOUBLE_EQ(k.getMass(), 2.0);
  EXPECT_DOUBLE_EQ(k.getCOG().y(), 1.0);
  const KDL::RotationalInertia I_o = k.getRotationalInertia();
  EXPECT_NEAR(I_o.data[0], 3.0, 1e-12);
  EXPECT_NEAR(I_o.data[4], 1.0, 1e-12);
  EXPECT_NEAR(I_o.data[8], 3.0, 1e-12);
  const Inertia back = inertia_from_kdl(k);
  EXPECT_DOUBLE_EQ(back.m_kg, 2.0);
  EXPECT_NEAR((back.c - a.c).norm(), 0.0, 1e-15);
  expect_matrix(back.I_c, a.I_c);
}

}  // namespace
}  // namespace telemand::rt
