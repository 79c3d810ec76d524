// Helpers for the sim_ode tests: build tm_backend_config for a set of arms, load the plugin
// through the host loader, step it in lockstep.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "telemand/plugins/loader.hpp"
#include "telemand/rt/arm_model.hpp"

namespace telemand::test {

inline std::string source_path(const std::string& rel) { return std::string(TELEMAND_SOURCE_DIR) + "/" + rel; }

/// Start configurations found by IK for the shipped URDFs: palms facing down, fingers forward;
/// avatar palms at (0.40, +-0.25, -0.35) m, operator palms at (0.40, +-0.35, -0.25) m.
inline constexpr std::array<double, 7> kAvatarLeftQ{-0.393723, -1.57821, 1.18243, -2.6738, 0.449937, 3.23257, 0.727975};
inline constexpr std::array<double, 7> kAvatarRightQ{0.342791, -1.56106, -0.975429, -2.68018, 0.54778, 3.20261, 0.0457229};
inline constexpr std::array<double, 7> kOperatorLeftQ{-0.106297, -1.51873, 0.638059, -2.68728, 0.645755, 3.28216, 0.640708};
inline constexpr std::array<double, 7> kOperatorRightQ{0.119622, -1.53701, -0.431665, -2.71993, 0.307181, 3.28786, 0.148688};

struct ArmSpec {
  std::string name, side, urdf, root, base, tip, ft;
  std::vector<double> q;
  std::array<double, 3> hand_xyz{0, 0, 0}, hand_rpy{0, 0, 0};
};

inline ArmSpec panda_arm(const std::string& name) {
  const bool avatar = name.rfind("avatar", 0) == 0;
  const bool left = name.find("left") != std::string::npos;
  const std::string prefix = left ? "left_" : "right_";
  ArmSpec a;
  a.name = name;
  a.side = avatar ? "avatar" : "operator";
  a.urdf = source_path(avatar ? "config/urdf/avatar.urdf" : "config/urdf/operator_station.urdf");
  a.root = avatar ? "avatar_torso" : "operator_station";
  a.base = prefix + "panda_link0";
  a.tip = prefix + "palm";
  a.ft = prefix + "ft_sensor";
  const auto& q = avatar ? (left ? kAvatarLeftQ : kAvatarRightQ) : (left ? kOperatorLeftQ : kOperatorRightQ);
  a.q.assign(q.begin(), q.end());
  return a;
}

inline ArmSpec test_arm(const std::string& name, const std::string& side, std::vector<double> q,
                        const std::string& ft = "ft", const std::string& tip = "palm",
                        const std::string& urdf = "tests/plugins/data/test_arm.urdf") {
  ArmSpec a;
  a.name = name;
  a.side = side;
  a.urdf = source_path(urdf);
  a.root = "station";
  a.base = "base";
  a.tip = tip;
  a.ft = ft;
  a.q = std::move(q);
  return a;
}

/// Owns the strings and arrays a tm_backend_config points to.
class SimConfig {
 public:
  explicit SimConfig(std::vector<ArmSpec> arms, std::string options = "", std::string scenario = "",
                     std::uint64_t seed = 1, bool loop = true)
      : specs_(std::move(arms)), options_(std::move(options)), scenario_(std::move(scenario)) {
    for (const ArmSpec& s : specs_) {
      tm_arm_desc d{};
      d.name = s.name.c_str();
      d.side = s.side.c_str();
      d.urdf_path = s.urdf.c_str();
      d.root_link = s.root.c_str();
      d.base_link = s.base.c_str();
      d.tip_link = s.tip.c_str();
      d.ft_link = s.ft.c_str();
      for (int i = 0; i < 3; ++i) {
        d.hand_xyz[i] = s.hand_xyz[static_cast<std::size_t>(i)];
        d.hand_rpy[i] = s.hand_rpy[static_cast<std::size_t>(i)];
      }
      for (std::size_t i = 0; i < s.q.size(); ++i) d.q_initial_rad[i] = s.q[i];
      d.n_joints = static_cast<std::uint32_t>(s.q.size());
      descs_.push_back(d);
    }
    config_.struct_size = sizeof(tm_backend_config);
    config_.arm_count = static_cast<std::uint32_t>(descs_.size());
    config_.arms = descs_.data();
    config_.backend_yaml = options_.c_str();
    config_.config_dir = TELEMAND_SOURCE_DIR;
    config_.scenario_path = scenario_.empty() ? nullptr : scenario_.c_str();
    config_.loop_scenario = loop ? 1 : 0;
    config_.seed = seed;
  }
  SimConfig(const SimConfig&) = delete;
  SimConfig& operator=(const SimConfig&) = delete;

  const tm_backend_config& config() const { return config_; }
  const ArmSpec& spec(std::size_t i) const { return specs_[i]; }

  std::unique_ptr<plugins::Backend> load() const {
    return plugins::Backend::load("sim_ode", {TELEMAND_PLUGIN_DIR}, config_);
  }

  /// The arm model of arm i as the host would build it (independent of the simulation's bodies).
  std::unique_ptr<rt::ArmModel> model(std::size_t i) const {
    const ArmSpec& s = specs_[i];
    rt::ArmModelSpec m;
    m.urdf_path = s.urdf;
    m.root_link = s.root;
    m.base_link = s.base;
    m.tip_link = s.tip;
    m.ft_link = s.ft;
    m.hand_xyz = Eigen::Vector3d(s.hand_xyz[0], s.hand_xyz[1], s.hand_xyz[2]);
    m.hand_rpy = Eigen::Vector3d(s.hand_rpy[0], s.hand_rpy[1], s.hand_rpy[2]);
    return rt::ArmModel::load(m);
  }

 private:
  std::vector<ArmSpec> specs_;
  std::string options_, scenario_;
  std::vector<tm_arm_desc> descs_;
  tm_backend_config config_{};
};

/// Lockstep clock: 1 ms steps from t = 0.
class Lockstep {
 public:
  explicit Lockstep(plugins::Backend& b) : b_(b) {}
  tm_status step() {
    now_ns_ += 1'000'000;
    return b_.step(now_ns_, 1'000'000);
  }
  std::uint64_t now_ns() const { return now_ns_; }

 private:
  plugins::Backend& b_;
  std::uint64_t now_ns_ = 0;
};

inline rt::JointVec joint_vec(const double* v, int n) {
  rt::JointVec q(n);
  for (int i = 0; i < n; ++i) q(i) = v[i];
  return q;
}

inline tm_arm_command command(const rt::JointVec& tau) {
  tm_arm_command c{};
  c.n_joints = static_cast<std::uint32_t>(tau.size());
  for (int i = 0; i < tau.size(); ++i) c.tau_Nm[i] = tau(i);
  return c;
}

inline Eigen::Matrix<double, 6, 1> vec6(const double* v) {
  Eigen::Matrix<double, 6, 1> x;
  for (int i = 0; i < 6; ++i) x(i) = v[i];
  return x;
}

/// Avatar world without table and objects (for arms that are not placed above a table).
inline const char* kNoTable = "avatar_world: {table: {enabled: false}}\n";

/// Options with every sensor imperfection switched off.
inline const char* kIdealSensorOptions = R"(
ft_sensor: {noise_scale: 0, bias: false, resolution: [0, 0]}
arm: {tau_ext_noise_Nm: 0}
)";

}  // namespace telemand::test
