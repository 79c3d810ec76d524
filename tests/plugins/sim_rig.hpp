// A single arm in lockstep driven by a Cartesian spring-damper at the palm (tau = J^T F, elbow
// held in the null space), for the sim_ode scene and hand tests.
#pragma once

#include <cmath>
#include <memory>
#include <string>

#include "sim_test_util.hpp"

namespace telemand::test {

using Vec6 = Eigen::Matrix<double, 6, 1>;

inline Eigen::Vector3d rotation_error(const Eigen::Matrix3d& R_goal, const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R_goal * R.transpose());
  return aa.angle() * aa.axis();
}

/// One avatar arm in lockstep with a Cartesian spring-damper at the palm, elbow held in the null
/// space.
class Rig {
 public:
  Rig(const ArmSpec& spec, const std::string& options, std::uint64_t seed = 1) : cfg_({spec}, options, "", seed) {
    b_ = cfg_.load();
    model_ = cfg_.model(0);
    n_ = model_->n_joints();
    q0_ = joint_vec(spec.q.data(), n_);
    model_->fk(q0_, T0_);
    clock_ = std::make_unique<Lockstep>(*b_);
  }

  const Eigen::Isometry3d& T0() const { return T0_; }
  plugins::Backend& backend() { return *b_; }

  /// Reads the arm, commands F = K (p_goal - p) + D (v_goal - v) (+ orientation to the start
  /// orientation), with force_override replacing the force along the axes where it is finite;
  /// steps once. Returns the commanded wrench.
  Vec6 cycle(const Eigen::Vector3d& p_goal, const Eigen::Vector3d& v_goal, double K, double D,
             const Eigen::Vector3d& force_override = Eigen::Vector3d::Constant(NAN)) {
    b_->read_arm(0, state_);
    const rt::JointVec q = joint_vec(state_.q_rad, n_), dq = joint_vec(state_.dq_rad_s, n_);
    model_->fk(q, T_);
    rt::Jacobian J;
    model_->jacobian_root(q, J);
    V_ = J * dq;
    Vec6 F;
    F.head<3>() = K * (p_goal - T_.translation()) + D * (v_goal - V_.head<3>());
    for (int i = 0; i < 3; ++i) {
      if (std::isfinite(force_override(i))) F(i) = force_override(i) - 0.1 * D * V_(i);
    }
    F.tail<3>() = 40.0 * rotation_error(T0_.linear(), T_.linear()) - 3.0 * V_.tail<3>();
    const Eigen::MatrixXd Jd = J;
    const Eigen::MatrixXd N = Eigen::MatrixXd::Identity(n_, n_) - Jd.transpose() * (Jd * Jd.transpose()).inverse() * Jd;
    const Eigen::VectorXd tau = Jd.transpose() * F + N * (5.0 * (q0_ - q) - 1.0 * dq);
    b_->write_arm(0, command(rt::JointVec(tau)));
    clock_->step();
    b_->read_arm(0, state_);
    b_->read_probe(0, probe_);
    b_->read_ft(0, ft_);
    model_->fk(joint_vec(state_.q_rad, n_), T_);
    return F;
  }

  /// After cycle(): palm pose and velocity, state, probe, F/T sample of the step just made.
  const Eigen::Isometry3d& T() const { return T_; }
  const Vec6& V() const { return V_; }
  const tm_arm_state& state() const { return state_; }
  const tm_sim_probe& probe() const { return probe_; }
  const tm_ft_sample& ft() const { return ft_; }
  Eigen::Matrix3d R_root_sensor() const { return (T_ * model_->T_hand_sensor()).linear(); }

 private:
  SimConfig cfg_;
  std::unique_ptr<plugins::Backend> b_;
  std::unique_ptr<rt::ArmModel> model_;
  std::unique_ptr<Lockstep> clock_;
  int n_ = 0;
  rt::JointVec q0_;
  Eigen::Isometry3d T0_, T_ = Eigen::Isometry3d::Identity();
  Vec6 V_ = Vec6::Zero();
  tm_arm_state state_{};
  tm_sim_probe probe_{};
  tm_ft_sample ft_{};
};

}  // namespace telemand::test
