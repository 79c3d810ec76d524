// Poses in ring records (TeleopCommand, ArmSample, tracker state): position and unit quaternion
// (w, x, y, z) as plain doubles. Realtime context.
#pragma once

#include <cmath>

#include <Eigen/Geometry>

#include "telemand/shm/realtime.hpp"

namespace telemand::daemon {

inline void store_pose(const Eigen::Isometry3d& T, double* p, double* quat) noexcept TELEMAND_NONBLOCKING {
  const Eigen::Quaterniond q(T.linear());
  for (int i = 0; i < 3; ++i) p[i] = T.translation()[i];
  quat[0] = q.w();
  quat[1] = q.x();
  quat[2] = q.y();
  quat[3] = q.z();
}

/// A non-finite or zero quaternion reads as the identity rotation; others are normalised.
inline Eigen::Isometry3d load_pose(const double* p, const double* quat) noexcept TELEMAND_NONBLOCKING {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  Eigen::Quaterniond q(quat[0], quat[1], quat[2], quat[3]);
  const double norm = q.norm();
  if (std::isfinite(norm) && norm > 1e-9) {
    q.coeffs() /= norm;
  } else {
    q = Eigen::Quaterniond::Identity();
  }
  T.linear() = q.toRotationMatrix();
  T.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  return T;
}

}  // namespace telemand::daemon
