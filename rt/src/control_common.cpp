#include "telemand/rt/control_common.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>

namespace telemand::rt {

Eigen::Vector3d rotation_error(const Eigen::Matrix3d& R_current, const Eigen::Matrix3d& R_goal) noexcept {
  // Through the quaternion: Eigen's AngleAxis(quaternion) picks the shorter way (angle in [0, pi])
  // and stays continuous up to pi, unlike the matrix-log formula acos((tr R - 1)/2).
  const Eigen::Quaterniond q_err(R_current * R_goal.transpose());
  const Eigen::AngleAxisd aa(q_err.normalized());
  return aa.angle() * aa.axis();
}

Vector6 pose_error(const Eigen::Isometry3d& T_current, const Eigen::Isometry3d& T_goal) noexcept {
  Vector6 e;
  e.head<3>() = T_current.translation() - T_goal.translation();
  e.tail<3>() = rotation_error(T_current.linear(), T_goal.linear());
  return e;
}

Eigen::Isometry3d interpolate_pose(const Eigen::Isometry3d& T_from, const Eigen::Isometry3d& T_to, double s) noexcept {
  s = std::clamp(s, 0.0, 1.0);
  const Eigen::Quaterniond q_from(T_from.linear());
  const Eigen::Quaterniond q_to(T_to.linear());
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q_from.slerp(s, q_to).toRotationMatrix();
  T.translation() = (1.0 - s) * T_from.translation() + s * T_to.translation();
  return T;
}

Vector6 transform_wrench(const Vector6& F_A, const Eigen::Isometry3d& T_B_A) noexcept {
  Vector6 F_B;
  const Eigen::Matrix3d& R = T_B_A.linear();
  F_B.head<3>() = R * F_A.head<3>();
  F_B.tail<3>() = R * F_A.tail<3>() + T_B_A.translation().cross(F_B.head<3>());
  return F_B;
}

Vector6 correct_wrench(const Vector6& F_sensor_raw, const FtCalibration& cal, const Eigen::Vector3d& g_sensor,
                       const Eigen::Isometry3d& T_hand_sensor) noexcept {
  // The load's weight acts at its centre of mass: force m g, torque c x (m g) about the sensor.
  const Eigen::Vector3d f_load = cal.load_mass_kg * g_sensor;
  Vector6 F_s;
  F_s.head<3>() = F_sensor_raw.head<3>() - cal.bias_force_N - f_load;
  F_s.tail<3>() = F_sensor_raw.tail<3>() - cal.bias_torque_Nm - cal.load_com_sensor_m.cross(f_load);
  return transform_wrench(F_s, T_hand_sensor);
}

bool limit_torque(JointVec& tau, const JointVec& tau_prev, const JointVec& tau_max, const JointVec& dtau_max,
                  double dt_s) noexcept {
  bool all_finite = true;
  for (Eigen::Index i = 0; i < tau.size(); ++i) {
    double t = tau[i];
    if (!std::isfinite(t)) {
      all_finite = false;
      t = tau_prev[i];
    }
    const double step = dtau_max[i] * dt_s;
    t = std::clamp(t, tau_prev[i] - step, tau_prev[i] + step);
    tau[i] = std::clamp(t, -tau_max[i], tau_max[i]);
  }
  return all_finite;
}

namespace {
// (J J^T + lambda^2 I): 6x6, fixed size, so inverting it never allocates.
Matrix6 damped_gram_inverse(const Jacobian& J, double lambda) noexcept {
  Matrix6 A = J * J.transpose();
  A.diagonal().array() += lambda * lambda;
  return A.ldlt().solve(Matrix6::Identity());
}
}  // namespace

void project_null_space(const Jacobian& J, const JointVec& tau0, double lambda, JointVec& tau_null) noexcept {
  const Vector6 x = damped_gram_inverse(J, lambda) * (J * tau0);
  tau_null = tau0 - J.transpose() * x;
}

void null_space_projector(const Jacobian& J, double lambda, JointMat& P) noexcept {
  const Eigen::Index n = J.cols();
  P = JointMat::Identity(n, n) - J.transpose() * damped_gram_inverse(J, lambda) * J;
}

bool bound_cartesian_damping(const Matrix6& D, const Jacobian& J, const JointMat& M, double dt_s, double per_cycle,
                             Matrix6& D_out) noexcept {
  D_out = D;
  const Eigen::LLT<JointMat> llt_M(M);
  const Eigen::LLT<Matrix6> llt_D(D);
  if (llt_M.info() != Eigen::Success || llt_D.info() != Eigen::Success || !(dt_s > 0.0)) return false;
  const Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::ColMajor, kMaxJoints, 6> Minv_JT = llt_M.solve(J.transpose());
  const Matrix6 A = J * Minv_JT;
  const Matrix6 L = llt_D.matrixL();
  const Matrix6 A_D = L.transpose() * A * L;
  const Eigen::SelfAdjointEigenSolver<Matrix6> es(0.5 * (A_D + A_D.transpose()));
  if (es.info() != Eigen::Success) return false;
  const double nu_max = per_cycle / dt_s;
  const Vector6& nu = es.eigenvalues();
  if (!(nu.maxCoeff() > nu_max)) return false;
  Vector6 c;
  for (int i = 0; i < 6; ++i) c[i] = nu[i] > nu_max ? nu_max / nu[i] : 1.0;
  const Matrix6 LU = L * es.eigenvectors();
  D_out = LU * c.asDiagonal() * LU.transpose();
  return true;
}

bool bound_joint_damping(JointMat& B, const JointMat& M, double dt_s, double per_cycle) noexcept {
  if (!(dt_s > 0.0) || B.rows() != M.rows()) return false;
  const Eigen::GeneralizedSelfAdjointEigenSolver<JointMat> es(B, M, Eigen::ComputeEigenvectors | Eigen::Ax_lBx);
  if (es.info() != Eigen::Success) return false;
  const double lambda_max = per_cycle / dt_s;
  const JointVec& lambda = es.eigenvalues();
  if (!(lambda.maxCoeff() > lambda_max)) return false;
  JointVec excess(lambda.size());
  for (Eigen::Index i = 0; i < lambda.size(); ++i) excess[i] = std::max(0.0, lambda[i] - lambda_max);
  const JointMat MV = M * es.eigenvectors();
  B -= MV * excess.asDiagonal() * MV.transpose();
  return true;
}

Vector6 wrench_from_torque(const Jacobian& J, const JointVec& tau, double lambda) noexcept {
  return damped_gram_inverse(J, lambda) * (J * tau);
}

}  // namespace telemand::rt
