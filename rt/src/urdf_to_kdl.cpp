// URDF -> KDL tree conversion (our own, instead of kdl_parser which drags in ROS 1).
// Setup code: allocates and throws ModelError with the file and the link/joint at fault.
#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <kdl/tree.hpp>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include "model_urdf.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/control_common.hpp"
#include "telemand/rt/inertia.hpp"
#include "telemand/rt/urdf_parse.hpp"

namespace telemand::rt {
namespace {

// urdfdom reports what is wrong (malformed XML, missing attribute, a number it cannot read, ...)
// only through console_bridge; capture it so the ModelError can say it instead of "parse failed".
// Errors are kept apart: urdfdom logs some (a mass "nan" it reads as 0) and still returns a model.
class CapturingOutputHandler final : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char* /*filename*/, int /*line*/) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) {
      if (!messages_.empty()) messages_ += "; ";
      messages_ += text;
    }
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) {
      if (!errors_.empty()) errors_ += "; ";
      errors_ += text;
    }
  }
  const std::string& messages() const { return messages_; }
  const std::string& errors() const { return errors_; }

 private:
  std::string messages_;
  std::string errors_;
};

std::mutex& console_bridge_mutex() {
  static std::mutex m;
  return m;
}

KDL::Frame to_kdl(const urdf::Pose& p) {
  double x = 0, y = 0, z = 0, w = 1;
  p.rotation.getQuaternion(x, y, z, w);
  return KDL::Frame(KDL::Rotation::Quaternion(x, y, z, w), KDL::Vector(p.position.x, p.position.y, p.position.z));
}

// KDL::RigidBodyInertia(m, c, Ic) wants Ic about the CoM in the link (segment) axes: the URDF
// inertia rotated out of its <inertial><origin> axes (urdf_inertia).
// parse_urdf_file() has checked the values (inertial_problem).
KDL::RigidBodyInertia to_kdl(const urdf::Inertial& in) {
  return kdl_inertia(urdf_inertia(in));
}

KDL::Joint to_kdl(const urdf::Joint& j, const KDL::Frame& T_parent_joint, const std::string& file) {
  switch (j.type) {
    case urdf::Joint::FIXED:
      return KDL::Joint(j.name, KDL::Joint::Fixed);
    case urdf::Joint::REVOLUTE:
    case urdf::Joint::CONTINUOUS:
    case urdf::Joint::PRISMATIC: {
      KDL::Vector axis(j.axis.x, j.axis.y, j.axis.z);
      const double norm = axis.Norm();
      if (!(norm > 1e-9)) {
        throw ModelError("URDF '" + file + "': joint '" + j.name + "' (child link '" + j.child_link_name +
                         "') has a zero-length axis");
      }
      axis = axis / norm;
      // KDL joints live in the parent segment frame: origin and axis rotated by the joint origin.
      const KDL::Vector axis_parent = T_parent_joint.M * axis;
      const auto type = j.type == urdf::Joint::PRISMATIC ? KDL::Joint::TransAxis : KDL::Joint::RotAxis;
      return KDL::Joint(j.name, T_parent_joint.p, axis_parent, type);
    }
    case urdf::Joint::FLOATING:
    case urdf::Joint::PLANAR:
    default: {
      const char* type_name = j.type == urdf::Joint::FLOATING ? "floating"
                              : j.type == urdf::Joint::PLANAR ? "planar"
                                                              : "unknown";
      throw ModelError("URDF '" + file + "': joint '" + j.name + "' (child link '" + j.child_link_name +
                       "') is of type '" + type_name + "'; supported: revolute, continuous, prismatic, fixed");
    }
  }
}

void add_children(const urdf::Link& parent, KDL::Tree& tree, const std::string& file) {
  for (const auto& child : parent.child_links) {
    const auto& joint = child->parent_joint;
    if (!joint) {
      throw ModelError("URDF '" + file + "': link '" + child->name + "' has no parent joint");
    }
    const KDL::Frame T_parent_child = to_kdl(joint->parent_to_joint_origin_transform);
    const KDL::RigidBodyInertia I = child->inertial ? to_kdl(*child->inertial) : KDL::RigidBodyInertia::Zero();
    // Segment(f_tip) is the child frame at q = 0 in the parent frame; KDL stores it relative to
    // the joint pose so that pose(q) = joint.pose(q) * f_tip.
    const KDL::Segment segment(child->name, to_kdl(*joint, T_parent_child, file), T_parent_child, I);
    if (!tree.addSegment(segment, parent.name)) {
      throw ModelError("URDF '" + file + "': could not add link '" + child->name + "' below '" + parent.name +
                       "' (duplicate name?)");
    }
    add_children(*child, tree, file);
  }
}

}  // namespace

urdf::ModelInterfaceSharedPtr parse_urdf_file(const std::string& urdf_path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(urdf_path, ec)) {
    throw ModelError("URDF '" + urdf_path + "': file not found (or not a regular file)");
  }
  std::ifstream in(urdf_path);
  if (!in) {
    throw ModelError("URDF '" + urdf_path + "': cannot open for reading");
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string xml = buffer.str();

  urdf::ModelInterfaceSharedPtr model;
  std::string parser_messages, parser_errors;
  {
    const std::lock_guard<std::mutex> lock(console_bridge_mutex());
    CapturingOutputHandler capture;
    struct Restore {
      ~Restore() { console_bridge::restorePreviousOutputHandler(); }
    };
    console_bridge::useOutputHandler(&capture);
    {
      const Restore restore;
      model = urdf::parseURDF(xml);
    }
    parser_messages = capture.messages();
    parser_errors = capture.errors();
  }
  if (!model) {
    throw ModelError("URDF '" + urdf_path + "': parse failed" +
                     (parser_messages.empty() ? std::string() : ": " + parser_messages));
  }
  if (!parser_errors.empty()) {
    throw UrdfValueError("URDF '" + urdf_path + "': urdfdom could not read it: " + parser_errors);
  }
  std::vector<urdf::LinkSharedPtr> links;
  model->getLinks(links);
  for (const auto& link : links) {
    if (!link->inertial) continue;
    const std::string why = inertial_problem(*link->inertial, false);
    if (!why.empty()) throw UrdfValueError("URDF '" + urdf_path + "': link '" + link->name + "': " + why);
  }
  return model;
}

std::string inertial_problem(const urdf::Inertial& in, bool moving) {
  std::ostringstream o;
  if (!std::isfinite(in.mass) || in.mass < 0.0 || (moving && !(in.mass > 0.0))) {
    o << "expected a finite mass " << (moving ? "> 0" : ">= 0") << ", found " << in.mass;
    return o.str();
  }
  const double v[6] = {in.ixx, in.iyy, in.izz, in.ixy, in.ixz, in.iyz};
  const char* names[6] = {"ixx", "iyy", "izz", "ixy", "ixz", "iyz"};
  for (int i = 0; i < 6; ++i) {
    if (!std::isfinite(v[i])) {
      o << "expected a finite inertia " << names[i] << ", found " << v[i];
      return o.str();
    }
  }
  Eigen::Matrix3d I;
  I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
  const Eigen::Vector3d l = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(I, Eigen::EigenvaluesOnly).eigenvalues();
  const double tol = 1e-9 * std::abs(I.trace());
  if (l(0) < -tol || (moving && !(l(0) > tol))) {
    o << "expected an inertia tensor with principal moments " << (moving ? "> 0" : ">= 0")
      << ", found principal moments " << l(0) << ", " << l(1) << ", " << l(2) << " kg m^2";
    return o.str();
  }
  // Ascending order: I1 + I2 >= I3 is the only one of the three inequalities that can fail.
  if (l(0) + l(1) < l(2) - tol) {
    o << "expected principal moments of inertia satisfying the triangle inequality (I1 + I2 >= I3), found " << l(0)
      << " + " << l(1) << " < " << l(2) << " kg m^2";
    return o.str();
  }
  return "";
}

ParsedUrdf parse_urdf_to_kdl(const std::string& urdf_path) {
  const urdf::ModelInterfaceSharedPtr model = parse_urdf_file(urdf_path);
  const urdf::LinkConstSharedPtr root = model->getRoot();
  if (!root) {
    throw ModelError("URDF '" + urdf_path + "': no root link");
  }
  // KDL's tree root is a bare frame: the root link's own inertial does not enter the tree
  // (it never moves relative to the root, so no chain dynamics depends on it).
  ParsedUrdf parsed{KDL::Tree(root->name), model};
  add_children(*root, parsed.tree, urdf_path);
  return parsed;
}

KDL::Tree urdf_to_kdl_tree(const std::string& urdf_path) {
  return parse_urdf_to_kdl(urdf_path).tree;
}

void tool_load_from_urdf(const std::string& urdf_path, const std::string& ft_link, FtCalibration& ft) {
  const KDL::Tree tree = urdf_to_kdl_tree(urdf_path);
  auto it = tree.getSegments().find(ft_link);
  if (it == tree.getSegments().end()) return;
  KDL::RigidBodyInertia I = KDL::RigidBodyInertia::Zero();
  // Walk the subtree below ft_link accumulating inertias expressed in the ft_link frame.
  struct Item {
    KDL::SegmentMap::const_iterator seg;
    KDL::Frame T_ft_parent;
  };
  std::vector<Item> stack;
  for (auto child : GetTreeElementChildren(it->second)) stack.push_back({child, KDL::Frame::Identity()});
  while (!stack.empty()) {
    Item item = stack.back();
    stack.pop_back();
    const KDL::Segment& s = GetTreeElementSegment(item.seg->second);
    const KDL::Frame T_ft_seg = item.T_ft_parent * s.pose(0.0);
    I = I + T_ft_seg * s.getInertia();
    for (auto child : GetTreeElementChildren(item.seg->second)) stack.push_back({child, T_ft_seg});
  }
  ft.load_mass_kg = I.getMass();
  const KDL::Vector c = I.getCOG();
  ft.load_com_sensor_m = Eigen::Vector3d(c.x(), c.y(), c.z());
}

}  // namespace telemand::rt
