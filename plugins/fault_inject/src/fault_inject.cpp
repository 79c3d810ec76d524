// fault_inject: a backend that wraps another backend (by default the simulation; any backend: step
// is forwarded only when the inner one has it) and corrupts the values of chosen device slots in
// chosen time windows — TM_FAULT, TM_DEGRADED, NaN, an out-of-range value, stale data, a call that
// blocks, a slow call, a wrong size (docs/safety.md "Fault injection"). Everything else is
// forwarded unchanged, the ABI 2.0 lifecycle too (activate, deactivate, recover, device_info,
// fault_reason, set_load) and ABI 2.1's device clocking (clocks_cycle, wait_arm, clock_stats); fault_reason names the
// injected fault while one is active, and recover() ends the injected faults of that slot early. Faults come from the
// options and from the scenario's device_fault events (tm_scenario_event type 2). Its options (backend.options):
//
//   inner: sim_ode            # the wrapped backend (name or path), default sim_ode
//   inner_options: {...}      # that backend's options
//   faults:
//     - {arm: avatar_left, slot: arm, kind: nan, field: q, index: 3, start_s: 4.0, duration_s: 1.0}
//
// Run time is the time of the latest step() since the first (lockstep time, or the realtime
// clock's deadlines; the host steps fault_inject as a simulation even when the inner backend is
// hardware). A stall blocks the read call for duration_s of wall-clock time (0: for ever), once
// per window; slow makes every read call of the window take `value` ms of wall-clock time.
#include <time.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <iterator>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "telemand/config/yaml_reader.hpp"
#include "telemand/plugins/backend_abi.h"
#include "telemand/plugins/loader.hpp"
#include "telemand/shm/clock.hpp"

namespace {

using telemand::plugins::Backend;

enum class Kind { kFault, kDegraded, kNan, kValue, kStale, kStall, kWrongSize, kSlow };

const char* kind_name(Kind k) noexcept {
  switch (k) {
    case Kind::kFault:
      return "fault";
    case Kind::kDegraded:
      return "degraded";
    case Kind::kNan:
      return "nan";
    case Kind::kValue:
      return "value";
    case Kind::kStale:
      return "stale";
    case Kind::kStall:
      return "stall";
    case Kind::kWrongSize:
      return "wrong_size";
    case Kind::kSlow:
      return "slow";
  }
  return "fault";
}

const char* slot_label(tm_slot_kind k) noexcept {
  switch (k) {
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
    default:
      return "slot";
  }
}

void sleep_until_ns(std::uint64_t until) noexcept {
  while (telemand::shm::monotonic_ns() < until) {
    const timespec ts{0, 1'000'000};
    nanosleep(&ts, nullptr);
  }
}

struct Fault {
  std::uint32_t arm = 0;
  tm_slot_kind slot = TM_SLOT_ARM;
  Kind kind = Kind::kFault;
  std::string field;  // setup only
  int field_id = 0;   // index into the slot's field table
  std::uint32_t index = 0;
  double value = 0.0;
  std::uint64_t start_ns = 0, end_ns = std::numeric_limits<std::uint64_t>::max();
  double duration_s = 0.0;
  // Realtime state (one arm thread reads each slot).
  bool stalled = false;  // this window's stall is done
  bool frozen = false;   // stale: the copy below holds
  tm_arm_state arm_copy{};
  tm_ft_sample ft_copy{};
  tm_hand_state hand_copy{};
  tm_glove_state glove_copy{};
  tm_tracker_state tracker_copy{};
};

constexpr const char* kArmFields[] = {"q", "dq", "tau_measured", "tau_ext", "F_ext", "stamp"};
constexpr const char* kFtFields[] = {"F", "seq"};
constexpr const char* kHandFields[] = {"q", "current"};
constexpr const char* kGloveFields[] = {"q"};
constexpr const char* kTrackerFields[] = {"p", "quat"};

template <std::size_t N>
int field_id(telemand::config::MapReader& m, const char* const (&names)[N], const char* fallback) {
  const std::vector<std::string> choices(std::begin(names), std::end(names));
  const std::string f = m.choice("field", choices, std::string(fallback));
  return static_cast<int>(std::find(choices.begin(), choices.end(), f) - choices.begin());
}

/// Stale data: the window's first reading, repeated for as long as the window is open.
template <class State>
void freeze(Fault& f, State& out, State& copy) noexcept {
  if (!f.frozen) copy = out;
  f.frozen = true;
  out = copy;
}

class FaultInject {
 public:
  explicit FaultInject(const tm_backend_config& config) {
    // Errors are the reader's ConfigError: "file:line:col: key.path: expected ..., found ...".
    const telemand::config::OptionsNode source = read_options(config);
    telemand::config::MapReader opt(source.file, source.node, source.path);
    for (const char* k : {"inner", "inner_options", "faults"}) opt.allow(k);
    opt.finish();
    const std::string inner = opt.string("inner", std::string("sim_ode"));
    if (inner == "fault_inject") opt.fail("inner", "another backend", "\"fault_inject\" (itself)");
    std::string inner_yaml;
    if (const YAML::Node n = opt.raw("inner_options"); n.IsDefined()) {
      YAML::Emitter e;
      e << n;
      inner_yaml = e.c_str();
    }
    std::vector<telemand::config::MapReader> faults = opt.maps("faults");
    for (telemand::config::MapReader& f : faults) faults_.push_back(parse_fault(f, config));
    add_scenario_faults(config);
    ended_ = std::make_unique<std::atomic<bool>[]>(faults_.size());
    tm_backend_config inner_config = config;
    inner_config.backend_yaml = inner_yaml.c_str();
    // The inner backend reads its options where they are in the same source (when they came from
    // it; else from the text alone).
    const std::string inner_key = source.in_source ? source.path + ".inner_options" : "";
    if (source.in_source) {
      inner_config.options_key_path = inner_key.c_str();
    } else if (has_source(config)) {
      inner_config.options_source_text = nullptr;
      inner_config.options_source_name = nullptr;
      inner_config.options_key_path = nullptr;
    }
    std::vector<std::string> dirs = telemand::plugins::default_search_dirs();
    inner_ = Backend::load(inner, dirs, inner_config);
  }

  // ---- ABI 2.0 lifecycle, forwarded ----
  void activate() { inner_->activate(); }
  void deactivate() noexcept { inner_->deactivate(); }
  /// Ends the injected faults of the slot that are active now (they stay ended), then the inner
  /// backend's recover.
  std::string recover(std::uint32_t arm, tm_slot_kind kind) {
    const std::uint64_t t = run_time();
    for (std::size_t i = 0; i < faults_.size(); ++i) {
      const Fault& f = faults_[i];
      if (f.arm == arm && f.slot == kind && t >= f.start_ns) ended_[i].store(true, std::memory_order_relaxed);
    }
    return inner_->recover(arm, kind);
  }
  bool device_info(std::uint32_t arm, tm_slot_kind kind, tm_device_info& out) const noexcept {
    return inner_->device_info(arm, kind, out);
  }
  /// While an injected fault of the slot is active, its own text; else the inner backend's.
  std::size_t fault_reason(std::uint32_t arm, tm_slot_kind kind, char* buf, std::size_t cap) noexcept {
    const std::uint64_t t = run_time();
    for (std::size_t i = 0; i < faults_.size(); ++i) {
      const Fault& f = faults_[i];
      if (f.arm != arm || f.slot != kind || ended_[i].load(std::memory_order_relaxed) || t < f.start_ns ||
          t >= f.end_ns) {
        continue;
      }
      const int n = std::snprintf(buf, cap, "fault_inject: %s injected in %s since %.3f s", kind_name(f.kind),
                                  slot_label(f.slot), static_cast<double>(f.start_ns) * 1e-9);
      return n < 0 ? 0 : std::min(static_cast<std::size_t>(n), cap - 1);
    }
    return inner_->fault_reason(arm, kind, buf, cap);
  }
  tm_status set_load(std::uint32_t arm, const tm_load& load) noexcept { return inner_->set_load(arm, load); }
  // ABI 2.1: a device-clocked inner backend keeps clocking its arms through the wrapper.
  bool clocks_cycle(std::uint32_t arm) const noexcept { return inner_->clocks_cycle(arm); }
  tm_status wait_arm(std::uint32_t arm, std::uint64_t deadline_ns, std::uint64_t& ready_ns) noexcept {
    return inner_->wait_arm(arm, deadline_ns, ready_ns);
  }
  bool clock_stats(std::uint32_t arm, tm_clock_stats& out) const noexcept { return inner_->clock_stats(arm, out); }

  int has_device(std::uint32_t arm, tm_slot_kind kind) const noexcept { return inner_->has_device(arm, kind) ? 1 : 0; }

  tm_status step(std::uint64_t now_ns, std::uint64_t dt_ns) noexcept {
    // The run starts one period before the first step's target time.
    if (!started_.load(std::memory_order_relaxed)) {
      t0_ns_.store(now_ns > dt_ns ? now_ns - dt_ns : 0, std::memory_order_relaxed);
      // Release: pairs with the acquire load in run_time(), which then sees t0.
      started_.store(true, std::memory_order_release);
    }
    now_ns_.store(now_ns, std::memory_order_relaxed);
    return inner_->is_simulation() ? inner_->step(now_ns, dt_ns) : TM_OK;
  }

  tm_status read_arm(std::uint32_t arm, tm_arm_state& out) noexcept {
    tm_status st = inner_->read_arm(arm, out);
    for (Fault& f : faults_) {
      if (f.arm != arm || f.slot != TM_SLOT_ARM) continue;
      if (!active(f)) continue;
      st = apply_status(f, st);
      if (f.kind == Kind::kStale) {
        freeze(f, out, f.arm_copy);
      } else if (f.kind == Kind::kWrongSize) {
        out.n_joints = f.value != 0.0 ? static_cast<std::uint32_t>(f.value) : out.n_joints + 1;
      } else if (f.kind == Kind::kNan || f.kind == Kind::kValue) {
        const double v = f.kind == Kind::kNan ? std::nan("") : f.value;
        const std::uint32_t k = f.index;
        switch (f.field_id) {
          case 0:
            if (k < TM_MAX_JOINTS) out.q_rad[k] = v;
            break;
          case 1:
            if (k < TM_MAX_JOINTS) out.dq_rad_s[k] = v;
            break;
          case 2:
            if (k < TM_MAX_JOINTS) out.tau_measured_Nm[k] = v;
            break;
          case 3:
            if (k < TM_MAX_JOINTS) out.tau_ext_Nm[k] = v;
            break;
          case 4:
            if (k < 6) out.F_ext_root[k] = v;
            break;
          case 5:
            out.stamp_ns = static_cast<std::uint64_t>(std::max(0.0, v));
            break;
          default:
            break;
        }
      }
    }
    return st;
  }

  tm_status read_ft(std::uint32_t arm, tm_ft_sample& out) noexcept {
    tm_status st = inner_->read_ft(arm, out);
    for (Fault& f : faults_) {
      if (f.arm != arm || f.slot != TM_SLOT_FT_SENSOR || !active(f)) continue;
      st = apply_status(f, st);
      if (f.kind == Kind::kStale) {
        freeze(f, out, f.ft_copy);
      } else if (f.kind == Kind::kNan || f.kind == Kind::kValue) {
        const double v = f.kind == Kind::kNan ? std::nan("") : f.value;
        if (f.field_id == 0 && f.index < 6) out.F_sensor[f.index] = v;
        if (f.field_id == 1) out.seq = static_cast<std::uint64_t>(std::max(0.0, v));
      }
    }
    return st;
  }

  tm_status read_hand(std::uint32_t arm, tm_hand_state& out) noexcept {
    tm_status st = inner_->read_hand(arm, out);
    for (Fault& f : faults_) {
      if (f.arm != arm || f.slot != TM_SLOT_HAND || !active(f)) continue;
      st = apply_status(f, st);
      if (f.kind == Kind::kStale) {
        freeze(f, out, f.hand_copy);
      } else if (f.kind == Kind::kWrongSize) {
        out.n_channels = f.value != 0.0 ? static_cast<std::uint32_t>(f.value) : out.n_channels + 1;
      } else if ((f.kind == Kind::kNan || f.kind == Kind::kValue) && f.index < TM_MAX_HAND_CHANNELS) {
        const double v = f.kind == Kind::kNan ? std::nan("") : f.value;
        (f.field_id == 0 ? out.q_rad : out.current_mA)[f.index] = v;
      }
    }
    return st;
  }

  tm_status read_glove(std::uint32_t arm, tm_glove_state& out) noexcept {
    tm_status st = inner_->read_glove(arm, out);
    for (Fault& f : faults_) {
      if (f.arm != arm || f.slot != TM_SLOT_GLOVE || !active(f)) continue;
      st = apply_status(f, st);
      if (f.kind == Kind::kStale) {
        freeze(f, out, f.glove_copy);
      } else if ((f.kind == Kind::kNan || f.kind == Kind::kValue) && f.index < TM_GLOVE_JOINTS) {
        out.q_rad[f.index] = f.kind == Kind::kNan ? std::nan("") : f.value;
      }
    }
    return st;
  }

  tm_status read_tracker(std::uint32_t arm, tm_tracker_state& out) noexcept {
    tm_status st = inner_->read_tracker(arm, out);
    for (Fault& f : faults_) {
      if (f.arm != arm || f.slot != TM_SLOT_TRACKER || !active(f)) continue;
      st = apply_status(f, st);
      if (f.kind == Kind::kStale) {
        freeze(f, out, f.tracker_copy);
      } else if (f.kind == Kind::kNan || f.kind == Kind::kValue) {
        const double v = f.kind == Kind::kNan ? std::nan("") : f.value;
        if (f.field_id == 0 && f.index < 3) out.p_common_hand[f.index] = v;
        if (f.field_id == 1 && f.index < 4) out.quat_common_hand[f.index] = v;
      }
    }
    return st;
  }

  tm_status write_arm(std::uint32_t arm, const tm_arm_command& c) noexcept { return inner_->write_arm(arm, c); }
  tm_status write_hand(std::uint32_t arm, const tm_hand_command& c) noexcept { return inner_->write_hand(arm, c); }
  tm_status write_glove(std::uint32_t arm, const tm_glove_command& c) noexcept { return inner_->write_glove(arm, c); }
  tm_status read_probe(std::uint32_t arm, tm_sim_probe& out) noexcept {
    return inner_->has_probe() ? inner_->read_probe(arm, out) : TM_FAULT;
  }
  bool has_probe() const noexcept { return inner_->has_probe(); }

 private:
  // ABI 1.2: the options' source (the configuration file's text, name and key path) is given.
  static bool has_source(const tm_backend_config& config) {
    return config.struct_size >= sizeof(tm_backend_config) && config.options_source_text != nullptr &&
           config.options_source_name != nullptr && config.options_key_path != nullptr;
  }

  static constexpr const char* kOwnText = "fault_inject options";  // the file name of backend_yaml

  // The options node through the strict reader (telemand/config/yaml_reader.hpp): from the
  // options' source when given and it holds what backend_yaml holds, else from backend_yaml (no
  // options: a null node, read as an empty map).
  static telemand::config::OptionsNode read_options(const tm_backend_config& config) {
    const bool source = has_source(config);
    return telemand::config::read_options_node(
        source ? config.options_source_text : nullptr, source ? config.options_source_name : nullptr,
        source ? config.options_key_path : nullptr, config.backend_yaml, kOwnText);
  }

  static Fault parse_fault(telemand::config::MapReader& n, const tm_backend_config& config) {
    for (const char* k : {"arm", "slot", "kind", "field", "index", "value", "start_s", "duration_s"}) n.allow(k);
    n.finish();
    Fault f;
    const std::string arm = n.string("arm", std::string());
    bool found = false;
    for (std::uint32_t a = 0; a < config.arm_count; ++a) {
      if (arm == config.arms[a].name) {
        f.arm = a;
        found = true;
      }
    }
    if (!found) n.fail("arm", "an arm this process runs", n.found("arm"));
    const std::string slot = n.choice("slot", {"arm", "ft_sensor", "hand", "glove", "tracker"}, std::string("arm"));
    const std::string kind =
        n.choice("kind", {"fault", "degraded", "nan", "value", "stale", "stall", "wrong_size", "slow"});
    if (slot == "arm") {
      f.slot = TM_SLOT_ARM;
      f.field_id = field_id(n, kArmFields, "q");
    } else if (slot == "ft_sensor") {
      f.slot = TM_SLOT_FT_SENSOR;
      f.field_id = field_id(n, kFtFields, "F");
    } else if (slot == "hand") {
      f.slot = TM_SLOT_HAND;
      f.field_id = field_id(n, kHandFields, "q");
    } else if (slot == "glove") {
      f.slot = TM_SLOT_GLOVE;
      f.field_id = field_id(n, kGloveFields, "q");
    } else {
      f.slot = TM_SLOT_TRACKER;
      f.field_id = field_id(n, kTrackerFields, "p");
    }
    f.kind = kind == "fault"      ? Kind::kFault
             : kind == "degraded" ? Kind::kDegraded
             : kind == "nan"      ? Kind::kNan
             : kind == "value"    ? Kind::kValue
             : kind == "stale"    ? Kind::kStale
             : kind == "stall"    ? Kind::kStall
             : kind == "slow"     ? Kind::kSlow
                                  : Kind::kWrongSize;
    if (f.kind == Kind::kWrongSize && f.slot != TM_SLOT_ARM && f.slot != TM_SLOT_HAND) {
      n.fail("kind", "wrong_size only for slot arm or hand (the records with a size field)",
             "wrong_size for slot " + slot);
    }
    f.index = static_cast<std::uint32_t>(n.integer("index", 0L, 0L, 4294967295L));
    f.value = n.number("value", 0.0);
    // Windows within [0, 1e6) s.
    const double start = n.number("start_s", 0.0, 0.0, 1e6);
    if (start >= 1e6) n.fail("start_s", "a finite number in [0, 1e6) s", n.found("start_s"));
    f.duration_s = n.number("duration_s", 0.0, 0.0, 1e6);
    if (f.duration_s >= 1e6) n.fail("duration_s", "a finite number in [0, 1e6) s", n.found("duration_s"));
    f.start_ns = static_cast<std::uint64_t>(start * 1e9);
    // A stall's duration is the time it blocks; its window is the first call at or after start_s.
    if (f.kind != Kind::kStall && f.duration_s > 0.0)
      f.end_ns = f.start_ns + static_cast<std::uint64_t>(f.duration_s * 1e9);
    return f;
  }

  std::uint64_t run_time() const noexcept {
    if (!started_.load(std::memory_order_acquire)) return 0;
    const std::uint64_t t0 = t0_ns_.load(std::memory_order_relaxed);
    const std::uint64_t now = now_ns_.load(std::memory_order_relaxed);
    return now >= t0 ? now - t0 : 0;
  }

  bool active(Fault& f) noexcept {
    const std::uint64_t t = run_time();
    const bool in = t >= f.start_ns && t < f.end_ns &&
                    !ended_[static_cast<std::size_t>(&f - faults_.data())].load(std::memory_order_relaxed);
    if (!in) f.frozen = false;
    if (in && f.kind == Kind::kSlow && f.value > 0.0) {
      sleep_until_ns(telemand::shm::monotonic_ns() + static_cast<std::uint64_t>(f.value * 1e6));
    }
    if (in && f.kind == Kind::kStall && !f.stalled) {
      f.stalled = true;
      // The device call that never returns (duration 0) or returns late.
      const std::uint64_t until = f.duration_s > 0.0
                                      ? telemand::shm::monotonic_ns() + static_cast<std::uint64_t>(f.duration_s * 1e9)
                                      : std::numeric_limits<std::uint64_t>::max();
      sleep_until_ns(until);
    }
    return in;
  }

  static tm_status apply_status(const Fault& f, tm_status st) noexcept {
    if (f.kind == Kind::kFault) return TM_FAULT;
    if (f.kind == Kind::kDegraded && st == TM_OK) return TM_DEGRADED;
    return st;
  }

  /// The scenario's device_fault events (tm_scenario_event type 2, docs/scenarios.md) as faults of
  /// the field the kind corrupts first (arm q[0], ft F[0], ...).
  void add_scenario_faults(const tm_backend_config& config) {
    if (config.struct_size < sizeof(tm_backend_config) || config.scenario == nullptr) return;
    const tm_scenario& sc = *config.scenario;
    for (std::uint32_t e = 0; e < sc.event_count; ++e) {
      const tm_scenario_event& ev = sc.events[e];
      if (ev.type != 2 || ev.arm == nullptr) continue;
      Fault f;
      bool found = false;
      for (std::uint32_t a = 0; a < config.arm_count; ++a) {
        if (std::strcmp(ev.arm, config.arms[a].name) == 0) {
          f.arm = a;
          found = true;
        }
      }
      if (!found || ev.slot >= TM_SLOT_COUNT) continue;  // an arm this process does not run
      f.slot = static_cast<tm_slot_kind>(ev.slot);
      static constexpr Kind kKinds[] = {Kind::kFault, Kind::kDegraded,  Kind::kNan, Kind::kStale,
                                        Kind::kStall, Kind::kWrongSize, Kind::kSlow};
      if (ev.fault >= std::size(kKinds)) continue;
      f.kind = kKinds[ev.fault];
      f.value = ev.value;
      f.duration_s = ev.duration_s;
      f.start_ns = static_cast<std::uint64_t>(ev.start_s * 1e9);
      if (f.kind != Kind::kStall && f.duration_s > 0.0)
        f.end_ns = f.start_ns + static_cast<std::uint64_t>(f.duration_s * 1e9);
      faults_.push_back(f);
    }
  }

  std::unique_ptr<Backend> inner_;
  std::vector<Fault> faults_;                   // fixed after create
  std::unique_ptr<std::atomic<bool>[]> ended_;  // per fault: ended by recover()
  std::atomic<bool> started_{false};
  std::atomic<std::uint64_t> t0_ns_{0}, now_ns_{0};
};

FaultInject* self(tm_backend* b) noexcept {
  return reinterpret_cast<FaultInject*>(b);
}

tm_backend* fi_create(const tm_backend_config* config, char* err, std::size_t err_len) {
  const auto fail = [&](const char* msg) -> tm_backend* {
    if (err != nullptr && err_len > 0) std::snprintf(err, err_len, "%s", msg);
    return nullptr;
  };
  if (config == nullptr) return fail("no configuration");
  try {
    return reinterpret_cast<tm_backend*>(new FaultInject(*config));
  } catch (const std::exception& e) {
    return fail(e.what());
  } catch (...) {
    return fail("unknown error");
  }
}

void fi_destroy(tm_backend* b) {
  delete self(b);
}
int fi_has_device(tm_backend* b, uint32_t arm, tm_slot_kind kind) {
  return self(b)->has_device(arm, kind);
}
tm_status fi_step(tm_backend* b, uint64_t now_ns, uint64_t dt_ns) {
  return self(b)->step(now_ns, dt_ns);
}
tm_status fi_read_arm(tm_backend* b, uint32_t arm, tm_arm_state* out) {
  return out ? self(b)->read_arm(arm, *out) : TM_FAULT;
}
tm_status fi_write_arm(tm_backend* b, uint32_t arm, const tm_arm_command* c) {
  return c ? self(b)->write_arm(arm, *c) : TM_FAULT;
}
tm_status fi_read_ft(tm_backend* b, uint32_t arm, tm_ft_sample* out) {
  return out ? self(b)->read_ft(arm, *out) : TM_FAULT;
}
tm_status fi_read_hand(tm_backend* b, uint32_t arm, tm_hand_state* out) {
  return out ? self(b)->read_hand(arm, *out) : TM_FAULT;
}
tm_status fi_write_hand(tm_backend* b, uint32_t arm, const tm_hand_command* c) {
  return c ? self(b)->write_hand(arm, *c) : TM_FAULT;
}
tm_status fi_read_glove(tm_backend* b, uint32_t arm, tm_glove_state* out) {
  return out ? self(b)->read_glove(arm, *out) : TM_FAULT;
}
tm_status fi_write_glove(tm_backend* b, uint32_t arm, const tm_glove_command* c) {
  return c ? self(b)->write_glove(arm, *c) : TM_FAULT;
}
tm_status fi_read_probe(tm_backend* b, uint32_t arm, tm_sim_probe* out) {
  return out ? self(b)->read_probe(arm, *out) : TM_FAULT;
}
tm_status fi_read_tracker(tm_backend* b, uint32_t arm, tm_tracker_state* out) {
  return out ? self(b)->read_tracker(arm, *out) : TM_FAULT;
}

int fi_activate(tm_backend* b, char* err, std::size_t err_len) {
  try {
    self(b)->activate();
    return 0;
  } catch (const std::exception& e) {
    if (err != nullptr && err_len > 0) std::snprintf(err, err_len, "%s", e.what());
    return 1;
  }
}
void fi_deactivate(tm_backend* b) {
  self(b)->deactivate();
}
int fi_recover(tm_backend* b, uint32_t arm, tm_slot_kind kind, char* err, std::size_t err_len) {
  try {
    const std::string e = self(b)->recover(arm, kind);
    if (e.empty()) return 0;
    if (err != nullptr && err_len > 0) std::snprintf(err, err_len, "%s", e.c_str());
  } catch (const std::exception& e) {
    if (err != nullptr && err_len > 0) std::snprintf(err, err_len, "%s", e.what());
  }
  return 1;
}
int fi_device_info(tm_backend* b, uint32_t arm, tm_slot_kind kind, tm_device_info* out) {
  return out != nullptr && self(b)->device_info(arm, kind, *out) ? 0 : 1;
}
std::size_t fi_fault_reason(tm_backend* b, uint32_t arm, tm_slot_kind kind, char* buf, std::size_t cap) {
  return buf != nullptr && cap > 0 ? self(b)->fault_reason(arm, kind, buf, cap) : 0;
}
tm_status fi_set_load(tm_backend* b, uint32_t arm, const tm_load* load) {
  return load != nullptr ? self(b)->set_load(arm, *load) : TM_FAULT;
}
int fi_clocks_cycle(tm_backend* b, uint32_t arm) {
  return self(b)->clocks_cycle(arm) ? 1 : 0;
}
tm_status fi_wait_arm(tm_backend* b, uint32_t arm, uint64_t deadline_ns, uint64_t* ready_ns) {
  std::uint64_t ready = 0;
  const tm_status s = self(b)->wait_arm(arm, deadline_ns, ready);
  if (ready_ns != nullptr) *ready_ns = ready;
  return s;
}
int fi_clock_stats(tm_backend* b, uint32_t arm, tm_clock_stats* out) {
  return out != nullptr && self(b)->clock_stats(arm, *out) ? 0 : 1;
}

// step is always there (it keeps the run time; forwarded when the inner backend is a simulation);
// read_probe answers TM_FAULT when the inner backend has none. No check_options: the wrapped
// backend's options are checked when it is created.
const tm_backend_api kSimApi = {
    TM_BACKEND_ABI_VERSION,
    sizeof(tm_backend_api),
    "fault_inject",
    "0.1.0",
    fi_create,
    fi_destroy,
    fi_has_device,
    fi_step,
    fi_read_arm,
    fi_write_arm,
    fi_read_ft,
    fi_read_hand,
    fi_write_hand,
    fi_read_glove,
    fi_write_glove,
    fi_read_probe,
    fi_read_tracker,
    nullptr,
    fi_activate,
    fi_deactivate,
    fi_recover,
    fi_device_info,
    fi_fault_reason,
    fi_set_load,
    fi_clocks_cycle,
    fi_wait_arm,
    fi_clock_stats,
};

}  // namespace

extern "C" __attribute__((visibility("default"))) const tm_backend_api* telemand_backend_entry(void) {
  return &kSimApi;
}
