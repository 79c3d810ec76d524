// Test-only reference kinematics straight from urdfdom and Eigen, independent of KDL and of our
// URDF->KDL conversion: link frames by composing <origin> and the joint motion, CoM and inertia
// per link, gravity by the potential-energy gradient and the mass matrix from link Jacobians,
// both by central finite differences.
#pragma once

#include <urdf_parser/urdf_parser.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <stdexcept>
#include <string>
#include <vector>

namespace telemand::test {

inline Eigen::Isometry3d to_iso(const urdf::Pose& p) {
  double x = 0, y = 0, z = 0, w = 1;
  p.rotation.getQuaternion(x, y, z, w);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return T;
}

/// vee(log(R)) for a rotation matrix.
inline Eigen::Vector3d rot_log(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

class ReferenceChain {
 public:
  struct Link {
    std::string name;
    Eigen::Isometry3d T_parent_origin;  // joint origin in the parent link
    int q_index = -1;                   // -1: fixed
    bool prismatic = false;
    Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
    double m = 0.0;
    Eigen::Vector3d com = Eigen::Vector3d::Zero();    // in the link frame
    Eigen::Matrix3d I_com = Eigen::Matrix3d::Zero();  // about the CoM, link axes
  };

  ReferenceChain(const std::string& urdf_path, const std::string& root, const std::string& tip) {
    const auto model = urdf::parseURDFFile(urdf_path);
    if (!model) throw std::runtime_error("reference: cannot parse " + urdf_path);
    std::vector<Link> rev;
    auto link = model->getLink(tip);
    while (link && link->name != root) {
      const auto& j = link->parent_joint;
      if (!j) throw std::runtime_error("reference: root not above tip");
      Link l;
      l.name = link->name;
      l.T_parent_origin = to_iso(j->parent_to_joint_origin_transform);
      if (j->type != urdf::Joint::FIXED) {
        l.q_index = 0;  // renumbered below
        l.prismatic = j->type == urdf::Joint::PRISMATIC;
        l.axis = Eigen::Vector3d(j->axis.x, j->axis.y, j->axis.z).normalized();
      }
      if (link->inertial) {
        const auto& in = *link->inertial;
        const Eigen::Isometry3d T_link_inertial = to_iso(in.origin);
        Eigen::Matrix3d I;
        I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
        l.m = in.mass;
        l.com = T_link_inertial.translation();
        l.I_com = T_link_inertial.linear() * I * T_link_inertial.linear().transpose();
      }
      rev.push_back(l);
      link = link->getParent();
    }
    if (!link) throw std::runtime_error("reference: root not found above tip");
    links_.assign(rev.rbegin(), rev.rend());
    for (auto& l : links_) {
      if (l.q_index >= 0) l.q_index = n_++;
    }
  }

  int n() const { return n_; }
  const std::vector<Link>& links() const { return links_; }

  /// Frames of every link on the path (root excluded), in the root frame.
  std::vector<Eigen::Isometry3d> frames(const Eigen::VectorXd& q) const {
    std::vector<Eigen::Isometry3d> out;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (const auto& l : links_) {
      T = T * l.T_parent_origin;
      if (l.q_index >= 0) {
        Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
        if (l.prismatic) {
          M.translation() = l.axis * q(l.q_index);
        } else {
          M.linear() = Eigen::AngleAxisd(q(l.q_index), l.axis).toRotationMatrix();
        }
        T = T * M;
      }
      out.push_back(T);
    }
    return out;
  }

  Eigen::Isometry3d tip(const Eigen::VectorXd& q) const { return frames(q).back(); }

  /// Potential energy V = -sum m_j g . p_cj (extra point mass at extra_com_tip in the tip frame).
  double potential(const Eigen::VectorXd& q, const Eigen::Vector3d& g, double extra_m = 0.0,
                   const Eigen::Vector3d& extra_com_tip = Eigen::Vector3d::Zero()) const {
    const auto F = frames(q);
    double V = 0.0;
    for (std::size_t j = 0; j < links_.size(); ++j) V -= links_[j].m * g.dot(F[j] * links_[j].com);
    V -= extra_m * g.dot(F.back() * extra_com_tip);
    return V;
  }

  /// Holding torque tau_g = dV/dq by central differences.
  Eigen::VectorXd gravity_fd(const Eigen::VectorXd& q, const Eigen::Vector3d& g, double extra_m = 0.0,
                             const Eigen::Vector3d& extra_com_tip = Eigen::Vector3d::Zero(), double h = 1e-6) const {
    Eigen::VectorXd tau(n_);
    for (int i = 0; i < n_; ++i) {
      Eigen::VectorXd qp = q, qm = q;
      qp(i) += h;
      qm(i) -= h;
      tau(i) = (potential(qp, g, extra_m, extra_com_tip) - potential(qm, g, extra_m, extra_com_tip)) / (2 * h);
    }
    return tau;
  }

  /// M = sum_j m_j Jv_j^T Jv_j + Jw_j^T I_j Jw_j, link CoM Jacobians by central differences.
  Eigen::MatrixXd mass_fd(const Eigen::VectorXd& q, double h = 1e-6) const {
    const std::size_t L = links_.size();
    std::vector<Eigen::MatrixXd> Jv(L, Eigen::MatrixXd::Zero(3, n_)), Jw(L, Eigen::MatrixXd::Zero(3, n_));
    for (int i = 0; i < n_; ++i) {
      Eigen::VectorXd qp = q, qm = q;
      qp(i) += h;
      qm(i) -= h;
      const auto Fp = frames(qp), Fm = frames(qm);
      for (std::size_t j = 0; j < L; ++j) {
        Jv[j].col(i) = (Fp[j] * links_[j].com - Fm[j] * links_[j].com) / (2 * h);
        Jw[j].col(i) = rot_log(Fp[j].linear() * Fm[j].linear().transpose()) / (2 * h);
      }
    }
    const auto F = frames(q);
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n_, n_);
    for (std::size_t j = 0; j < L; ++j) {
      const Eigen::Matrix3d I_root = F[j].linear() * links_[j].I_com * F[j].linear().transpose();
      M += links_[j].m * Jv[j].transpose() * Jv[j] + Jw[j].transpose() * I_root * Jw[j];
    }
    return M;
  }

 private:
  std::vector<Link> links_;
  int n_ = 0;
};

}  // namespace telemand::test
