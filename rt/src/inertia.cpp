#include "telemand/rt/inertia.hpp"

#include <urdf_model/link.h>

namespace telemand::rt {

Inertia transformed(const Inertia& in, const Eigen::Isometry3d& T_new_old) {
  Inertia out;
  out.m_kg = in.m_kg;
  out.c = T_new_old * in.c;
  out.I_c = T_new_old.linear() * in.I_c * T_new_old.linear().transpose();
  return out;
}

Inertia combined(const Inertia& a, const Inertia& b) {
  Inertia out;
  out.m_kg = a.m_kg + b.m_kg;
  if (out.m_kg <= 0.0) {
    out.I_c = a.I_c + b.I_c;
    return out;
  }
  out.c = (a.m_kg * a.c + b.m_kg * b.c) / out.m_kg;
  const auto shifted = [&](const Inertia& x) {
    const Eigen::Vector3d d = x.c - out.c;
    return Eigen::Matrix3d(x.I_c + x.m_kg * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose()));
  };
  out.I_c = shifted(a) + shifted(b);
  return out;
}

Inertia urdf_inertia(const urdf::Inertial& u) {
  Inertia in;
  in.m_kg = u.mass;
  Eigen::Matrix3d I;
  I << u.ixx, u.ixy, u.ixz, u.ixy, u.iyy, u.iyz, u.ixz, u.iyz, u.izz;
  double x = 0, y = 0, z = 0, w = 1;
  u.origin.rotation.getQuaternion(x, y, z, w);
  const Eigen::Matrix3d R = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  in.c = Eigen::Vector3d(u.origin.position.x, u.origin.position.y, u.origin.position.z);
  in.I_c = R * I * R.transpose();
  return in;
}

Inertia inertia_from_kdl(const KDL::RigidBodyInertia& I) {
  Inertia b;
  b.m_kg = I.getMass();
  const KDL::Vector c = I.getCOG();
  b.c = Eigen::Vector3d(c.x(), c.y(), c.z());
  const KDL::RotationalInertia I_o = I.getRotationalInertia();
  Eigen::Matrix3d I_origin;
  for (int r = 0; r < 3; ++r) {
    for (int col = 0; col < 3; ++col) I_origin(r, col) = I_o.data[r * 3 + col];
  }
  b.I_c = I_origin - b.m_kg * (b.c.squaredNorm() * Eigen::Matrix3d::Identity() - b.c * b.c.transpose());
  return b;
}

KDL::RigidBodyInertia kdl_inertia(const Inertia& b) {
  const Eigen::Matrix3d& I = b.I_c;
  return KDL::RigidBodyInertia(b.m_kg, KDL::Vector(b.c.x(), b.c.y(), b.c.z()),
                               KDL::RotationalInertia(I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2)));
}

}  // namespace telemand::rt
