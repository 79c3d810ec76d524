// Host side of the backend ABI: finds a backend plugin, dlopen()s it, checks its ABI version and
// wraps the C function table. Opening and creating are setup code (they allocate and throw
// PluginError with the file, the symbol and the versions involved); the device calls are thin
// inline wrappers that run in realtime context.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "telemand/plugins/backend_abi.h"

namespace telemand::plugins {

class PluginError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// File name of a backend: "sim_ode" -> "libtelemand_sim_ode.so".
std::string plugin_file_name(const std::string& backend_name);

/// Resolves a backend: a value containing '/' is taken as a path (it must exist); otherwise
/// libtelemand_<name>.so is looked up in search_dirs in order. Throws PluginError
/// "backend plugin 'x' not found; searched: /a, /b".
std::string resolve_plugin(const std::string& name_or_path, const std::vector<std::string>& search_dirs);

/// Default search path: the entries of $TELEMAND_PLUGIN_PATH (':'-separated), then
/// <executable>/../<libdir>/telemand/plugins (an install under any prefix), then the build tree's
/// plugin directory, then the configured install directory (both fixed at compile time).
std::vector<std::string> default_search_dirs();

/// A loaded and verified backend library (dlopen handle + its function table). Shared by every
/// Backend created from it; dlclose()s when the last owner goes.
class BackendLibrary {
 public:
  /// resolve_plugin + dlopen(RTLD_NOW | RTLD_LOCAL) + entry symbol + ABI version/size check (major
  /// version equal, table at least the ABI 1.0 size; functions of later minor versions a smaller
  /// table lacks are NULL in api()).
  static std::shared_ptr<BackendLibrary> open(const std::string& name_or_path,
                                              const std::vector<std::string>& search_dirs);
  ~BackendLibrary();
  BackendLibrary(const BackendLibrary&) = delete;
  BackendLibrary& operator=(const BackendLibrary&) = delete;

  const std::string& path() const noexcept { return path_; }
  /// The backend's own name (api->name), or the file stem when it gives none.
  const std::string& name() const noexcept { return name_; }
  const std::string& version() const noexcept { return version_; }
  const tm_backend_api& api() const noexcept { return *api_; }
  bool is_simulation() const noexcept { return api_->step != nullptr; }
  /// The backend's check of the options in `config` without creating it (ABI 1.2
  /// check_options; a backend without one has nothing to check). Returns its message, or ""
  /// when the options are valid. Setup code.
  std::string check_options(const tm_backend_config& config) const;

 private:
  BackendLibrary() = default;
  void* handle_ = nullptr;
  const tm_backend_api* api_ = nullptr;  // &table_
  tm_backend_api table_{};               // the plugin's table, functions beyond its size NULL
  std::string path_, name_, version_;
};

/// One created backend instance. Destroying it calls the backend's destroy().
class Backend {
 public:
  /// Calls api.create(config); throws PluginError "backend <name> failed to start: <message>".
  static std::unique_ptr<Backend> create(std::shared_ptr<const BackendLibrary> library,
                                         const tm_backend_config& config);
  /// BackendLibrary::open + create.
  static std::unique_ptr<Backend> load(const std::string& name_or_path, const std::vector<std::string>& search_dirs,
                                       const tm_backend_config& config);
  ~Backend();
  Backend(const Backend&) = delete;
  Backend& operator=(const Backend&) = delete;

  const BackendLibrary& library() const noexcept { return *library_; }
  /// The backend's (plugin's) name, e.g. "sim_ode".
  const std::string& name() const noexcept { return library_->name(); }
  /// The instance's name in the configuration (tm_backend_config.instance_name; the plugin's name
  /// when the configuration gave none).
  const std::string& instance() const noexcept { return instance_; }
  bool is_simulation() const noexcept { return api_->step != nullptr; }
  bool has_probe() const noexcept { return api_->read_probe != nullptr; }
  /// Non-realtime.
  bool has_device(std::uint32_t arm, tm_slot_kind kind) const noexcept {
    return api_->has_device != nullptr && api_->has_device(backend_, arm, kind) != 0;
  }

  // ---- realtime context: forwarded as is; a missing optional function gives TM_FAULT ----
  tm_status step(std::uint64_t now_ns, std::uint64_t dt_ns) noexcept {
    return api_->step ? api_->step(backend_, now_ns, dt_ns) : TM_FAULT;
  }
  tm_status read_arm(std::uint32_t arm, tm_arm_state& out) noexcept {
    return api_->read_arm ? api_->read_arm(backend_, arm, &out) : TM_FAULT;
  }
  tm_status write_arm(std::uint32_t arm, const tm_arm_command& command) noexcept {
    return api_->write_arm ? api_->write_arm(backend_, arm, &command) : TM_FAULT;
  }
  tm_status read_ft(std::uint32_t arm, tm_ft_sample& out) noexcept {
    return api_->read_ft ? api_->read_ft(backend_, arm, &out) : TM_FAULT;
  }
  tm_status read_hand(std::uint32_t arm, tm_hand_state& out) noexcept {
    return api_->read_hand ? api_->read_hand(backend_, arm, &out) : TM_FAULT;
  }
  tm_status write_hand(std::uint32_t arm, const tm_hand_command& command) noexcept {
    return api_->write_hand ? api_->write_hand(backend_, arm, &command) : TM_FAULT;
  }
  tm_status read_glove(std::uint32_t arm, tm_glove_state& out) noexcept {
    return api_->read_glove ? api_->read_glove(backend_, arm, &out) : TM_FAULT;
  }
  tm_status write_glove(std::uint32_t arm, const tm_glove_command& command) noexcept {
    return api_->write_glove ? api_->write_glove(backend_, arm, &command) : TM_FAULT;
  }
  tm_status read_probe(std::uint32_t arm, tm_sim_probe& out) noexcept {
    return api_->read_probe ? api_->read_probe(backend_, arm, &out) : TM_FAULT;
  }
  /// ABI 1.1; TM_FAULT when the backend has no tracker function.
  tm_status read_tracker(std::uint32_t arm, tm_tracker_state& out) noexcept {
    return api_->read_tracker ? api_->read_tracker(backend_, arm, &out) : TM_FAULT;
  }
  /// ABI 2.0: why the slot's last call faulted, into buf (always NUL-terminated); its length, 0 when
  /// the backend gives no reason.
  std::size_t fault_reason(std::uint32_t arm, tm_slot_kind kind, char* buf, std::size_t cap) noexcept {
    if (cap == 0) return 0;
    buf[0] = '\0';
    if (api_->fault_reason == nullptr) return 0;
    const std::size_t n = api_->fault_reason(backend_, arm, kind, buf, cap);
    buf[cap - 1] = '\0';
    return n < cap ? n : cap - 1;
  }
  /// ABI 2.0: the end-effector load for the arm's gravity compensation. TM_OK when the backend has
  /// no set_load (it keeps tm_arm_desc.load, which the host set from the same source).
  tm_status set_load(std::uint32_t arm, const tm_load& load) noexcept {
    return api_->set_load ? api_->set_load(backend_, arm, &load) : TM_OK;
  }
  bool has_set_load() const noexcept { return api_->set_load != nullptr; }

  // ---- ABI 2.1: device-clocked cycles ----
  /// Whether the arm device of `arm` sets its cycle's beat (clocks_cycle nonzero and wait_arm
  /// present). Non-realtime.
  bool clocks_cycle(std::uint32_t arm) const noexcept {
    return api_->clocks_cycle != nullptr && api_->wait_arm != nullptr && api_->clocks_cycle(backend_, arm) != 0;
  }
  /// The cycle's one bounded wait (backend_abi.h wait_arm): TM_OK with ready_ns set, TM_DEGRADED
  /// at the deadline, TM_FAULT when the device is stopped or has no wait_arm. Called outside the
  /// cycle's realtime section.
  tm_status wait_arm(std::uint32_t arm, std::uint64_t deadline_ns, std::uint64_t& ready_ns) noexcept {
    ready_ns = 0;
    return api_->wait_arm ? api_->wait_arm(backend_, arm, deadline_ns, &ready_ns) : TM_FAULT;
  }
  /// The exchange's counters; false when the backend gives none. Non-realtime.
  bool clock_stats(std::uint32_t arm, tm_clock_stats& out) const noexcept {
    out = tm_clock_stats{};
    return api_->clock_stats != nullptr && api_->clock_stats(backend_, arm, &out) == 0;
  }

  // ---- lifecycle (ABI 2.0), non-realtime: each throws PluginError with the backend's message ----
  /// After create, before the first realtime call. A backend without activate() is active at once.
  void activate();
  /// After the last realtime call; idempotent (the destructor calls it when activate() succeeded).
  void deactivate() noexcept;
  bool active() const noexcept { return active_; }
  /// The device of a slot back from its fault (libfranka's automaticErrorRecovery). Returns "" when
  /// recovered (or the backend has no recover(): the host's checks alone decide), else the reason.
  /// Blocking; the host's control thread.
  std::string recover(std::uint32_t arm, tm_slot_kind kind);
  bool has_recover() const noexcept { return api_->recover != nullptr; }
  /// Vendor, model, serial, firmware of a slot's device; false when the backend gives none.
  bool device_info(std::uint32_t arm, tm_slot_kind kind, tm_device_info& out) const noexcept;

 private:
  Backend() = default;
  std::shared_ptr<const BackendLibrary> library_;
  const tm_backend_api* api_ = nullptr;
  tm_backend* backend_ = nullptr;
  std::string instance_;
  bool active_ = false;
};

}  // namespace telemand::plugins
