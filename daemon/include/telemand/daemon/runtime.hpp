// The daemon's run: builds models, shared memory, backend and arm tasks from a DaemonConfig, runs
// them on the realtime or the lockstep clock, stops them safely and reports. Setup throws
// (ConfigError, ModelError, ShmError, PluginError, ScenarioError); the run itself does not.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "telemand/daemon/calibration.hpp"
#include "telemand/daemon/config.hpp"
#include "telemand/daemon/reload.hpp"

namespace telemand::shm {
class Segment;
}

namespace telemand::daemon {

class FlightRecorder;

/// Log sink (stderr by default); level "info", "warning", "error".
using LogFn = void (*)(const char* level, const std::string& message);
void log_stderr(const char* level, const std::string& message);

/// What the supervision loop sees each time it runs (realtime: every 10 ms; lockstep: every 100
/// simulated ms), for the service notifier (service.hpp). Non-realtime.
struct Supervision {
  std::uint64_t now_ns = 0;  // CLOCK_MONOTONIC
  ClockMode clock = ClockMode::kRealtime;
  double sim_time_s = 0.0;     // the run's clock since start
  double wall_time_s = 0.0;    // CLOCK_MONOTONIC since start
  std::uint32_t arm_mask = 0;  // bit i: arm i runs in this process
  std::array<shm::ArmState, shm::kNumArms> state{};
  std::array<std::uint64_t, shm::kNumArms> cycles{};  // cycles each arm thread completed
};
using SupervisionHook = std::function<void(const Supervision&)>;

class Runtime {
 public:
  explicit Runtime(DaemonConfig config, LogFn log = &log_stderr);
  ~Runtime();
  Runtime(const Runtime&) = delete;
  Runtime& operator=(const Runtime&) = delete;

  /// Runs until `stop` becomes true or the configured duration has passed, then brings every arm
  /// to its safe hold and stops. Returns the exit code: 0 ok, 1 runtime fault.
  int run(const std::atomic<bool>& stop);
  /// Called by run()'s supervision loop, on the thread that called run(); set before run().
  void set_supervision_hook(SupervisionHook hook);
  /// After run(): an arm thread did not end at shutdown (stuck in a device call). The process must
  /// then end without destroying the runtime (the thread is still inside the backend): _Exit.
  bool threads_abandoned() const noexcept;
  /// Realtime clock: how long run() waits at the end for the arm threads to finish their cycle
  /// (default 5 s; the daemon passes --stop-timeout). A thread still in a device call then is
  /// abandoned (threads_abandoned()).
  void set_stop_timeout(double seconds) noexcept;

  /// Hot reload now, on the calling thread (never an arm thread): reads and validates the file and
  /// hands an accepted set to every arm at its next cycle (docs/config.md "Hot reload"). File
  /// changes and `telemandctl reload` / SIGHUP requests take the same path on the reload thread
  /// while run() runs.
  ReloadOutcome reload(const std::string& trigger);
  /// Per arm: generation of the parameter set in use, sets taken, sets refused (checksum).
  struct ParamStats {
    std::uint64_t generation = 0, taken = 0, refused = 0;
  };
  ParamStats param_stats(std::uint32_t arm) const noexcept;

  /// Lockstep only, for tests: advances n periods (no safe-hold sequence).
  void step_lockstep(std::uint64_t n);
  /// What the run loops do between chunks, for tests driving step_lockstep(): handles pending
  /// requests and advances running F/T calibrations.
  void service();
  /// The latest F/T calibration run of an arm (nullptr: the arm cannot be calibrated here).
  const FtCalibrationReport* calibration_report(shm::ArmId arm) const;
  /// Simulated (lockstep) or wall (realtime) time since start, s.
  double elapsed_s() const noexcept;

  /// The report as JSON (docs/report.md).
  std::string report_json() const;
  const DaemonConfig& config() const noexcept;
  const shm::Segment& segment() const noexcept;
  /// The flight recorder (flight_recorder.enabled), or nullptr.
  const FlightRecorder* flight_recorder() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Validates a configuration completely without starting anything: the file, the models, the
/// scenario and the backend plugin (found, loadable, matching ABI). Throws on the first error.
void check_config(const DaemonConfig& config);

}  // namespace telemand::daemon
