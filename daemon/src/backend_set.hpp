// The backend instances of a configuration (ABI 2.0, docs/config.md "Backends"): each arm's
// tm_arm_desc, the slots assigned to each instance, the scenario view and one tm_backend_config
// per instance, then the plugin loaded and created. Used by the daemon's Runtime (build step 4)
// and by the robot process telemand-robot (tools/robot), which creates the simulation instance of
// the daemon's configuration.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "telemand/daemon/config.hpp"
#include "telemand/plugins/backend_abi.h"
#include "telemand/plugins/loader.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/scenario.hpp"
#include "telemand/shm/records.hpp"

namespace telemand::daemon {

/// Every created instance, in declaration order; deactivated, then destroyed, in reverse order.
struct BackendSet {
  std::vector<std::unique_ptr<plugins::Backend>> list;
  std::vector<std::vector<tm_arm_desc>> descs;  // each instance's arm descriptions (valid until destroy)
  std::vector<std::string> key_paths;           // each instance's options key path (valid until destroy)
  /// Index of arm i (shm::ArmId order) in every instance's arm list; kNotServed when the arm has no model.
  static constexpr std::uint32_t kNotServed = 0xFFFFFFFFu;
  std::array<std::uint32_t, shm::kNumArms> index{};
  BackendSet() { index.fill(kNotServed); }
  BackendSet(const BackendSet&) = delete;
  BackendSet& operator=(const BackendSet&) = delete;
  void deactivate() noexcept {
    for (auto it = list.rbegin(); it != list.rend(); ++it) (*it)->deactivate();
  }
  ~BackendSet() {
    deactivate();
    while (!list.empty()) list.pop_back();
  }
  plugins::Backend* named(const std::string& instance) const {
    for (const auto& b : list) {
      if (b->instance() == instance) return b.get();
    }
    return nullptr;
  }
};

struct BackendSetOptions {
  /// Empty: every instance of the configuration that serves a slot of an arm (an instance serving
  /// none is not created; logged). Else only this instance, serving every slot of every arm with a
  /// model (the robot's simulation), whatever the configuration assigns it.
  std::string only;
  std::function<void(const char* level, const std::string& text)> log;
};

/// Creates the instances into `out` (models[i] null: arm i not run). Throws ConfigError /
/// plugins::PluginError with the configuration's or the plugin's message.
void create_backends(const DaemonConfig& cfg, const std::array<std::unique_ptr<rt::ArmModel>, shm::kNumArms>& models,
                     const rt::Scenario* scenario, const BackendSetOptions& options, BackendSet& out);

}  // namespace telemand::daemon
