// The daemon's run: builds models, shared memory, backend and arm tasks from a DaemonConfig, runs
// them on the realtime or the lockstep clock, stops them safely and reports. Setup throws
// (ConfigError, ModelError, ShmError, PluginError, ScenarioError); the run itself does not.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "telemand/daemon/config.hpp"

namespace telemand::shm {
class Segment;
}

namespace telemand::daemon {

/// Log sink (stderr by default); level "info", "warning", "error".
using LogFn = void (*)(const char* level, const std::string& message);
void log_stderr(const char* level, const std::string& message);

class Runtime {
 public:
  explicit Runtime(DaemonConfig config, LogFn log = &log_stderr);
  ~Runtime();
  Runtime(const Runtime&) = delete;
  Runtime& operator=(const Runtime&) = delete;

  /// Runs until `stop` becomes true or the configured duration has passed, then brings every arm
  /// to its safe hold and stops. Returns the exit code: 0 ok, 1 runtime fault.
  int run(const std::atomic<bool>& stop);

  /// Lockstep only, for tests: advances n periods (no safe-hold sequence).
  void step_lockstep(std::uint64_t n);
  /// Simulated (lockstep) or wall (realtime) time since start, s.
  double elapsed_s() const noexcept;

  /// The report as JSON (docs/report.md).
  std::string report_json() const;
  const DaemonConfig& config() const noexcept;
  const shm::Segment& segment() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Validates a configuration completely without starting anything: the file, the models, the
/// scenario and the backend plugin (found, loadable, matching ABI). Throws on the first error.
void check_config(const DaemonConfig& config);

}  // namespace telemand::daemon
