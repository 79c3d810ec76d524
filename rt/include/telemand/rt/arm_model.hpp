// Kinematic and dynamic model of one arm, built from a URDF by our own URDF->KDL conversion.
// Construction (load) allocates and may throw ModelError; every query afterwards is noexcept,
// allocation-free and lock-free: it runs in the 1 kHz cycle.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <stdexcept>
#include <string>

#include "telemand/shm/realtime.hpp"

namespace KDL {  // NOLINT(readability-identifier-naming): orocos KDL's own namespace
class Chain;
class Tree;
}  // namespace KDL

namespace telemand::rt {

inline constexpr int kMaxJoints = 8;

// Fixed-capacity, dynamically sized: no heap allocation as long as n <= kMaxJoints.
using JointVec = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxJoints, 1>;
using Jacobian = Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::ColMajor, 6, kMaxJoints>;
using JointMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxJoints, kMaxJoints>;
using Vector6 = Eigen::Matrix<double, 6, 1>;
using Matrix6 = Eigen::Matrix<double, 6, 6>;

class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A value of the URDF that urdfdom could not read, or an inertial that is not physical
/// (rt/include/telemand/rt/urdf_parse.hpp); the file's links and joints may be fine.
class UrdfValueError : public ModelError {
 public:
  using ModelError::ModelError;
};

/// Which part of which URDF is the arm. Mirrors config keys arms.<arm>.{urdf,root_link,...}.
struct ArmModelSpec {
  std::string urdf_path;
  std::string root_link;  // common frame of this side (e.g. "avatar_torso"); chain starts here
  std::string base_link;  // arm base (e.g. "left_panda_link0"); must lie between root and tip
  std::string tip_link;   // last link of the arm chain (e.g. "left_palm" or "left_panda_link8")
  std::string ft_link;    // wrist F/T sensor frame link; "" = tip_link. Rigidly attached after
                          // the last joint (between it and the hand frame, or beyond the tip)
  Eigen::Vector3d hand_xyz = Eigen::Vector3d::Zero();  // hand frame relative to tip_link
  Eigen::Vector3d hand_rpy = Eigen::Vector3d::Zero();  // URDF convention (fixed-axis X, Y, Z)
  Eigen::Vector3d gravity_root{0.0, 0.0, -9.81};       // in root_link frame
  // End-effector load beyond tip_link (hand + sensor), used by gravity(); CoM in tip_link frame.
  double load_mass_kg = 0.0;
  Eigen::Vector3d load_com_tip = Eigen::Vector3d::Zero();
};

struct JointLimits {
  JointVec q_min_rad, q_max_rad;  // from URDF <limit lower upper>
  JointVec dq_max_rad_s;          // <limit velocity>
  JointVec tau_max_Nm;            // <limit effort>
};

/// Queries use scratch arrays inside the instance (and KDL's per-joint pose caches): one
/// instance per thread; never query the same instance from two threads at once.
class ArmModel {
 public:
  /// Parses the URDF (urdfdom), converts the root->tip chain (fixed joints folded, revolute
  /// and prismatic kept) to KDL, appends the hand frame, and sizes every solver. Throws
  /// ModelError naming the file and link/joint at fault.
  static std::unique_ptr<ArmModel> load(const ArmModelSpec& spec);
  ~ArmModel();
  ArmModel(const ArmModel&) = delete;
  ArmModel& operator=(const ArmModel&) = delete;

  int n_joints() const noexcept TELEMAND_NONBLOCKING;
  const JointLimits& limits() const noexcept TELEMAND_NONBLOCKING;
  const std::array<std::string, kMaxJoints>& joint_names() const noexcept TELEMAND_NONBLOCKING;
  const ArmModelSpec& spec() const noexcept TELEMAND_NONBLOCKING;
  /// root -> hand frame, fixed joints folded: one segment per moving joint, the last one ending
  /// at the hand frame (so KDL solvers on it, e.g. IK, work in root/hand frames directly).
  const KDL::Chain& chain() const noexcept TELEMAND_NONBLOCKING;
  /// Constant pose of the F/T sensor frame (ft_link) in the hand frame.
  const Eigen::Isometry3d& T_hand_sensor() const noexcept TELEMAND_NONBLOCKING;
  /// Constant pose of base_link (the arm's mounting) in the root frame.
  const Eigen::Isometry3d& T_root_base() const noexcept TELEMAND_NONBLOCKING;
  /// Constant pose of tip_link in the hand frame (inverse of the hand_xyz/hand_rpy offset).
  const Eigen::Isometry3d& T_hand_tip() const noexcept TELEMAND_NONBLOCKING;

  // ---- realtime context: noexcept, allocation-free; q/dq must have n_joints() rows ----
  /// Pose of the hand frame in the root frame.
  void fk(const JointVec& q, Eigen::Isometry3d& T_root_hand) const noexcept TELEMAND_NONBLOCKING;
  /// Pose of tip_link (flange) in the root frame.
  void fk_tip(const JointVec& q, Eigen::Isometry3d& T_root_tip) const noexcept TELEMAND_NONBLOCKING;
  /// Geometric Jacobian: twist (v, w) of the hand frame origin, expressed in the root frame.
  void jacobian_root(const JointVec& q, Jacobian& J_root) const noexcept TELEMAND_NONBLOCKING;
  /// Body Jacobian: twist of the hand frame expressed in the hand frame.
  void jacobian_hand(const JointVec& q, Jacobian& J_hand) const noexcept TELEMAND_NONBLOCKING;
  /// Joint torque that holds the arm (plus the configured load) against gravity.
  void gravity(const JointVec& q, JointVec& tau_g) const noexcept TELEMAND_NONBLOCKING;
  /// Coriolis/centrifugal torque C(q, dq) dq.
  void coriolis(const JointVec& q, const JointVec& dq, JointVec& tau_c) const noexcept TELEMAND_NONBLOCKING;
  /// Joint-space inertia matrix M(q).
  void mass(const JointVec& q, JointMat& M) const noexcept TELEMAND_NONBLOCKING;

 private:
  ArmModel();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// URDF -> KDL tree conversion of our own (urdfdom parse; no kdl_parser). Throws ModelError.
/// Exposed for tests and for the simulation backend, which builds its bodies from the same file.
KDL::Tree urdf_to_kdl_tree(const std::string& urdf_path);

struct FtCalibration;
/// The load a wrist sensor carries, from the URDF: mass and centre of mass (in the ft_link frame)
/// of everything rigidly attached beyond ft_link, into ft.load_mass_kg and ft.load_com_sensor_m (a
/// link the URDF does not have leaves ft unchanged). Setup; throws ModelError for an unreadable URDF.
void tool_load_from_urdf(const std::string& urdf_path, const std::string& ft_link, FtCalibration& ft);

}  // namespace telemand::rt
