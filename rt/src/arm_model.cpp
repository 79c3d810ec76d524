// ArmModel: one arm's chain (root_link -> hand frame) from the URDF, with KDL solvers sized once.
// load() is setup code (allocates, throws ModelError); every query is realtime context.
#include "telemand/rt/arm_model.hpp"

#include <urdf_model/model.h>

#include <algorithm>
#include <cmath>
#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/jntspaceinertiamatrix.hpp>
#include <kdl/tree.hpp>
#include <limits>
#include <sstream>
#include <vector>

#include "model_urdf.hpp"
#include "telemand/rt/inertia.hpp"
#include "telemand/rt/urdf_parse.hpp"

namespace telemand::rt {
namespace {

// Inertia bookkeeping in Eigen (telemand/rt/inertia.hpp), to fold fixed joints.

Eigen::Isometry3d to_eigen(const KDL::Frame& F) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = F.M(r, c);
    T.translation()(r) = F.p(r);
  }
  return T;
}

bool is_moving(const KDL::Segment& s) {
  return s.getJoint().getType() != KDL::Joint::Fixed;
}

// Folds fixed segments into their moving neighbours: the result has one segment per moving
// joint, with the same kinematics and dynamics, so the solvers do not iterate over frames that
// never move. Fixed segments before the first joint move its joint origin/axis; their inertia is
// dropped (it never moves relative to the root and so enters no torque).
KDL::Chain fold_fixed(const std::vector<KDL::Segment>& raw) {
  std::vector<KDL::Segment> out;
  KDL::Frame T_lead = KDL::Frame::Identity();
  for (const KDL::Segment& seg : raw) {
    if (!is_moving(seg)) {
      if (out.empty()) {
        T_lead = T_lead * seg.pose(0.0);
        continue;
      }
      const KDL::Segment& last = out.back();
      const KDL::Frame F = seg.pose(0.0);  // new tip in the old tip frame
      const Inertia merged = combined(transformed(inertia_from_kdl(last.getInertia()), to_eigen(F.Inverse())),
                                      inertia_from_kdl(seg.getInertia()));
      out.back() = KDL::Segment(last.getName(), last.getJoint(), last.pose(0.0) * F, kdl_inertia(merged));
      continue;
    }
    if (out.empty()) {
      const KDL::Joint& j = seg.getJoint();
      const KDL::Joint moved(j.getName(), T_lead * j.JointOrigin(), T_lead.M * j.JointAxis(), j.getType());
      out.emplace_back(seg.getName(), moved, T_lead * seg.pose(0.0), seg.getInertia());
    } else {
      out.push_back(seg);
    }
  }
  KDL::Chain chain;
  for (const KDL::Segment& s : out) chain.addSegment(s);
  return chain;
}

std::string link_list(const KDL::Tree& tree) {
  std::vector<std::string> names;
  for (const auto& [name, element] : tree.getSegments()) names.push_back(name);
  std::sort(names.begin(), names.end());
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

void require_link(const KDL::Tree& tree, const std::string& file, const std::string& key, const std::string& link) {
  if (tree.getSegments().count(link) == 0) {
    throw ModelError("URDF '" + file + "': " + key + " '" + link + "' not found; available links: " + link_list(tree));
  }
}

// Segments from `ancestor` (exclusive) down to `link` (inclusive), or false if `ancestor` is not
// an ancestor of `link`.
bool path_from(const KDL::Tree& tree, const std::string& ancestor, const std::string& link,
               std::vector<KDL::Segment>& path) {
  path.clear();
  const std::string& tree_root = tree.getRootSegment()->first;
  std::string current = link;
  while (current != ancestor) {
    if (current == tree_root) return false;
    const auto it = tree.getSegments().find(current);
    path.push_back(GetTreeElementSegment(it->second));
    current = GetTreeElementParent(it->second)->first;
  }
  std::reverse(path.begin(), path.end());
  return true;
}

KDL::Frame pose_at_zero(const std::vector<KDL::Segment>& path) {
  KDL::Frame T = KDL::Frame::Identity();
  for (const auto& s : path) T = T * s.pose(0.0);
  return T;
}

}  // namespace

struct ArmModel::Impl {
  ArmModelSpec spec;
  KDL::Chain chain;  // root -> hand frame; the solvers below keep references to it
  int n = 0;
  JointLimits limits;
  std::array<std::string, kMaxJoints> joint_names;
  Eigen::Isometry3d T_hand_sensor = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_hand_tip = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_root_base = Eigen::Isometry3d::Identity();
  std::unique_ptr<KDL::ChainFkSolverPos_recursive> fk_solver;
  std::unique_ptr<KDL::ChainJntToJacSolver> jac_solver;
  std::unique_ptr<KDL::ChainDynParam> dyn_solver;
  // Scratch sized at load: queries copy into these element by element and never allocate.
  mutable KDL::JntArray q, dq, tau;
  mutable KDL::Jacobian J;
  mutable KDL::JntSpaceInertiaMatrix M;
  mutable KDL::Frame F;

  void load_q(const JointVec& q_in) const noexcept {
    for (int i = 0; i < n; ++i) q(i) = q_in(i);
  }
};

ArmModel::ArmModel() : impl_(std::make_unique<Impl>()) {}
ArmModel::~ArmModel() = default;

std::unique_ptr<ArmModel> ArmModel::load(const ArmModelSpec& spec) {
  const std::string& file = spec.urdf_path;
  ParsedUrdf parsed = parse_urdf_to_kdl(file);
  const KDL::Tree& tree = parsed.tree;

  require_link(tree, file, "root_link", spec.root_link);
  require_link(tree, file, "tip_link", spec.tip_link);
  require_link(tree, file, "base_link", spec.base_link);
  const std::string ft_link = spec.ft_link.empty() ? spec.tip_link : spec.ft_link;
  require_link(tree, file, "ft_link", ft_link);
  if (spec.root_link == spec.tip_link) {
    throw ModelError("URDF '" + file + "': root_link and tip_link are both '" + spec.root_link +
                     "'; expected a chain with at least one joint");
  }

  std::vector<KDL::Segment> raw;
  if (!path_from(tree, spec.root_link, spec.tip_link, raw)) {
    throw ModelError("URDF '" + file + "': tip_link '" + spec.tip_link + "' is not below root_link '" + spec.root_link +
                     "' in the link tree");
  }

  // base_link: on the path, and rigidly attached to the root (the arm base does not move).
  std::vector<KDL::Segment> to_base;
  if (spec.base_link != spec.root_link) {
    const auto on_path =
        std::find_if(raw.begin(), raw.end(), [&](const KDL::Segment& s) { return s.getName() == spec.base_link; });
    if (on_path == raw.end()) {
      throw ModelError("URDF '" + file + "': base_link '" + spec.base_link + "' does not lie between root_link '" +
                       spec.root_link + "' and tip_link '" + spec.tip_link + "'");
    }
    to_base.assign(raw.begin(), on_path + 1);
    for (const auto& s : to_base) {
      if (is_moving(s)) {
        throw ModelError("URDF '" + file + "': joint '" + s.getJoint().getName() + "' between root_link '" +
                         spec.root_link + "' and base_link '" + spec.base_link +
                         "' moves; the arm base must be fixed to the root");
      }
    }
  }

  int n_moving = 0;
  std::size_t last_moving = 0;
  for (std::size_t i = 0; i < raw.size(); ++i) {
    if (is_moving(raw[i])) {
      ++n_moving;
      last_moving = i;
    }
  }
  if (n_moving == 0) {
    throw ModelError("URDF '" + file + "': no moving joint between root_link '" + spec.root_link + "' and tip_link '" +
                     spec.tip_link + "'");
  }
  if (n_moving > kMaxJoints) {
    throw ModelError("URDF '" + file + "': " + std::to_string(n_moving) + " moving joints between root_link '" +
                     spec.root_link + "' and tip_link '" + spec.tip_link + "'; at most " + std::to_string(kMaxJoints) +
                     " supported");
  }
  // Every link a joint of the chain moves must be a body the dynamics (mass matrix) and the
  // simulation (ODE's mass check) can accelerate: mass > 0, principal moments > 0.
  for (const KDL::Segment& s : raw) {
    if (!is_moving(s)) continue;
    const urdf::LinkConstSharedPtr link = parsed.model->getLink(s.getName());
    const std::string why = link && link->inertial ? inertial_problem(*link->inertial, true)
                                                   : "expected an <inertial> with mass > 0, found none";
    if (!why.empty()) {
      throw UrdfValueError("URDF '" + file + "': link '" + s.getName() + "' (moved by joint '" +
                           s.getJoint().getName() + "' of the arm chain): " + why);
    }
  }
  // The link the last joint moves: tip, hand frame and F/T sensor must all be rigid to it.
  const std::string last_link = raw[last_moving].getName();
  const KDL::Frame T_last_tip =
      pose_at_zero(std::vector<KDL::Segment>(raw.begin() + static_cast<std::ptrdiff_t>(last_moving) + 1, raw.end()));
  std::vector<KDL::Segment> to_ft;
  KDL::Frame T_last_ft = KDL::Frame::Identity();
  if (ft_link != last_link) {
    if (!path_from(tree, last_link, ft_link, to_ft) ||
        std::any_of(to_ft.begin(), to_ft.end(), [](const KDL::Segment& s) { return is_moving(s); })) {
      throw ModelError("URDF '" + file + "': ft_link '" + ft_link + "' is not rigidly attached to '" + last_link +
                       "' (the link moved by the chain's last joint '" + raw[last_moving].getJoint().getName() + "')");
    }
    T_last_ft = pose_at_zero(to_ft);
  }

  const KDL::Frame T_tip_hand(KDL::Rotation::RPY(spec.hand_rpy.x(), spec.hand_rpy.y(), spec.hand_rpy.z()),
                              KDL::Vector(spec.hand_xyz.x(), spec.hand_xyz.y(), spec.hand_xyz.z()));
  std::vector<KDL::Segment> with_hand = raw;
  with_hand.emplace_back("hand_frame", KDL::Joint("hand_frame_fixed", KDL::Joint::Fixed), T_tip_hand);

  std::unique_ptr<ArmModel> model(new ArmModel());
  Impl& m = *model->impl_;
  m.spec = spec;
  m.chain = fold_fixed(with_hand);
  m.n = static_cast<int>(m.chain.getNrOfJoints());

  const KDL::Frame T_last_hand = T_last_tip * T_tip_hand;
  m.T_hand_tip = to_eigen(T_tip_hand.Inverse());
  m.T_hand_sensor = to_eigen(T_last_hand.Inverse() * T_last_ft);
  m.T_root_base = to_eigen(pose_at_zero(to_base));

  if (spec.load_mass_kg < 0.0 || !std::isfinite(spec.load_mass_kg)) {
    throw ModelError("URDF '" + file + "': load_mass_kg " + std::to_string(spec.load_mass_kg) +
                     " is invalid (expected a finite value >= 0)");
  }
  if (spec.load_mass_kg > 0.0) {
    // The last folded segment's frame is the hand frame.
    const unsigned last = m.chain.getNrOfSegments() - 1;
    KDL::Segment& seg = m.chain.segments[last];
    Inertia load;
    load.m_kg = spec.load_mass_kg;
    load.c = m.T_hand_tip * spec.load_com_tip;
    seg = KDL::Segment(seg.getName(), seg.getJoint(), seg.pose(0.0),
                       kdl_inertia(combined(inertia_from_kdl(seg.getInertia()), load)));
  }

  // Joint names and limits, in chain order.
  const double inf = std::numeric_limits<double>::infinity();
  m.limits.q_min_rad.resize(m.n);
  m.limits.q_max_rad.resize(m.n);
  m.limits.dq_max_rad_s.resize(m.n);
  m.limits.tau_max_Nm.resize(m.n);
  int k = 0;
  for (const auto& s : raw) {
    if (!is_moving(s)) continue;
    const std::string& jname = s.getJoint().getName();
    m.joint_names[static_cast<std::size_t>(k)] = jname;
    const urdf::JointConstSharedPtr uj = parsed.model->getJoint(jname);
    const bool continuous = uj && uj->type == urdf::Joint::CONTINUOUS;
    const auto& lim = uj ? uj->limits : nullptr;
    m.limits.q_min_rad(k) = (continuous || !lim) ? -inf : lim->lower;
    m.limits.q_max_rad(k) = (continuous || !lim) ? inf : lim->upper;
    m.limits.dq_max_rad_s(k) = (lim && lim->velocity > 0.0) ? lim->velocity : inf;
    m.limits.tau_max_Nm(k) = (lim && lim->effort > 0.0) ? lim->effort : inf;
    ++k;
  }

  const Eigen::Vector3d& g = spec.gravity_root;
  m.fk_solver = std::make_unique<KDL::ChainFkSolverPos_recursive>(m.chain);
  m.jac_solver = std::make_unique<KDL::ChainJntToJacSolver>(m.chain);
  m.dyn_solver = std::make_unique<KDL::ChainDynParam>(m.chain, KDL::Vector(g.x(), g.y(), g.z()));
  m.q.resize(static_cast<unsigned>(m.n));
  m.dq.resize(static_cast<unsigned>(m.n));
  m.tau.resize(static_cast<unsigned>(m.n));
  m.J.resize(static_cast<unsigned>(m.n));
  m.M.resize(static_cast<unsigned>(m.n));
  return model;
}

int ArmModel::n_joints() const noexcept {
  return impl_->n;
}
const JointLimits& ArmModel::limits() const noexcept {
  return impl_->limits;
}
const std::array<std::string, kMaxJoints>& ArmModel::joint_names() const noexcept {
  return impl_->joint_names;
}
const ArmModelSpec& ArmModel::spec() const noexcept {
  return impl_->spec;
}
const KDL::Chain& ArmModel::chain() const noexcept {
  return impl_->chain;
}
const Eigen::Isometry3d& ArmModel::T_hand_sensor() const noexcept {
  return impl_->T_hand_sensor;
}
const Eigen::Isometry3d& ArmModel::T_root_base() const noexcept {
  return impl_->T_root_base;
}
const Eigen::Isometry3d& ArmModel::T_hand_tip() const noexcept {
  return impl_->T_hand_tip;
}

void ArmModel::fk(const JointVec& q, Eigen::Isometry3d& T_root_hand) const noexcept {
  const Impl& m = *impl_;
  m.load_q(q);
  m.fk_solver->JntToCart(m.q, m.F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T_root_hand.linear()(r, c) = m.F.M(r, c);
    T_root_hand.translation()(r) = m.F.p(r);
  }
  T_root_hand.makeAffine();
}

void ArmModel::fk_tip(const JointVec& q, Eigen::Isometry3d& T_root_tip) const noexcept {
  Eigen::Isometry3d T_root_hand;
  fk(q, T_root_hand);
  T_root_tip = T_root_hand * impl_->T_hand_tip;
}

void ArmModel::jacobian_root(const JointVec& q, Jacobian& J_root) const noexcept {
  const Impl& m = *impl_;
  m.load_q(q);
  m.jac_solver->JntToJac(m.q, m.J);
  J_root.resize(6, m.n);
  for (int c = 0; c < m.n; ++c) {
    for (int r = 0; r < 6; ++r) J_root(r, c) = m.J(static_cast<unsigned>(r), static_cast<unsigned>(c));
  }
}

void ArmModel::jacobian_hand(const JointVec& q, Jacobian& J_hand) const noexcept {
  Eigen::Isometry3d T_root_hand;
  fk(q, T_root_hand);
  jacobian_root(q, J_hand);
  const Eigen::Matrix3d R_hand_root = T_root_hand.linear().transpose();
  J_hand.topRows<3>() = (R_hand_root * J_hand.topRows<3>()).eval();
  J_hand.bottomRows<3>() = (R_hand_root * J_hand.bottomRows<3>()).eval();
}

void ArmModel::gravity(const JointVec& q, JointVec& tau_g) const noexcept {
  const Impl& m = *impl_;
  m.load_q(q);
  m.dyn_solver->JntToGravity(m.q, m.tau);
  tau_g.resize(m.n);
  for (int i = 0; i < m.n; ++i) tau_g(i) = m.tau(i);
}

void ArmModel::coriolis(const JointVec& q, const JointVec& dq, JointVec& tau_c) const noexcept {
  const Impl& m = *impl_;
  m.load_q(q);
  for (int i = 0; i < m.n; ++i) m.dq(i) = dq(i);
  m.dyn_solver->JntToCoriolis(m.q, m.dq, m.tau);
  tau_c.resize(m.n);
  for (int i = 0; i < m.n; ++i) tau_c(i) = m.tau(i);
}

void ArmModel::mass(const JointVec& q, JointMat& M) const noexcept {
  const Impl& m = *impl_;
  m.load_q(q);
  m.dyn_solver->JntToMass(m.q, m.M);
  M.resize(m.n, m.n);
  for (int r = 0; r < m.n; ++r) {
    for (int c = 0; c < m.n; ++c) M(r, c) = m.M(static_cast<unsigned>(r), static_cast<unsigned>(c));
  }
}

}  // namespace telemand::rt
