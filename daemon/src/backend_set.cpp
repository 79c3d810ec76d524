#include "backend_set.hpp"

#include "telemand/daemon/arm_setup.hpp"
#include "telemand/plugins/scenario_abi.hpp"

namespace telemand::daemon {

void create_backends(const DaemonConfig& cfg, const std::array<std::unique_ptr<rt::ArmModel>, shm::kNumArms>& models,
                     const rt::Scenario* scenario, const BackendSetOptions& options, BackendSet& out) {
  // Every instance sees every arm at the same index, with the slots assigned to it.
  std::vector<tm_arm_desc> base_descs;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (!models[i]) continue;
    tm_arm_desc d = arm_desc(cfg.arms[i], models[i]->n_joints());
    // The end-effector load the arm device compensates at start: the F/T calibration's (or the
    // URDF's beyond ft_link, resolved with the models); inertia unknown (zero).
    d.load.mass_kg = cfg.arms[i].ft.load_mass_kg;
    for (int k = 0; k < 3; ++k) d.load.com_ft_m[k] = cfg.arms[i].ft.load_com_sensor_m[k];
    out.index[i] = static_cast<std::uint32_t>(base_descs.size());
    base_descs.push_back(d);
  }
  const std::unique_ptr<plugins::ScenarioView> scenario_view =
      scenario != nullptr ? std::make_unique<plugins::ScenarioView>(*scenario) : nullptr;
  const std::vector<const BackendConfig*> instances = backend_instances(cfg);
  bool found_only = false;
  // Reserved up front: the configs point into these vectors' elements.
  out.key_paths.reserve(instances.size());
  out.descs.reserve(instances.size());
  for (const BackendConfig* b : instances) {
    if (!options.only.empty() && b->name != options.only) continue;
    found_only = true;
    std::vector<tm_arm_desc> descs = base_descs;
    std::uint32_t served = 0;
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      if (!models[i]) continue;
      tm_arm_desc& d = descs[out.index[i]];
      if (!options.only.empty()) {
        d.slots = TM_SLOT_ALL;
        served |= d.slots;
        continue;
      }
      for (std::size_t k = 0; k < TM_SLOT_COUNT; ++k) {
        const SlotAssignment& sa = cfg.arms[i].slots[k];
        const bool mine = sa.named ? sa.instance == b->name : b == &cfg.backend;
        if (mine) d.slots |= TM_SLOT_BIT(k);
        if (mine && sa.named) d.required_slots |= TM_SLOT_BIT(k);
      }
      served |= d.slots;
    }
    // An instance that serves no slot of any arm is not created (one configuration file may
    // declare the robot process's simulation beside the daemon's robot_udp instance).
    if (served == 0 && !base_descs.empty()) {
      if (options.log) options.log("info", "backend instance '" + b->name + "' serves no slot: not created");
      continue;
    }
    out.descs.push_back(std::move(descs));
    out.key_paths.push_back(b->options_key_path());
    tm_backend_config bc{};
    bc.struct_size = sizeof(bc);
    bc.arm_count = static_cast<std::uint32_t>(base_descs.size());
    bc.arms = out.descs.back().data();
    bc.backend_yaml = b->options_yaml.c_str();
    bc.config_dir = cfg.dir.c_str();
    bc.scenario_path = cfg.scenario_path.empty() ? nullptr : cfg.scenario_path.c_str();
    bc.loop_scenario = cfg.loop_scenario ? 1 : 0;
    bc.seed = cfg.seed;
    bc.scenario = scenario_view ? scenario_view->view() : nullptr;
    bc.options_source_text = b->source_text.empty() ? nullptr : b->source_text.c_str();
    bc.options_source_name = cfg.file.c_str();
    bc.options_key_path = out.key_paths.back().c_str();
    bc.instance_name = b->name.c_str();
    std::vector<std::string> dirs = b->search_path;
    for (const auto& d : plugins::default_search_dirs()) dirs.push_back(d);
    out.list.push_back(plugins::Backend::load(b->plugin, dirs, bc));
  }
  if (!options.only.empty() && !found_only) {
    std::string names;
    for (const BackendConfig* b : instances) names += (names.empty() ? "" : ", ") + b->name;
    throw ConfigError(cfg.file + ": backends: expected an instance named '" + options.only + "' (" + names +
                      "), found none");
  }
}

}  // namespace telemand::daemon
