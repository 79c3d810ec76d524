// The daemon's configuration (docs/config.md lists every key). load_config() validates all of it
// and throws ConfigError naming file, line, column and key.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "telemand/daemon/calibration.hpp"
#include "telemand/daemon/config_hands.hpp"
#include "telemand/daemon/device_checks.hpp"
#include "telemand/daemon/link_config.hpp"
#include "telemand/daemon/yaml_reader.hpp"
#include "telemand/plugins/backend_abi.h"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/control_mode.hpp"
#include "telemand/rt/controllers.hpp"
#include "telemand/rt/link_model.hpp"
#include "telemand/rt/periodic.hpp"
#include "telemand/shm/records.hpp"
#include "telemand/shm/role.hpp"

namespace telemand::daemon {

enum class ClockMode { kRealtime, kLockstep };
/// The deployment role (config key `role`): shm::Role, the type the segment and the link carry.
using shm::Role;

/// Which backend instance serves one slot of an arm (`arms.<arm>.slots`, docs/config.md).
struct SlotAssignment {
  std::string instance;  // the instance's name; "" with named: `none` (no device)
  bool named = false;    // named under arms.<arm>.slots (the device must exist); else the default
};

struct ArmConfig {
  bool present = false;
  std::string name;  // "operator_left", ...
  std::string side;  // "operator" | "avatar"
  rt::ArmModelSpec model;
  std::vector<double> q_initial_rad;
  std::vector<double> q_null_rad;
  std::vector<double> dtau_max_Nm_s;  // torque-rate limit per joint
  rt::FtCalibration ft;
  bool ft_from_urdf = true;  // no ft_calibration.mass_kg/com_m: load = links beyond ft_link
  rt::RtConfig rt;
  /// Index tm_slot_kind (arm, ft_sensor, hand, glove, tracker): the instance of each slot. A slot
  /// not named serves from the default instance (cfg.backend) when it has the device.
  std::array<SlotAssignment, TM_SLOT_COUNT> slots{};
};

/// One backend instance (ABI 2.0): `backends.<name>` or the one-instance form `backend:`.
struct BackendConfig {
  std::string name = "backend";      // instance name (backends.<name>; "backend" for the old form)
  std::string key_path = "backend";  // "backends.<name>" or "backend": where its keys are
  std::string plugin = "sim_ode";
  std::vector<std::string> search_path;  // extra plugin directories (absolute)
  std::string options_yaml;              // <key_path>.options as YAML text
  std::string source_text;               // the configuration file's text as read: the backend reads
                                         // its options from it at the user's lines (backend_abi.h)
  std::size_t position = 0;              // declaration order among the instances
  /// "<key_path>.options", the options' key path handed to the backend (options_key_path).
  std::string options_key_path() const { return key_path + ".options"; }
};

/// `requests:` the rate limit of telemandctl requests (docs/config.md; RequestLimiter).
struct RequestsConfig {
  double rate_per_s = 20.0;  // requests handled per second of the run clock, sustained
  std::uint32_t burst = 40;  // requests handled at once after a quiet time
};

/// `flight_recorder:` the last seconds of every ring kept in memory and written to an MCAP file
/// on a trigger (docs/recording.md "Flight recorder"; daemon/src/flight_recorder.cpp).
struct FlightRecorderConfig {
  bool enabled = false;                                // off by default: ~255 MB and a directory to provision
  double seconds = 30.0;                               // the window before a trigger, run clock (ring stamps)
  std::string directory = "/var/lib/telemand/flight";  // absolute (relative: against the config file)
  double disk_budget_mb = 1024.0;                      // the recorder's files together, MB (10^6 bytes)
  std::uint32_t overrun_burst = 10;                    // deadline misses of one arm within 1 s that trigger; 0: off
};

/// Command-line overrides applied on top of the file.
struct Overrides {
  std::optional<ClockMode> clock;
  std::optional<double> duration_s;
  std::optional<std::string> scenario_path;  // as given (relative to the current directory)
  std::optional<std::string> instance;
  std::optional<Role> role;
};

/// Hot reload (docs/config.md "Hot reload").
struct ReloadConfig {
  double ramp_s = 1.0;         // gains move to their new values over this time
  bool watch = true;           // inotify on the file's directory
  double debounce_ms = 500.0;  // quiet time after the writer closed or renamed the file before it is read
};

/// Link emulation inside one process (role both; tests and demonstrations): a seeded model of a
/// real link per direction between the operator and avatar arms (rt/link_model.hpp). The legacy
/// keys command_delay_ms / feedback_delay_ms set command.delay_ms / feedback.delay_ms.
struct EmulationConfig {
  std::uint64_t seed = 1;
  rt::LinkParams command;   // operator -> avatar (the paper's "motion-execution delay")
  rt::LinkParams feedback;  // avatar -> operator
};

/// Tracker mode's hand poses of one avatar hand (`tracker.<avatar arm>`), one value per channel.
struct TrackerHandPoses {
  std::vector<double> open_rad, closed_rad;  // empty: the arm has no hand
};

/// `mode:` and `tracker:` (docs/modes.md; daemon/src/config_mode.cpp).
struct ModeConfig {
  rt::ControlMode initial = rt::ControlMode::kExoFf;  // the mode the daemon starts in
  TrackerHandPoses left, right;                       // avatar_left, avatar_right
};

struct DaemonConfig {
  std::string file;  // absolute path of the config file
  std::string dir;   // its directory
  std::string instance = "default";
  ClockMode clock = ClockMode::kRealtime;
  Role role = Role::kBoth;
  double duration_s = 0.0;    // 0: until a signal (realtime) / one scenario length (lockstep, no loop)
  double speed_factor = 0.0;  // lockstep pacing: 0 as fast as possible
  std::uint64_t seed = 1;
  std::string scenario_path;  // absolute, or empty
  bool loop_scenario = true;
  std::uint64_t period_ns = 1'000'000;
  bool require_rt = false;
  bool lock_memory = true;
  double stall_timeout_s = 0.2;  // supervisor: an arm thread without a cycle this long is stalled
  rt::RtConfig sim_rt;           // the simulation thread in realtime mode
  /// The default backend instance (the old form's only one; `default_backend` of the new form, or
  /// its only instance). Serves every slot not named under arms.<arm>.slots.
  BackendConfig backend;
  /// The other instances of `backends:` (declaration order); every instance: backend_instances().
  std::vector<BackendConfig> other_backends;
  bool backends_form = false;  // the configuration uses `backends:` (else `backend:` or neither)
  std::array<ArmConfig, shm::kNumArms> arms;
  rt::OperatorParams operator_params;  // shared by both operator arms (limits/ft/null per arm added later)
  rt::AvatarParams avatar_params;
  double operator_null_stiffness = 0, operator_null_damping = 0;
  double avatar_null_stiffness = 0, avatar_null_damping = 0;
  EmulationConfig emulation;  // `emulation:`: link delays emulated in role both (docs/config.md)
  ReloadConfig reload;
  DeviceLimits devices;                  // `devices:`: the boundary checks of every device value (docs/safety.md)
  LinkConfig link;                       // split deployment (roles operator/avatar): the Cyclone DDS link, docs/link.md
  CalibrationConfig calibration;         // `calibration:`, docs/calibration.md
  HandsConfig hands;                     // `hands:`, docs/hands.md
  ModeConfig mode;                       // `mode:` and `tracker:`, docs/modes.md
  RequestsConfig requests;               // `requests:`, the request rate limit
  FlightRecorderConfig flight_recorder;  // `flight_recorder:`, docs/recording.md "Flight recorder"
  /// Every key read, with its effective value and position (hot reload diffs these; errors found
  /// after loading, e.g. array sizes against the model, cite the position).
  KeyTable keys;
  Overrides overrides;  // the command line's, re-applied by every reload

  /// "file:line:col: key" of a dotted key path (the file alone when the key was never read).
  std::string where(const std::string& key_path) const;
};

DaemonConfig load_config(const std::string& path, const Overrides& overrides = {});

/// The controller keys of the `operator:` and `avatar:` sections beyond the gains (limit avoidance, predictive model,
/// observer, force difference, safety stop) and `emulation:`. daemon/src/config_control.cpp; docs/config.md lists them.
/// `period_s`: the arm period (realtime.period_us), which turns observer.frequency_hz into the bin.
void read_operator_control(MapReader& r, rt::OperatorParams& p, double period_s);
/// observer.frequency_hz's default: the paper's "4th frequency (ca. 5.7 Hz)", bin 3 of 512 at 1 kHz.
inline constexpr double kObserverDefaultHz = 5.7;
void read_avatar_control(MapReader& r, rt::AvatarParams& p);
void read_emulation(MapReader r, EmulationConfig& e);
/// `passivity:` (docs/control.md "Passivity"), the same set for the operator and avatar arms.
rt::PassivityParams read_passivity(MapReader r);
/// One direction of `emulation` (`emulation.command`, `emulation.feedback`: delay_ms, jitter_ms,
/// loss, reorder, reorder_ms, duplicate, burst.{mean_ms, fraction, loss}, outliers.{probability,
/// min_ms, max_ms}); absent keys keep d's values. Throws ConfigError (file:line:col, key,
/// expected, found).
rt::LinkParams read_link_direction(MapReader r, const rt::LinkParams& d);
/// `mode:` and `tracker:` (after `hands:`: the poses are checked against the hand channels).
void read_mode_config(MapReader& root, const HandsConfig& hands, ModeConfig& out);
/// The same from text in memory; `path` names the file (relative paths resolve against its
/// directory; it need not exist). The fuzz target uses this.
DaemonConfig load_config_text(const std::string& text, const std::string& path, const Overrides& overrides = {});

/// Loads the arm model of one configured arm; a ModelError becomes a ConfigError citing the
/// config key at fault (urdf, root_link, base_link, tip_link or ft_link).
std::unique_ptr<rt::ArmModel> load_arm_model(const DaemonConfig& cfg, const ArmConfig& arm);
/// Checks the per-joint arrays of an arm against its model: q_initial, q_null and dtau_max_Nm_s
/// have one value per joint; q_initial and q_null lie within the joint limits. Throws ConfigError
/// citing the key's position in the file.
void check_arm_against_model(const DaemonConfig& cfg, const ArmConfig& arm, const rt::ArmModel& model);
/// Reads the scenario file (when one is set) as the simulation will: a ScenarioError (syntax, a
/// keyframe beyond the workspace bound, ...) becomes a ConfigError citing the `scenario` key (or
/// --scenario) followed by the scenario's own file:line:col: key.
void check_scenario(const DaemonConfig& cfg);
/// Opens the plugin of every backend instance and has it check its options (ABI check_options) as
/// create() will read them: a refusal is a ConfigError "file:line:col: backends.NAME.options.KEY:
/// expected ..., found ..." (backend.options.KEY in the one-instance form) at the user's position
/// (the backend reads the file's text). A plugin that cannot be loaded is a ConfigError citing
/// backends.NAME.plugin (backend.plugin).
void check_backend_options(const DaemonConfig& cfg);
/// The same for one instance (its options at "<key_path>.options").
void check_backend_instance_options(const DaemonConfig& cfg, const BackendConfig& instance);
/// Every backend instance, in declaration order (the default one among them).
std::vector<const BackendConfig*> backend_instances(const DaemonConfig& cfg);
/// The instance named `name`, or nullptr.
const BackendConfig* find_backend(const DaemonConfig& cfg, const std::string& name);
/// "arm", "ft_sensor", "hand", "glove", "tracker" (the keys of arms.<arm>.slots).
const char* slot_key(tm_slot_kind kind) noexcept;
/// True when the arm runs in this process (present and its side selected by the role).
bool arm_selected(const DaemonConfig& cfg, std::uint32_t arm_index);

/// Resolves a path relative to base_dir (absolute paths unchanged).
std::string resolve_path(const std::string& base_dir, const std::string& path);
/// Why `path` is not a readable regular file ("no such file", "not a regular file", or the
/// system's reason, e.g. "File name too long"); empty when it is one. Never throws on a path.
std::string regular_file_problem(const std::string& path);

const char* clock_name(ClockMode c) noexcept;
using shm::role_name;

}  // namespace telemand::daemon
