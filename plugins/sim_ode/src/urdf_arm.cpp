#include "urdf_arm.hpp"

#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <functional>

#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/urdf_parse.hpp"

namespace telemand::sim_ode {
namespace {

bool is_movable(const urdf::Joint& j) {
  return j.type != urdf::Joint::FIXED;
}

const char* joint_type_name(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE:
      return "revolute";
    case urdf::Joint::CONTINUOUS:
      return "continuous";
    case urdf::Joint::PRISMATIC:
      return "prismatic";
    case urdf::Joint::FLOATING:
      return "floating";
    case urdf::Joint::PLANAR:
      return "planar";
    case urdf::Joint::FIXED:
      return "fixed";
    default:
      return "unknown";
  }
}

Inertia link_inertia(const urdf::Link& link) {
  return link.inertial ? rt::urdf_inertia(*link.inertial) : Inertia{};
}

// Adds `link`'s inertia and collision primitives, expressed in the body frame via T_body_link.
void add_link(BodyDesc& body, const urdf::Link& link, const Eigen::Isometry3d& T_body_link, const std::string& file,
              std::vector<std::string>& notes) {
  body.links.push_back(link.name);
  const Inertia in = link_inertia(link);
  if (in.m_kg > 0.0) body.inertia = combined(body.inertia, transformed(in, T_body_link));
  for (const auto& col : link.collision_array) {
    if (!col || !col->geometry) continue;
    GeomDesc g;
    g.link = link.name;
    g.T_frame_geom = T_body_link * to_isometry(col->origin);
    switch (col->geometry->type) {
      case urdf::Geometry::BOX: {
        const auto& b = static_cast<const urdf::Box&>(*col->geometry);
        g.type = GeomType::kBox;
        g.size = Eigen::Vector3d(b.dim.x, b.dim.y, b.dim.z);
        break;
      }
      case urdf::Geometry::CYLINDER: {
        const auto& c = static_cast<const urdf::Cylinder&>(*col->geometry);
        g.type = GeomType::kCylinder;
        g.size = Eigen::Vector3d(c.radius, c.length, 0.0);
        break;
      }
      case urdf::Geometry::SPHERE: {
        const auto& s = static_cast<const urdf::Sphere&>(*col->geometry);
        g.type = GeomType::kSphere;
        g.size = Eigen::Vector3d(s.radius, 0.0, 0.0);
        break;
      }
      default:
        notes.push_back("URDF '" + file + "': link '" + link.name +
                        "': mesh collision geometry ignored (only box, cylinder and sphere are simulated)");
        continue;
    }
    body.geoms.push_back(g);
  }
}

// Lumps `link` and everything hung below it into `body`, stopping at `stop` joints.
void lump_subtree(BodyDesc& body, const urdf::Link& link, const Eigen::Isometry3d& T_body_link,
                  const std::function<bool(const urdf::Joint&)>& stop, const std::string& file,
                  std::vector<std::string>& notes) {
  add_link(body, link, T_body_link, file, notes);
  for (const auto& j : link.child_joints) {
    if (stop(*j)) continue;
    if (is_movable(*j)) {
      notes.push_back("URDF '" + file + "': joint '" + j->name + "' (" + joint_type_name(j->type) +
                      ") is not part of a simulated arm chain; frozen at 0 and lumped into '" + body.name + "'");
    }
    for (const auto& child : link.child_links) {
      if (child->parent_joint && child->parent_joint->name == j->name) {
        lump_subtree(body, *child, T_body_link * to_isometry(j->parent_to_joint_origin_transform), stop, file, notes);
      }
    }
  }
}

urdf::LinkConstSharedPtr require_link(const urdf::ModelInterface& model, const std::string& file,
                                      const std::string& key, const std::string& name) {
  urdf::LinkConstSharedPtr link = model.getLink(name);
  if (!link) throw SimError("URDF '" + file + "': " + key + " '" + name + "' not found");
  return link;
}

// Pose of `link` in the frame of its ancestor `ancestor` with every joint at 0; false when
// `ancestor` is not an ancestor or a movable joint lies between them.
bool fixed_pose(const urdf::ModelInterface& model, const std::string& ancestor, const std::string& link,
                Eigen::Isometry3d& T) {
  T = Eigen::Isometry3d::Identity();
  std::string current = link;
  while (current != ancestor) {
    const urdf::LinkConstSharedPtr l = model.getLink(current);
    if (!l || !l->parent_joint) return false;
    if (is_movable(*l->parent_joint)) return false;
    T = to_isometry(l->parent_joint->parent_to_joint_origin_transform) * T;
    current = l->parent_joint->parent_link_name;
  }
  return true;
}

}  // namespace

Eigen::Isometry3d to_isometry(const urdf::Pose& pose) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  double x = 0, y = 0, z = 0, w = 1;
  pose.rotation.getQuaternion(x, y, z, w);
  T.linear() = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  return T;
}

void ArmDesc::link_poses(const double* q, std::vector<Eigen::Isometry3d>& T_root_link) const {
  T_root_link.resize(links.size());
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (std::size_t k = 0; k < joints.size(); ++k) {
    const JointDesc& j = joints[k];
    T = T * j.T_parent_joint * Eigen::Isometry3d(Eigen::AngleAxisd(q[k], j.axis));
    T_root_link[k] = T;
  }
}

urdf::ModelInterfaceSharedPtr parse_urdf(const std::string& path) {
  // The arm model's strict reading: what urdfdom only logs and unphysical inertials are errors.
  try {
    return rt::parse_urdf_file(path);
  } catch (const rt::ModelError& e) {
    throw SimError(e.what());
  }
}

ArmDesc describe_arm(const urdf::ModelInterface& model, const ArmNames& names, const DefaultTool& default_tool) {
  const std::string& file = names.urdf_path;
  ArmDesc arm;
  const urdf::LinkConstSharedPtr base = require_link(model, file, "base_link", names.base_link);
  const urdf::LinkConstSharedPtr ft = require_link(model, file, "ft_link", names.ft_link);
  require_link(model, file, "root_link", names.root_link);
  require_link(model, file, "tip_link", names.tip_link);

  Eigen::Isometry3d T_root_base;
  if (!fixed_pose(model, names.root_link, names.base_link, T_root_base)) {
    throw SimError("URDF '" + file + "': base_link '" + names.base_link + "' is not fixed below root_link '" +
                   names.root_link + "' (fixed joints only between them)");
  }

  // Joints on the path base_link -> ft_link, in chain order.
  std::vector<urdf::JointConstSharedPtr> path;
  for (urdf::LinkConstSharedPtr l = ft; l->name != names.base_link;) {
    if (!l->parent_joint) {
      throw SimError("URDF '" + file + "': ft_link '" + names.ft_link + "' is not below base_link '" + names.base_link +
                     "'");
    }
    path.push_back(l->parent_joint);
    l = model.getLink(l->parent_joint->parent_link_name);
  }
  std::reverse(path.begin(), path.end());

  std::vector<urdf::JointConstSharedPtr> moving;
  for (const auto& j : path) {
    if (!is_movable(*j)) continue;
    if (j->type != urdf::Joint::REVOLUTE && j->type != urdf::Joint::CONTINUOUS) {
      throw SimError("URDF '" + file + "': joint '" + j->name + "' is " + joint_type_name(j->type) +
                     "; the simulated arm supports revolute and continuous joints only");
    }
    moving.push_back(j);
  }
  if (moving.empty()) {
    throw SimError("URDF '" + file + "': no revolute joint between base_link '" + names.base_link + "' and ft_link '" +
                   names.ft_link + "'");
  }

  // Joint frames: joint 0 relative to the root, joint k relative to the child link of joint k-1.
  for (std::size_t k = 0; k < moving.size(); ++k) {
    const urdf::Joint& j = *moving[k];
    JointDesc jd;
    jd.name = j.name;
    const std::string ref = k == 0 ? names.root_link : moving[k - 1]->child_link_name;
    Eigen::Isometry3d T_ref_parent;
    if (!fixed_pose(model, ref, j.parent_link_name, T_ref_parent)) {
      throw SimError("URDF '" + file + "': cannot place joint '" + j.name + "' relative to '" + ref + "'");
    }
    jd.T_parent_joint = T_ref_parent * to_isometry(j.parent_to_joint_origin_transform);
    jd.axis = Eigen::Vector3d(j.axis.x, j.axis.y, j.axis.z);
    if (jd.axis.norm() < 1e-9) throw SimError("URDF '" + file + "': joint '" + j.name + "' has a zero axis");
    jd.axis.normalize();
    jd.limited = j.type == urdf::Joint::REVOLUTE && j.limits && j.limits->upper > j.limits->lower;
    if (jd.limited) {
      jd.lower_rad = j.limits->lower;
      jd.upper_rad = j.limits->upper;
    }
    jd.effort_Nm = (j.limits && j.limits->effort > 0.0) ? j.limits->effort : 1e9;
    arm.joints.push_back(jd);
  }

  // Bodies: child link of each joint plus its fixed subtree, up to the next chain joint; the
  // subtree below ft_link is the tool.
  const auto is_chain_joint = [&](const urdf::Joint& j) {
    return std::any_of(moving.begin(), moving.end(), [&](const auto& m) { return m->name == j.name; });
  };
  const auto below_ft = [&](const urdf::Joint& j) { return j.parent_link_name == names.ft_link; };
  for (std::size_t k = 0; k < moving.size(); ++k) {
    BodyDesc body;
    body.name = moving[k]->child_link_name;
    lump_subtree(
        body, *model.getLink(body.name), Eigen::Isometry3d::Identity(),
        [&](const urdf::Joint& j) { return is_chain_joint(j) || below_ft(j); }, file, arm.notes);
    arm.links.push_back(body);
  }
  const BodyDesc& last = arm.links.back();
  if (std::find(last.links.begin(), last.links.end(), names.ft_link) == last.links.end()) {
    throw SimError("URDF '" + file + "': ft_link '" + names.ft_link +
                   "' is not rigidly attached after the last joint '" + moving.back()->name + "'");
  }
  if (!fixed_pose(model, last.name, names.ft_link, arm.T_last_ft)) {
    throw SimError("URDF '" + file + "': ft_link '" + names.ft_link + "' is not fixed to '" + last.name + "'");
  }

  arm.tool.name = names.ft_link;
  for (const auto& j : ft->child_joints) {
    if (is_movable(*j)) {
      arm.notes.push_back("URDF '" + file + "': joint '" + j->name +
                          "' below ft_link is frozen at 0 (the tool is one body)");
    }
    const urdf::LinkConstSharedPtr child = model.getLink(j->child_link_name);
    lump_subtree(
        arm.tool, *child, to_isometry(j->parent_to_joint_origin_transform), [](const urdf::Joint&) { return false; },
        file, arm.notes);
  }
  if (arm.tool.inertia.m_kg <= 0.0) {
    // Nothing with mass beyond the sensor: a small sphere so that the sensor has a load to measure.
    arm.default_tool = true;
    Inertia s;
    s.m_kg = default_tool.mass_kg;
    s.c = Eigen::Vector3d(0, 0, default_tool.radius_m);
    s.I_c = Eigen::Matrix3d::Identity() * 0.4 * s.m_kg * default_tool.radius_m * default_tool.radius_m;
    arm.tool.inertia = s;
    GeomDesc g;
    g.type = GeomType::kSphere;
    g.size = Eigen::Vector3d(default_tool.radius_m, 0, 0);
    g.T_frame_geom.translation() = s.c;
    g.link = "(default tool)";
    arm.tool.geoms.push_back(g);
    arm.notes.push_back("URDF '" + file + "': nothing with mass below ft_link '" + names.ft_link + "'; simulating a " +
                        std::to_string(default_tool.mass_kg) + " kg sphere as the tool");
  }

  // tip_link relative to ft_link: tip is in the last arm body or in the tool, rigid either way.
  Eigen::Isometry3d T_last_tip;
  Eigen::Isometry3d T_ft_tip_direct;
  if (fixed_pose(model, names.ft_link, names.tip_link, T_ft_tip_direct)) {
    arm.T_ft_tip = T_ft_tip_direct;
  } else if (fixed_pose(model, last.name, names.tip_link, T_last_tip)) {
    arm.T_ft_tip = arm.T_last_ft.inverse() * T_last_tip;
  } else {
    throw SimError("URDF '" + file + "': tip_link '" + names.tip_link +
                   "' is not rigidly attached after the last joint '" + moving.back()->name + "'");
  }

  // Load for gravity compensation: what hangs below tip_link, which ArmModel's root->tip chain
  // does not contain, expressed in the tip frame.
  {
    BodyDesc below_tip;
    below_tip.name = names.tip_link;
    std::vector<std::string> ignored;
    const urdf::LinkConstSharedPtr tip = model.getLink(names.tip_link);
    for (const auto& j : tip->child_joints) {
      lump_subtree(
          below_tip, *model.getLink(j->child_link_name), to_isometry(j->parent_to_joint_origin_transform),
          [](const urdf::Joint&) { return false; }, file, ignored);
    }
    Inertia load = below_tip.inertia;
    if (arm.default_tool) load = combined(load, transformed(arm.tool.inertia, arm.T_ft_tip.inverse()));
    arm.load_mass_kg = load.m_kg;
    arm.load_com_tip = load.c;
  }
  return arm;
}

std::vector<GeomDesc> static_geometry(const urdf::ModelInterface& model, const std::string& urdf_path,
                                      const std::string& root_link, std::vector<std::string>& notes) {
  const urdf::LinkConstSharedPtr top = model.getRoot();
  if (!top) throw SimError("URDF '" + urdf_path + "': no root link");
  Eigen::Isometry3d T_top_root;
  if (!fixed_pose(model, top->name, root_link, T_top_root)) {
    throw SimError("URDF '" + urdf_path + "': root_link '" + root_link + "' is not fixed to the URDF root '" +
                   top->name + "'");
  }
  BodyDesc fixed;
  fixed.name = root_link;
  std::vector<std::string> ignored;
  lump_subtree(
      fixed, *top, T_top_root.inverse(), [](const urdf::Joint& j) { return is_movable(j); }, urdf_path, ignored);
  for (const auto& n : ignored) {
    if (n.find("mesh") != std::string::npos) notes.push_back(n);
  }
  return fixed.geoms;
}

}  // namespace telemand::sim_ode
