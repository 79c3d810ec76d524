// The four arm cycles of the default configuration (config/telemand.yaml) wired to the sim_ode
// backend and a fresh shm segment, exactly as the daemon's runtime wires them, but stepped by the
// test: lets a test run ArmCycle::cycle() under an allocation guard with the simulation step outside
// (the RealtimeSanitizer build sets the same arms up without the configuration parser:
// tests/rtsan/rtsan_arms.hpp).
// With a fault list the simulation is wrapped by fault_inject: the fault paths run in the cycles.
#pragma once

#include <unistd.h>

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "telemand/daemon/arm_cycle.hpp"
#include "telemand/daemon/arm_setup.hpp"
#include "telemand/daemon/config.hpp"
#include "telemand/plugins/loader.hpp"
#include "telemand/shm/segment.hpp"

namespace telemand::test {

struct ArmTasksFixture {
  daemon::DaemonConfig cfg;
  std::unique_ptr<shm::Segment> segment;
  std::array<std::unique_ptr<rt::ArmModel>, shm::kNumArms> models;
  std::array<std::unique_ptr<rt::ArmModel>, 2> predict_models;
  std::vector<tm_arm_desc> descs;
  std::string scenario;
  std::unique_ptr<plugins::Backend> backend;
  daemon::FaultBoard board;  // devices.fault_policy: the tests set board.policy before the cycles
  std::vector<std::unique_ptr<daemon::ArmCycle>> tasks;
  std::string options;  // the backend's options as handed to it

  /// backend: a plugin of plugin_dir; faults: when not empty, the backend is wrapped by
  /// fault_inject with this YAML list of faults (docs/safety.md "Fault injection"); emulation: the
  /// link emulation between the arms (config `emulation`; default none); passivity:
  /// `passivity.enabled`.
  ArmTasksFixture(const std::string& source_dir, const std::string& plugin_dir, const std::string& tag,
                  const std::string& faults = "", const daemon::EmulationConfig& emulation = {},
                  bool passivity = false) {
    cfg = daemon::load_config(source_dir + "/config/telemand.yaml");
    cfg.emulation = emulation;
    cfg.operator_params.passivity.enabled = cfg.avatar_params.passivity.enabled = passivity;
    // The test steps the cycles in its own (lockstep) time: no wall-clock call budget, as under
    // clock: lockstep (a preempted device call on a loaded machine is not a device fault here).
    cfg.devices.call_budget_ms = 0.0;
    segment = std::make_unique<shm::Segment>(
        shm::Segment::create(tag + "_" + std::to_string(getpid()), shm::daemon_ring_specs(true)));
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      auto& a = cfg.arms[i];
      models[i] = rt::ArmModel::load(a.model);
      if (a.ft_from_urdf)
        rt::tool_load_from_urdf(a.model.urdf_path, a.model.ft_link.empty() ? a.model.tip_link : a.model.ft_link, a.ft);
      descs.push_back(daemon::arm_desc(a, models[i]->n_joints()));
    }
    scenario = source_dir + "/config/scenarios/reach_press.yaml";
    tm_backend_config bc{};
    bc.struct_size = sizeof(bc);
    bc.arm_count = static_cast<std::uint32_t>(descs.size());
    bc.arms = descs.data();
    if (!faults.empty()) {
      YAML::Node opt(YAML::NodeType::Map);
      opt["inner"] = plugin_dir + "/libtelemand_sim_ode.so";
      opt["inner_options"] =
          cfg.backend.options_yaml.empty() ? YAML::Node(YAML::NodeType::Map) : YAML::Load(cfg.backend.options_yaml);
      opt["faults"] = YAML::Load(faults);
      YAML::Emitter e;
      e << opt;
      options = e.c_str();
    } else {
      options = cfg.backend.options_yaml;
    }
    bc.backend_yaml = options.c_str();
    bc.config_dir = cfg.dir.c_str();
    bc.scenario_path = scenario.c_str();
    bc.seed = 7;
    backend = plugins::Backend::load(faults.empty() ? "sim_ode" : "fault_inject", {plugin_dir}, bc);

    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      daemon::ArmSetup s;
      s.id = static_cast<shm::ArmId>(i);
      s.serve_all(backend.get(), i);
      s.model = models[i].get();
      s.fault_board = &board;
      s.command_link = cfg.emulation.command;
      s.feedback_link = cfg.emulation.feedback;
      s.link_seed = cfg.emulation.seed;
      // Operator arms run the predictive model on an avatar model instance of their own.
      if (i < 2) {
        predict_models[i] = rt::ArmModel::load(cfg.arms[i + 2].model);
        s.avatar_model = predict_models[i].get();
      }
      auto t = std::make_unique<daemon::ArmCycle>(s, *segment);
      daemon::configure_arm_cycle(*t, cfg, cfg.arms[i], *models[i]);
      tasks.push_back(std::move(t));
    }
  }
};

}  // namespace telemand::test
