// The four arm tasks of the default configuration wired to the sim_ode backend and a fresh shm
// segment, exactly as the daemon's runtime wires them, but stepped by the test: lets a test run
// ArmTask::cycle() under an allocation guard or RealtimeSanitizer with the simulation step outside.
#pragma once

#include <unistd.h>

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "arm_task.hpp"
#include "telemand/daemon/config.hpp"
#include "telemand/plugins/loader.hpp"
#include "telemand/shm/segment.hpp"

namespace telemand::test {

struct ArmTasksFixture {
  daemon::DaemonConfig cfg;
  std::unique_ptr<shm::Segment> segment;
  std::array<std::unique_ptr<rt::ArmModel>, shm::kNumArms> models;
  std::vector<tm_arm_desc> descs;
  std::string scenario;
  std::unique_ptr<plugins::Backend> backend;
  std::vector<std::unique_ptr<daemon::ArmTask>> tasks;

  ArmTasksFixture(const std::string& source_dir, const std::string& plugin_dir, const std::string& tag) {
    cfg = daemon::load_config(source_dir + "/config/telemand.yaml");
    segment = std::make_unique<shm::Segment>(
        shm::Segment::create(tag + "_" + std::to_string(getpid()), shm::daemon_ring_specs(true)));
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      const auto& a = cfg.arms[i];
      models[i] = rt::ArmModel::load(a.model);
      tm_arm_desc d{};
      d.name = a.name.c_str();
      d.side = a.side.c_str();
      d.urdf_path = a.model.urdf_path.c_str();
      d.root_link = a.model.root_link.c_str();
      d.base_link = a.model.base_link.c_str();
      d.tip_link = a.model.tip_link.c_str();
      d.ft_link = a.model.ft_link.c_str();
      for (int k = 0; k < 3; ++k) {
        d.hand_xyz[k] = a.model.hand_xyz[k];
        d.hand_rpy[k] = a.model.hand_rpy[k];
      }
      for (std::size_t k = 0; k < a.q_initial_rad.size(); ++k) d.q_initial_rad[k] = a.q_initial_rad[k];
      d.n_joints = static_cast<std::uint32_t>(models[i]->n_joints());
      descs.push_back(d);
    }
    scenario = source_dir + "/config/scenarios/reach_press.yaml";
    tm_backend_config bc{};
    bc.struct_size = sizeof(bc);
    bc.arm_count = static_cast<std::uint32_t>(descs.size());
    bc.arms = descs.data();
    bc.backend_yaml = cfg.backend.options_yaml.c_str();
    bc.config_dir = cfg.dir.c_str();
    bc.scenario_path = scenario.c_str();
    bc.seed = 7;
    backend = plugins::Backend::load("sim_ode", {plugin_dir}, bc);

    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      daemon::ArmTask::Setup s;
      s.id = static_cast<shm::ArmId>(i);
      s.backend_index = i;
      s.backend = backend.get();
      s.model = models[i].get();
      auto t = std::make_unique<daemon::ArmTask>(s, *segment);
      const rt::ArmModel& m = *models[i];
      const auto vec = [&](const std::vector<double>& v) {
        rt::JointVec out(m.n_joints());
        for (int k = 0; k < m.n_joints(); ++k) out[k] = v[static_cast<std::size_t>(k)];
        return out;
      };
      rt::TorqueLimits lim{m.limits().tau_max_Nm, vec(cfg.arms[i].dtau_max_Nm_s)};
      rt::NullSpaceParams ns;
      ns.q_null_rad = vec(cfg.arms[i].q_null_rad);
      if (t->is_operator()) {
        rt::OperatorParams p = cfg.operator_params;
        p.limits = lim;
        p.null_space = ns;
        p.null_space.stiffness_Nm_rad = cfg.operator_null_stiffness;
        p.null_space.damping_Nms_rad = cfg.operator_null_damping;
        t->configure_operator(p);
      } else {
        rt::AvatarParams p = cfg.avatar_params;
        p.limits = lim;
        p.null_space = ns;
        p.null_space.stiffness_Nm_rad = cfg.avatar_null_stiffness;
        p.null_space.damping_Nms_rad = cfg.avatar_null_damping;
        t->configure_avatar(p);
      }
      t->reset(vec(cfg.arms[i].q_initial_rad));
      tasks.push_back(std::move(t));
    }
  }
};

}  // namespace telemand::test
