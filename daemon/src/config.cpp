#include "telemand/daemon/config.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <tuple>

#include "telemand/config/scenario_file.hpp"
#include "telemand/plugins/loader.hpp"

namespace telemand::daemon {

namespace fs = std::filesystem;

std::string resolve_path(const std::string& base_dir, const std::string& path) {
  if (path.empty()) return path;
  fs::path p(path);
  if (p.is_absolute()) return p.lexically_normal().string();
  return (fs::path(base_dir) / p).lexically_normal().string();
}

std::string regular_file_problem(const std::string& path) {
  // The error_code overload: the throwing one raises filesystem_error for names the system
  // refuses (too long, bad component), which a config file may well contain.
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (st.type() == fs::file_type::not_found) return "no such file";
  if (ec) return ec.message();
  if (!fs::is_regular_file(st)) return "not a regular file";
  return "";
}

const char* clock_name(ClockMode c) noexcept {
  return c == ClockMode::kLockstep ? "lockstep" : "realtime";
}

std::string DaemonConfig::where(const std::string& key_path) const {
  const auto it = keys.find(key_path);
  return (it != keys.end() ? it->second.where : file + ":1:1") + ": " + key_path;
}

bool arm_selected(const DaemonConfig& cfg, std::uint32_t i) {
  const bool op = i == static_cast<std::uint32_t>(shm::ArmId::kOperatorLeft) ||
                  i == static_cast<std::uint32_t>(shm::ArmId::kOperatorRight);
  return i < shm::kNumArms && cfg.arms[i].present && (cfg.role == Role::kBoth || (cfg.role == Role::kOperator) == op);
}

namespace {

Eigen::Vector3d vec3(const std::vector<double>& v) {
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

rt::Matrix6 matrix6(MapReader& r, const std::string& key, const std::vector<double>& fallback_diag) {
  std::vector<double> v;
  r.allow(key);
  if (r.has(key)) {
    YAML::Node n = r.raw(key);
    const std::size_t size = n.IsSequence() ? n.size() : 0;
    if (size != 6 && size != 36) r.fail(key, "a list of 6 (diagonal) or 36 (row-major 6x6) numbers", describe(n));
    v = r.numbers(key, size);
  } else {
    v = fallback_diag;
  }
  rt::Matrix6 M = rt::Matrix6::Zero();
  if (v.size() == 6) {
    for (int i = 0; i < 6; ++i) M(i, i) = v[static_cast<std::size_t>(i)];
  } else {
    for (int i = 0; i < 36; ++i) M(i / 6, i % 6) = v[static_cast<std::size_t>(i)];
  }
  for (int i = 0; i < 6; ++i) {
    for (int j = i + 1; j < 6; ++j) {
      if (std::abs(M(i, j) - M(j, i)) > 1e-9 * std::max(1.0, std::abs(M(i, j)))) {
        std::ostringstream o;
        o << "an asymmetric one (row " << i << " column " << j << ": " << M(i, j) << ", row " << j << " column " << i
          << ": " << M(j, i) << ")";
        r.fail(key, "a symmetric matrix", o.str());
      }
    }
  }
  const Eigen::SelfAdjointEigenSolver<rt::Matrix6> eig(M);
  if (eig.eigenvalues().minCoeff() <= 0.0) {
    std::ostringstream o;
    o << "a matrix with smallest eigenvalue " << eig.eigenvalues().minCoeff();
    r.fail(key, "a positive-definite matrix", o.str());
  }
  return M;
}

rt::RtConfig read_rt(MapReader r, const rt::RtConfig& defaults) {
  rt::RtConfig c = defaults;
  c.priority = static_cast<int>(r.integer("priority", defaults.priority, 1, 99));
  c.cpu = static_cast<int>(r.integer("cpu", defaults.cpu, -1, 1023));
  c.phase_ns =
      static_cast<std::uint64_t>(r.number("phase_us", static_cast<double>(defaults.phase_ns) / 1e3, 0, 1e6) * 1e3);
  r.finish();
  return c;
}

void read_slots(MapReader r, ArmConfig& a, const std::vector<std::string>& instances);

void read_arm(MapReader r, ArmConfig& a, const std::string& config_dir, const DaemonConfig& cfg,
              std::uint64_t default_phase_ns) {
  a.present = true;
  std::vector<std::string> instances;
  for (const BackendConfig* b : backend_instances(cfg)) instances.push_back(b->name);
  read_slots(r.map("slots"), a, instances);
  const std::string expected_side = a.name.rfind("operator", 0) == 0 ? "operator" : "avatar";
  a.side = r.choice("side", {"operator", "avatar"}, expected_side);
  if (a.side != expected_side)
    r.fail("side", "\"" + expected_side + "\" for arm " + a.name, "\"" + printable(a.side) + "\"");
  a.model.urdf_path = resolve_path(config_dir, r.string("urdf"));
  if (const std::string why = regular_file_problem(a.model.urdf_path); !why.empty()) {
    r.fail("urdf", "an existing URDF file", "\"" + a.model.urdf_path + "\" (" + why + ")");
  }
  a.model.root_link = r.string("root_link");
  a.model.base_link = r.string("base_link");
  a.model.tip_link = r.string("tip_link");
  a.model.ft_link = r.string("ft_link", std::string());
  a.model.hand_xyz = vec3(r.numbers("hand_xyz", 3, std::vector<double>{0, 0, 0}, -10, 10));
  a.model.hand_rpy = vec3(r.numbers("hand_rpy", 3, std::vector<double>{0, 0, 0}, -10, 10));
  a.q_initial_rad = r.numbers("q_initial", 0, std::nullopt, -100, 100);
  if (a.q_initial_rad.size() > shm::kMaxJoints) {
    r.fail("q_initial", "at most " + std::to_string(shm::kMaxJoints) + " joint values",
           std::to_string(a.q_initial_rad.size()));
  }
  a.q_null_rad = r.numbers("q_null", 0, a.q_initial_rad, -100, 100);
  a.dtau_max_Nm_s = r.numbers("dtau_max_Nm_s", 0, std::vector<double>(a.q_initial_rad.size(), 1000.0), 1e-3, 1e6);
  if (r.has("ft_calibration")) {
    MapReader f = r.map("ft_calibration");
    a.ft.bias_force_N = vec3(f.numbers("bias_force_N", 3, std::vector<double>{0, 0, 0}, -1e4, 1e4));
    a.ft.bias_torque_Nm = vec3(f.numbers("bias_torque_Nm", 3, std::vector<double>{0, 0, 0}, -1e3, 1e3));
    // The load defaults to the URDF's inertia beyond ft_link unless both mass and centre are given.
    if (f.has("mass_kg") != f.has("com_m")) {
      f.fail(f.has("mass_kg") ? "com_m" : "mass_kg", "mass_kg and com_m together (or neither: load from the URDF)",
             "only one of them");
    }
    a.ft_from_urdf = !f.has("mass_kg");
    a.ft.load_mass_kg = f.number("mass_kg", 0.0, 0.0, 100.0);
    a.ft.load_com_sensor_m = vec3(f.numbers("com_m", 3, std::vector<double>{0, 0, 0}, -2, 2));
    f.finish();
  }
  rt::RtConfig rt_defaults;
  rt_defaults.period_ns = cfg.period_ns;
  rt_defaults.require_rt = cfg.require_rt;
  rt_defaults.lock_memory = cfg.lock_memory;
  rt_defaults.phase_ns = default_phase_ns;
  a.rt = read_rt(r.map("rt"), rt_defaults);
  r.finish();
}

}  // namespace

namespace {

DaemonConfig config_named(const std::string& path) {
  DaemonConfig cfg;
  std::error_code ec;
  cfg.file = fs::absolute(path, ec).lexically_normal().string();
  cfg.dir = fs::path(cfg.file).parent_path().string();
  return cfg;
}

bool valid_instance(const std::string& s) {
  if (s.empty() || s.size() > 48) return false;
  for (const char c : s) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-') return false;
  }
  return true;
}

// Which arms a role needs (docs/config.md "arms"): role both runs each side as a pair, so a side
// is configured whole (operator_<side> with avatar_<side>) or not at all, and at least one side is;
// roles operator and avatar run the arms of their side that are configured, at least one. Errors
// cite the `arms:` key (the top level when it is absent).
void check_arm_set(const DaemonConfig& cfg, const YAML::Node& root_node) {
  std::string where = location(cfg.file, root_node.Mark());
  for (auto it = root_node.begin(); it != root_node.end(); ++it) {
    if (it->first.IsScalar() && it->first.Scalar() == "arms") where = location(cfg.file, it->first.Mark());
  }
  const auto present = [&](shm::ArmId id) { return cfg.arms[static_cast<std::size_t>(id)].present; };
  const auto name = [](shm::ArmId id) { return std::string(shm::arm_name(id)); };
  const std::string role = std::string("role '") + role_name(cfg.role) + "'";
  if (cfg.role == Role::kBoth) {
    bool any = false;
    for (const auto& [op, av, side] : {std::tuple{shm::ArmId::kOperatorLeft, shm::ArmId::kAvatarLeft, "left"},
                                       std::tuple{shm::ArmId::kOperatorRight, shm::ArmId::kAvatarRight, "right"}}) {
      if (present(op) != present(av)) {
        const shm::ArmId missing = present(op) ? av : op;
        const shm::ArmId partner = present(op) ? op : av;
        throw ConfigError(where + ": arms." + name(missing) +
                          ": expected an arm (keys urdf, root_link, base_link, tip_link, q_initial) as the partner of "
                          "arms." +
                          name(partner) + " (" + role +
                          " runs each side as an operator/avatar pair; or "
                          "leave out both arms of the " +
                          side + " side), found nothing (arm missing)");
      }
      any = any || present(op);
    }
    if (!any) {
      throw ConfigError(where +
                        ": arms: expected at least one pair of arms (operator_left with avatar_left, "
                        "operator_right with avatar_right) for " +
                        role + ", found none");
    }
    return;
  }
  const bool op = cfg.role == Role::kOperator;
  const shm::ArmId left = op ? shm::ArmId::kOperatorLeft : shm::ArmId::kAvatarLeft;
  const shm::ArmId right = op ? shm::ArmId::kOperatorRight : shm::ArmId::kAvatarRight;
  if (!present(left) && !present(right)) {
    throw ConfigError(where + ": arms: expected " + name(left) + " or " + name(right) +
                      " (keys urdf, root_link, "
                      "base_link, tip_link, q_initial) because " +
                      role + " runs them, found neither (arm missing)");
  }
}

// A C identifier: letters, digits, '_', not starting with a digit (instance names appear in
// messages, key paths and the status record).
bool identifier(const std::string& s) {
  if (s.empty() || s.size() > 31 || std::isdigit(static_cast<unsigned char>(s[0]))) return false;
  for (const char c : s) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_') return false;
  }
  return true;
}

// One instance's keys (plugin, search_path, options) from the map `r` at its key path.
BackendConfig read_backend_instance(MapReader r, const std::string& name, const std::string& dir) {
  BackendConfig b;
  b.name = name;
  b.key_path = r.path();
  b.plugin = r.string("plugin", std::string("sim_ode"));
  for (const auto& p : r.strings("search_path", std::vector<std::string>{}))
    b.search_path.push_back(resolve_path(dir, p));
  YAML::Node options = r.raw("options");
  if (options.IsDefined() && !options.IsNull()) {
    if (!options.IsMap()) r.fail("options", "a map of backend options", describe(options));
    YAML::Emitter e;
    e << options;
    b.options_yaml = e.c_str();
  }
  r.finish();
  return b;
}

// `backend:` (one instance named "backend") or `backends:` + `default_backend` (docs/config.md
// "Backends").
void read_backends(MapReader& root, DaemonConfig& cfg) {
  root.allow("backends");
  root.allow("default_backend");
  if (root.has("backend") && root.has("backends")) {
    root.fail("backends", "either backend (one instance) or backends (named instances), not both",
              "both (backend: is also given at " + root.location_of("backend") + ")");
  }
  if (!root.has("backends")) {
    if (root.has("default_backend"))
      root.fail("default_backend", "default_backend only together with backends", "it without backends");
    cfg.backend = read_backend_instance(root.map("backend"), "backend", cfg.dir);
    return;
  }
  cfg.backends_form = true;
  MapReader all = root.map("backends");
  const std::vector<std::string> names = all.keys();
  if (names.empty())
    root.fail("backends", "a map of backend instances (name: {plugin: ..., options: ...})", root.found("backends"));
  std::vector<BackendConfig> instances;
  for (const auto& name : names) {
    if (!identifier(name)) {
      all.fail(name, "an instance name of 1 to 31 letters, digits and _ (not starting with a digit)",
               "\"" + printable(name) + "\"");
    }
    instances.push_back(read_backend_instance(all.map(name), name, cfg.dir));
    instances.back().position = instances.size() - 1;
  }
  all.finish();
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  std::string def;
  if (root.has("default_backend")) {
    def = root.string("default_backend");
    if (std::find(names.begin(), names.end(), def) == names.end())
      root.fail("default_backend", "one of the instances under backends (" + list + ")", "\"" + printable(def) + "\"");
  } else if (names.size() == 1) {
    def = names.front();
  } else {
    root.fail("default_backend",
              "the instance serving every slot not named under arms.<arm>.slots (one of " + list +
                  "; needed with several instances)",
              "nothing (required key missing)");
  }
  for (auto& b : instances) {
    if (b.name == def) {
      cfg.backend = std::move(b);
    } else {
      cfg.other_backends.push_back(std::move(b));
    }
  }
}

// arms.<arm>.slots: slot key -> instance name or `none`.
void read_slots(MapReader r, ArmConfig& a, const std::vector<std::string>& instances) {
  std::string list;
  for (const auto& n : instances) list += (list.empty() ? "" : ", ") + n;
  for (std::size_t k = 0; k < TM_SLOT_COUNT; ++k) {
    const auto kind = static_cast<tm_slot_kind>(k);
    const char* key = slot_key(kind);
    if (!r.has(key)) {
      r.allow(key);
      continue;
    }
    const std::string v = r.string(key);
    if (v == "none") {
      if (kind == TM_SLOT_ARM) r.fail(key, "a backend instance (" + list + "): every arm has an arm device", "none");
      a.slots[k] = SlotAssignment{"", true};
      continue;
    }
    if (std::find(instances.begin(), instances.end(), v) == instances.end())
      r.fail(key, "a backend instance (" + list + ") or none", "\"" + printable(v) + "\"");
    a.slots[k] = SlotAssignment{v, true};
  }
  r.finish();
}

DaemonConfig load_from_node(DaemonConfig cfg, const YAML::Node& root_node, const Overrides& ov) {
  std::error_code ec;
  if (root_node.IsNull()) {
    throw ConfigError(location(cfg.file, root_node.Mark()) +
                      ": (top level): expected a map of configuration keys, found an empty document");
  }
  MapReader root(cfg.file, root_node, "", &cfg.keys);
  bool budget_set = false;  // devices.call_budget_ms given (lockstep checks it only then)

  cfg.instance = root.string("instance", std::string("default"));
  if (!valid_instance(cfg.instance)) {
    root.fail("instance", "1 to 48 characters from A-Z a-z 0-9 _ -", "\"" + printable(cfg.instance) + "\"");
  }
  cfg.clock = root.choice("clock", {"realtime", "lockstep"}, std::string("realtime")) == "lockstep"
                  ? ClockMode::kLockstep
                  : ClockMode::kRealtime;
  const std::string role = root.choice("role", {"both", "operator", "avatar"}, std::string("both"));
  cfg.role = role == "operator" ? Role::kOperator : role == "avatar" ? Role::kAvatar : Role::kBoth;
  {
    MapReader l = root.map("link");
    cfg.link = parse_link_config(l, cfg.dir);
  }
  cfg.duration_s = root.number("duration_s", 0.0, 0.0, 1e7);
  cfg.speed_factor = root.number("speed_factor", 0.0, 0.0, 1e4);
  cfg.seed = static_cast<std::uint64_t>(root.integer("seed", 1, 0));
  const std::string scenario = root.string("scenario", std::string());
  cfg.scenario_path = resolve_path(cfg.dir, scenario);
  if (const std::string why = scenario.empty() ? "" : regular_file_problem(cfg.scenario_path); !why.empty()) {
    root.fail("scenario", "an existing scenario file", "\"" + cfg.scenario_path + "\" (" + why + ")");
  }
  cfg.loop_scenario = root.boolean("loop_scenario", true);

  {
    MapReader r = root.map("realtime");
    cfg.period_ns = static_cast<std::uint64_t>(r.number("period_us", 1000.0, 100.0, 100000.0) * 1e3);
    cfg.require_rt = r.boolean("require_rt", false);
    cfg.lock_memory = r.boolean("lock_memory", true);
    cfg.stall_timeout_s = r.number("stall_timeout_s", 0.2, 0.005, 10.0);
    rt::RtConfig sim_defaults;
    sim_defaults.priority = 85;
    sim_defaults.period_ns = cfg.period_ns;
    sim_defaults.require_rt = cfg.require_rt;
    sim_defaults.lock_memory = cfg.lock_memory;
    cfg.sim_rt = read_rt(r.map("sim"), sim_defaults);
    r.finish();
  }
  read_backends(root, cfg);
  {
    MapReader r = root.map("requests");
    cfg.requests.rate_per_s = r.number("rate_per_s", 20.0, 0.1, 10000.0);
    cfg.requests.burst = static_cast<std::uint32_t>(r.integer("burst", 40, 1, 10000));
    r.finish();
  }
  {
    MapReader r = root.map("flight_recorder");
    FlightRecorderConfig& f = cfg.flight_recorder;
    f.enabled = r.boolean("enabled", false);
    f.seconds = r.number("seconds", 30.0, 0.1, 600.0);
    const std::string dir = r.string("directory", std::string("/var/lib/telemand/flight"));
    if (dir.empty()) r.fail("directory", "a directory path", "an empty string");
    f.directory = resolve_path(cfg.dir, dir);
    f.disk_budget_mb = r.number("disk_budget_mb", 1024.0, 1.0, 1e7);
    f.overrun_burst = static_cast<std::uint32_t>(r.integer("overrun_burst", 10, 0, 1000000));
    r.finish();
  }
  {
    MapReader r = root.map("operator");
    auto& p = cfg.operator_params;
    p.feedback_gain = r.number("feedback_gain", 2.0, 0.0, 10.0);
    p.feedback_timeout_s = r.number("feedback_timeout_ms", 100.0, 1.0, 10000.0) * 1e-3;
    p.feedback_fade_s = r.number("feedback_fade_s", 0.3, 0.0, 10.0);
    p.hold_damping_Nms_rad = r.number("hold_damping_Nms_rad", 8.0, 0.0, 1000.0);
    cfg.operator_null_stiffness = r.number("null_stiffness_Nm_rad", 2.0, 0.0, 1000.0);
    cfg.operator_null_damping = r.number("null_damping_Nms_rad", 0.5, 0.0, 1000.0);
    read_operator_control(r, p, static_cast<double>(cfg.period_ns) * 1e-9);
    r.finish();
  }
  {
    MapReader r = root.map("avatar");
    auto& p = cfg.avatar_params;
    p.stiffness = matrix6(r, "stiffness", {1500, 1500, 1500, 60, 60, 60});
    p.damping = matrix6(r, "damping", {90, 90, 90, 4, 4, 4});
    p.velocity_feedforward = r.number("velocity_feedforward", 1.0, 0.0, 1.0);
    p.command_timeout_s = r.number("command_timeout_ms", 100.0, 1.0, 10000.0) * 1e-3;
    p.init_duration_s = r.number("init_duration_s", 3.0, 0.0, 60.0);
    cfg.avatar_null_stiffness = r.number("null_stiffness_Nm_rad", 5.0, 0.0, 1000.0);
    cfg.avatar_null_damping = r.number("null_damping_Nms_rad", 1.0, 0.0, 1000.0);
    read_avatar_control(r, p);
    r.finish();
  }
  read_emulation(root.map("emulation"), cfg.emulation);
  cfg.operator_params.passivity = cfg.avatar_params.passivity = read_passivity(root.map("passivity"));
  {
    MapReader r = root.map("reload");
    cfg.reload.ramp_s = r.number("ramp_s", 1.0, 0.0, 60.0);
    cfg.reload.watch = r.boolean("watch", true);
    cfg.reload.debounce_ms = r.number("debounce_ms", 500.0, 0.0, 10000.0);
    r.finish();
  }
  {
    MapReader r = root.map("devices");
    DeviceLimits& d = cfg.devices;
    d.stale_timeout_s = r.number("stale_timeout_s", d.stale_timeout_s, 0.002, 1.0);
    d.degraded_timeout_s = r.number("degraded_timeout_s", d.degraded_timeout_s, 0.001, 60.0);
    d.joint_margin_rad = r.number("joint_margin_rad", d.joint_margin_rad, 0.0, 1.0);
    d.velocity_factor = r.number("velocity_factor", d.velocity_factor, 1.0, 100.0);
    d.torque_factor = r.number("torque_factor", d.torque_factor, 1.0, 100.0);
    d.force_max_N = r.number("force_max_N", d.force_max_N, 1.0, 1e5);
    d.torque_max_Nm = r.number("torque_max_Nm", d.torque_max_Nm, 0.1, 1e4);
    d.fault_recover_s = r.number("fault_recover_s", d.fault_recover_s, 0.0, 3600.0);
    // The call budget is wall-clock time: a lockstep run (deterministic by design) checks it only
    // when the configuration sets it; under the realtime clock the default applies.
    budget_set = r.has("call_budget_ms");
    d.call_budget_ms = r.number("call_budget_ms", d.call_budget_ms, 0.1, 10000.0);
    const std::string policy = r.choice("fault_policy", {"arm", "side", "all"}, std::string("arm"));
    d.fault_policy = policy == "side" ? FaultPolicy::kSide : policy == "all" ? FaultPolicy::kAll : FaultPolicy::kArm;
    d.recover_timeout_s = r.number("recover_timeout_s", d.recover_timeout_s, 0.1, 600.0);
    d.clock_watchdog_ms = r.number("clock_watchdog_ms", d.clock_watchdog_ms, 2.0, 1000.0);
    r.finish();
  }
  {
    MapReader arms = root.map("arms");
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      ArmConfig& a = cfg.arms[i];
      a.name = shm::arm_name(static_cast<shm::ArmId>(i));
      // Stagger the four arm threads inside the period (equal-priority threads waking together on
      // one core run one after another): 200, 400, 600, 800 µs after the simulation step.
      const std::uint64_t phase = cfg.period_ns * (i + 1) / (shm::kNumArms + 1);
      arms.allow(a.name);  // known (for "did you mean") even when absent
      if (arms.has(a.name)) read_arm(arms.map(a.name), a, cfg.dir, cfg, phase);
    }
    arms.finish();
  }
  cfg.calibration = read_calibration_config(root);
  cfg.hands = read_hands_config(root);
  read_mode_config(root, cfg.hands, cfg.mode);
  root.finish();

  cfg.overrides = ov;
  if (ov.clock) cfg.clock = *ov.clock;
  if (cfg.clock == ClockMode::kLockstep && !budget_set) cfg.devices.call_budget_ms = 0.0;  // no wall-clock check
  if (ov.duration_s) cfg.duration_s = *ov.duration_s;
  if (ov.scenario_path) {
    cfg.scenario_path = fs::absolute(*ov.scenario_path, ec).lexically_normal().string();
    cfg.overrides.scenario_path = cfg.scenario_path;
    if (const std::string why = regular_file_problem(cfg.scenario_path); !why.empty()) {
      throw ConfigError("--scenario " + *ov.scenario_path + ": " + why);
    }
  }
  if (ov.instance) cfg.instance = *ov.instance;
  if (ov.role) cfg.role = *ov.role;

  check_arm_set(cfg, root_node);
  return cfg;
}

}  // namespace

DaemonConfig load_config(const std::string& path, const Overrides& ov) {
  DaemonConfig cfg = config_named(path);
  return load_config_text(read_config_file(cfg.file), path, ov);
}

DaemonConfig load_config_text(const std::string& text, const std::string& path, const Overrides& ov) {
  DaemonConfig cfg = config_named(path);
  const YAML::Node root = load_yaml_text(text, cfg.file);
  cfg = load_from_node(std::move(cfg), root, ov);
  cfg.backend.source_text = text;
  for (auto& b : cfg.other_backends) b.source_text = text;
  return cfg;
}

std::unique_ptr<rt::ArmModel> load_arm_model(const DaemonConfig& cfg, const ArmConfig& a) {
  try {
    return rt::ArmModel::load(a.model);
  } catch (const rt::UrdfValueError& e) {
    throw ConfigError(cfg.where("arms." + a.name + ".urdf") +
                      ": expected a URDF whose values urdfdom reads and whose inertials are physical (docs/config.md "
                      "\"URDF inertials\"), found: " +
                      e.what());
  } catch (const rt::ModelError& e) {
    // Cite the key the model names first: "tip_link 'x' not found" -> arms.<arm>.tip_link.
    const std::string msg = e.what();
    std::string key = "urdf";
    std::size_t first = std::string::npos;
    for (const char* k : {"root_link", "base_link", "tip_link", "ft_link"}) {
      const std::size_t at = msg.find(std::string(k) + " '");
      if (at < first) {
        first = at;
        key = k;
      }
    }
    if (key == "ft_link" && !cfg.keys.count("arms." + a.name + ".ft_link")) key = "tip_link";
    throw ConfigError(cfg.where("arms." + a.name + "." + key) +
                      ": expected an arm chain the URDF defines, found: " + msg);
  }
}

void check_scenario(const DaemonConfig& cfg) {
  if (cfg.scenario_path.empty()) return;
  try {
    (void)config::load_scenario(cfg.scenario_path);
  } catch (const config::ScenarioError& e) {
    // Named like every other configuration error: the key (or option) that chose the file.
    throw ConfigError((cfg.overrides.scenario_path ? std::string("--scenario") : cfg.where("scenario")) +
                      ": expected a scenario file the simulation can run (docs/scenarios.md), found: " + e.what());
  }
}

void check_backend_instance_options(const DaemonConfig& cfg, const BackendConfig& b) {
  std::vector<std::string> dirs = b.search_path;
  for (const auto& d : plugins::default_search_dirs()) dirs.push_back(d);
  std::shared_ptr<plugins::BackendLibrary> library;
  try {
    library = plugins::BackendLibrary::open(b.plugin, dirs);
  } catch (const plugins::PluginError& e) {
    // Named like every other configuration error: the key that chose the plugin.
    throw ConfigError(cfg.where(b.key_path + ".plugin") + ": expected a loadable backend plugin, found: " + e.what());
  }
  const std::string key_path = b.options_key_path();
  tm_backend_config bc{};
  bc.struct_size = sizeof(bc);
  bc.backend_yaml = b.options_yaml.c_str();
  bc.config_dir = cfg.dir.c_str();
  bc.loop_scenario = cfg.loop_scenario ? 1 : 0;
  bc.seed = cfg.seed;
  bc.options_source_text = b.source_text.empty() ? nullptr : b.source_text.c_str();
  bc.options_source_name = cfg.file.c_str();
  bc.options_key_path = key_path.c_str();
  bc.instance_name = b.name.c_str();
  std::string why = library->check_options(bc);
  if (why.empty()) return;
  // A backend that does not cite the file: the options key stands for its position.
  if (why.rfind(cfg.file + ":", 0) != 0) why = cfg.where(key_path) + ": " + why;
  throw ConfigError(why);
}

void check_backend_options(const DaemonConfig& cfg) {
  for (const BackendConfig* b : backend_instances(cfg)) check_backend_instance_options(cfg, *b);
}

std::vector<const BackendConfig*> backend_instances(const DaemonConfig& cfg) {
  std::vector<const BackendConfig*> out;
  out.push_back(&cfg.backend);
  for (const auto& b : cfg.other_backends) out.push_back(&b);
  std::sort(out.begin(), out.end(),  // positions are distinct
            [](const BackendConfig* x, const BackendConfig* y) { return x->position < y->position; });
  return out;
}

const BackendConfig* find_backend(const DaemonConfig& cfg, const std::string& name) {
  for (const BackendConfig* b : backend_instances(cfg)) {
    if (b->name == name) return b;
  }
  return nullptr;
}

const char* slot_key(tm_slot_kind kind) noexcept {
  switch (kind) {
    case TM_SLOT_ARM:
      return "arm";
    case TM_SLOT_FT_SENSOR:
      return "ft_sensor";
    case TM_SLOT_HAND:
      return "hand";
    case TM_SLOT_GLOVE:
      return "glove";
    case TM_SLOT_TRACKER:
      return "tracker";
  }
  return "?";
}

void check_arm_against_model(const DaemonConfig& cfg, const ArmConfig& a, const rt::ArmModel& m) {
  const int n = m.n_joints();
  const auto chain = "the chain " + a.model.root_link + " -> " + a.model.tip_link + " of " + a.model.urdf_path +
                     " has " + std::to_string(n) + " moving joints";
  auto check_size = [&](const std::vector<double>& v, const char* key) {
    if (static_cast<int>(v.size()) != n) {
      throw ConfigError(cfg.where("arms." + a.name + "." + key) + ": expected " + std::to_string(n) + " values (" +
                        chain + "), found " + std::to_string(v.size()));
    }
  };
  check_size(a.q_initial_rad, "q_initial");
  check_size(a.q_null_rad, "q_null");
  check_size(a.dtau_max_Nm_s, "dtau_max_Nm_s");
  auto check_limits = [&](const std::vector<double>& q, const char* key) {
    const rt::JointLimits& lim = m.limits();
    for (int i = 0; i < n; ++i) {
      const double v = q[static_cast<std::size_t>(i)];
      if (v < lim.q_min_rad[i] - 1e-9 || v > lim.q_max_rad[i] + 1e-9) {
        std::ostringstream o;
        o << "a joint position within the limits [" << lim.q_min_rad[i] << ", " << lim.q_max_rad[i]
          << "] rad of joint '" << m.joint_names()[static_cast<std::size_t>(i)] << "'";
        std::ostringstream f;
        f << v;
        throw ConfigError(cfg.where("arms." + a.name + "." + key) + "[" + std::to_string(i) + "]: expected " + o.str() +
                          ", found " + f.str());
      }
    }
  };
  check_limits(a.q_initial_rad, "q_initial");
  check_limits(a.q_null_rad, "q_null");
}

}  // namespace telemand::daemon
