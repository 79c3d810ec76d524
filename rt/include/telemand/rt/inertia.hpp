// Mass properties of rigid bodies for the URDF tools: the arm model folds fixed joints and lumps
// tool loads (rt/src/arm_model.cpp, rt/src/urdf_to_kdl.cpp), the sim_ode backend builds its ODE
// bodies (plugins/sim_ode/src/urdf_arm.cpp). Setup code (not realtime).
#pragma once

#include <Eigen/Geometry>
#include <kdl/rigidbodyinertia.hpp>

namespace urdf {
class Inertial;
}

namespace telemand::rt {

/// Mass, centre of mass and inertia about the CoM, both in the origin/axes of one frame.
struct Inertia {
  double m_kg = 0.0;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();    // CoM in the frame of expression
  Eigen::Matrix3d I_c = Eigen::Matrix3d::Zero();  // about the CoM, axes of that frame
};

/// `in` expressed in frame "old" -> expressed in frame "new" (c moved, I_c rotated: R I_c R^T).
Inertia transformed(const Inertia& in, const Eigen::Isometry3d& T_new_old);

/// Two bodies in the same frame, lumped: masses added, CoM the mass-weighted mean, each inertia
/// moved to the common CoM by the parallel-axis theorem (I + m (|d|^2 1 - d d^T)). Without mass
/// (sum <= 0) the inertias are only added.
Inertia combined(const Inertia& a, const Inertia& b);

/// A link's <inertial> in the link frame: URDF gives the inertia about the CoM in the axes of the
/// <inertial><origin> frame, which may be rotated by its rpy, so I_c = R I_inertial R^T and c is
/// the origin's position.
Inertia urdf_inertia(const urdf::Inertial& inertial);

/// KDL keeps the rotational inertia about the segment origin: these convert to and from the
/// inertia about the CoM.
Inertia inertia_from_kdl(const KDL::RigidBodyInertia& I);
KDL::RigidBodyInertia kdl_inertia(const Inertia& b);

}  // namespace telemand::rt
