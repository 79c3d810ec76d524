// From a URDF (urdfdom) to the rigid bodies the simulation needs for one arm, as plain data:
//   links base_link -> ft_link: one body per revolute joint (its child link plus every link hung
//     from it by fixed joints, masses and collision geometry lumped);
//   tool: everything below ft_link (hand, palm, ...) lumped into ONE body, fixed to the last arm
//     body through the F/T sensor joint;
//   static geometry: the links fixed to the URDF's root (torso, station, arm bases).
// Setup code: allocates, throws SimError naming the file and the link/joint at fault.
#pragma once

#include <urdf_model/model.h>
#include <urdf_world/types.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <stdexcept>
#include <string>
#include <vector>

#include "telemand/rt/inertia.hpp"

namespace telemand::sim_ode {

class SimError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Mass properties (CoM and inertia about the CoM in one frame) and their transform and lumping:
/// the URDF tools' (telemand/rt/inertia.hpp).
using rt::combined;
using rt::Inertia;
using rt::transformed;

enum class GeomType { kBox, kCylinder, kSphere, kCapsule };

struct GeomDesc {
  GeomType type = GeomType::kBox;
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // box: x y z; cylinder, capsule: radius, length (z); sphere: radius
  Eigen::Isometry3d T_frame_geom = Eigen::Isometry3d::Identity();  // in the owning body's reference frame
  std::string link;
};

struct BodyDesc {
  std::string name;                // reference link (frame of `inertia` and `geoms`)
  std::vector<std::string> links;  // every URDF link lumped into this body
  Inertia inertia;
  std::vector<GeomDesc> geoms;
};

struct JointDesc {
  std::string name;
  Eigen::Isometry3d T_parent_joint =
      Eigen::Isometry3d::Identity();                // joint frame at q = 0 in the
                                                    // parent body's reference frame (the root frame for joint 0)
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // unit, in the joint frame
  bool limited = true;
  double lower_rad = 0.0, upper_rad = 0.0, effort_Nm = 0.0;
};

struct ArmDesc {
  std::vector<JointDesc> joints;  // chain order
  std::vector<BodyDesc> links;    // links[k] is moved by joints[k]; links.back() carries ft_link
  BodyDesc tool;                  // reference frame = ft_link
  bool default_tool = false;      // nothing with mass below ft_link: a sphere was made up
  Eigen::Isometry3d T_last_ft = Eigen::Isometry3d::Identity();  // ft_link in links.back()'s frame
  Eigen::Isometry3d T_ft_tip = Eigen::Isometry3d::Identity();   // tip_link in the ft_link frame
  // Mass below tip_link (not part of ArmModel's root->tip chain), for ArmModelSpec's load.
  double load_mass_kg = 0.0;
  Eigen::Vector3d load_com_tip = Eigen::Vector3d::Zero();
  std::vector<std::string> notes;  // simplifications made (meshes ignored, joints frozen, ...)

  /// Reference frame of links[k] in the root frame at joint positions q (size joints.size()).
  void link_poses(const double* q, std::vector<Eigen::Isometry3d>& T_root_link) const;
};

struct ArmNames {
  std::string urdf_path, root_link, base_link, tip_link, ft_link;
};

struct DefaultTool {
  double mass_kg = 0.3;
  double radius_m = 0.03;
};

urdf::ModelInterfaceSharedPtr parse_urdf(const std::string& path);

ArmDesc describe_arm(const urdf::ModelInterface& model, const ArmNames& names, const DefaultTool& default_tool);

/// Collision geometry of every link fixed (through fixed joints only) to the URDF's root link,
/// with T_frame_geom in the root_link frame.
std::vector<GeomDesc> static_geometry(const urdf::ModelInterface& model, const std::string& urdf_path,
                                      const std::string& root_link, std::vector<std::string>& notes);

Eigen::Isometry3d to_isometry(const urdf::Pose& pose);

}  // namespace telemand::sim_ode
