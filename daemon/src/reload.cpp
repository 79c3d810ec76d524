#include "telemand/daemon/reload.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <sys/inotify.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <set>
#include <sstream>

#include "telemand/daemon/yaml_reader.hpp"
#include "telemand/plugins/loader.hpp"
#include "telemand/rt/scenario.hpp"
#include "telemand/shm/events.hpp"

namespace telemand::daemon {

namespace fs = std::filesystem;

namespace {

std::vector<std::string> split(const std::string& path) {
  std::vector<std::string> out;
  std::string cur;
  for (const char c : path) {
    if (c == '.') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

// '*' matches one path component, a trailing "**" any number (at least one).
bool matches(const std::string& pattern, const std::string& key) {
  const auto p = split(pattern), k = split(key);
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p[i] == "**") return k.size() > i;
    if (i >= k.size() || (p[i] != "*" && p[i] != k[i])) return false;
  }
  return p.size() == k.size();
}

// Keys that change the structure of the run (threads, shared memory, models, plugin, scenario,
// clock, link) need a restart; so do enable switches that would make a whole torque term appear or
// vanish in one cycle, and the settings fixed when a filter or the observer is set up (their state
// is sized or seeded then). Everything else under operator/avatar (gains, thresholds, timeouts,
// IK settings) and the per-arm null pose, torque-rate limit and F/T calibration is applied by a
// reload, ramped (docs/config.md "Hot reload").
constexpr const char* kRestartUnderHot[] = {
    "operator.limit_avoidance.enabled",
    "operator.predictive_model.enabled",
    "operator.predictive_model.velocity_cutoff_hz",
    "operator.observer",
    "operator.force_difference.enabled",
    "operator.force_difference.cutoff_hz",
    "avatar.safety.filter_hz",
    "reload.watch",  // read when the watcher starts
};
constexpr const char* kHot[] = {
    "operator.**", "avatar.**", "passivity.**", "arms.*.q_null", "arms.*.dtau_max_Nm_s", "arms.*.ft_calibration.**",
    "reload.**",
};
// An arm whose model keys change gets a new model at the next start: all its keys wait for it.
constexpr const char* kModelKeys[] = {"urdf",    "root_link", "base_link", "tip_link",
                                      "ft_link", "hand_xyz",  "hand_rpy",  "side"};

std::string format_seconds(double s) {
  std::ostringstream o;
  o << s;
  return o.str();
}

std::string join(const std::vector<std::string>& v, const char* sep = ", ") {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
  return s;
}

// "k1, k2 +3 more": as many keys as fit after `prefix` in an event text (shm::Event::text).
std::string fit_keys(const std::string& prefix, const std::vector<std::string>& keys) {
  constexpr std::size_t kCapacity = sizeof(shm::Event::text) - 1;
  std::string out = prefix;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const std::string item = (i ? ", " : "") + keys[i];
    const std::size_t after = keys.size() - i - 1;
    const std::string tail = after ? " +" + std::to_string(after) + " more" : "";
    if (out.size() + item.size() + tail.size() > kCapacity)
      return out + " +" + std::to_string(keys.size() - i) + " more";
    out += item;
  }
  return out;
}

std::set<std::string> keys_in_file(const KeyTable& t) {
  std::set<std::string> out;
  for (const auto& [k, v] : t) {
    if (v.in_file) out.insert(k);
  }
  return out;
}

std::string value_of(const KeyTable& t, const std::string& key) {
  const auto it = t.find(key);
  return it == t.end() ? std::string("\x01(absent)") : it->second.value;
}

// Sets (value given) or removes (nullopt) the node at a dotted path, creating maps on the way.
void substitute(const YAML::Node& root, const std::string& key, const std::optional<std::string>& value) {
  const auto comps = split(key);
  YAML::Node cur = root;
  for (std::size_t i = 0; i + 1 < comps.size(); ++i) {
    YAML::Node child = cur[comps[i]];
    if (!child.IsDefined() || !child.IsMap()) {
      if (!value) return;  // nothing to remove below
      cur[comps[i]] = YAML::Node(YAML::NodeType::Map);
      child = cur[comps[i]];
    }
    cur.reset(child);  // rebind (operator= would assign the content)
  }
  if (value) {
    cur[comps.back()] = value->empty() ? YAML::Node(YAML::NodeType::Null) : YAML::Load(*value);
  } else if (cur.IsMap()) {
    cur.remove(comps.back());
  }
}

}  // namespace

KeyClass classify_key(const std::string& key) {
  for (const char* p : kRestartUnderHot) {
    if (key == p || key.rfind(std::string(p) + ".", 0) == 0) return KeyClass::kRestart;
  }
  for (const char* p : kHot) {
    if (matches(p, key)) return KeyClass::kHot;
  }
  return KeyClass::kRestart;
}

std::vector<std::string> changed_keys(const KeyTable& before, const KeyTable& after) {
  std::set<std::string> out;
  for (const auto& [k, v] : before) {
    const auto it = after.find(k);
    if (it == after.end() || it->second.value != v.value) out.insert(k);
  }
  for (const auto& [k, v] : after) {
    if (!before.count(k)) out.insert(k);
  }
  return {out.begin(), out.end()};
}

std::string short_error(const std::string& message, const std::string& file) {
  const std::string dir = fs::path(file).parent_path().string();
  std::string m = message;
  if (!dir.empty() && dir != "/") {
    std::size_t at;
    while ((at = m.find(dir + "/")) != std::string::npos) m.erase(at, dir.size() + 1);
  }
  return m;
}

Reloader::Reloader(Setup setup)
    : setup_(std::move(setup)),
      running_(setup_.running),
      file_keys_(keys_in_file(setup_.running.keys)),
      debounce_ms_(setup_.running.reload.debounce_ms) {
  wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake_fd_ < 0) throw std::runtime_error(std::string("reload: eventfd: ") + std::strerror(errno));
}

Reloader::~Reloader() {
  stop();
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

DaemonConfig Reloader::running() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return running_;
}

std::uint64_t Reloader::count(ReloadOutcome::Result r) const noexcept {
  return counts_[static_cast<std::size_t>(r)].load(std::memory_order_relaxed);
}

ReloadOutcome Reloader::reload(const std::string& trigger) {
  ReloadOutcome o;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    o = reload_locked(trigger);
  }
  counts_[static_cast<std::size_t>(o.result)].fetch_add(1, std::memory_order_relaxed);
  report(o);
  return o;
}

// Per-joint arrays against the model each arm will use: the running one when its model keys are
// unchanged, else the new model loaded here (so a file that cannot start is refused now).
void Reloader::validate_against_models(const DaemonConfig& next) const {
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    const ArmConfig& a = next.arms[i];
    const bool runs = setup_.models[i] != nullptr;
    if (!a.present || (!runs && !arm_selected(next, i))) continue;
    bool same_model = runs;
    for (const char* k : kModelKeys) {
      const std::string key = "arms." + a.name + "." + k;
      same_model = same_model && value_of(running_.keys, key) == value_of(next.keys, key);
    }
    if (same_model) {
      check_arm_against_model(next, a, *setup_.models[i]);
    } else {
      const auto model = load_arm_model(next, a);
      check_arm_against_model(next, a, *model);
    }
  }
}

// The file's hot keys on top of the running set: every restart-class key (and every key of an arm
// whose model changes) gets its running value back in the file's YAML tree, which is then loaded
// again, so the result went through exactly the same validation as a start.
DaemonConfig Reloader::merge(const DaemonConfig& next, const std::vector<std::string>& restart_keys,
                             const std::string& text) const {
  YAML::Node root = load_yaml_text(text, next.file);
  for (const auto& k : restart_keys) {
    const auto it = running_.keys.find(k);
    substitute(root, k, it == running_.keys.end() ? std::nullopt : std::optional<std::string>(it->second.value));
  }
  // An arm that is not configured now stays out (its keys were removed one by one above).
  if (YAML::Node arms = root["arms"]; arms.IsDefined() && arms.IsMap()) {
    std::vector<std::string> empty;
    for (auto it = arms.begin(); it != arms.end(); ++it) {
      if (it->second.IsMap() && it->second.size() == 0) empty.push_back(it->first.Scalar());
    }
    for (const auto& e : empty) arms.remove(e);
  }
  // The same for backend instances: a form switched (backend <-> backends) or an instance added
  // stays out whole (the running ones are restored above), not as an empty map.
  if (YAML::Node b = root["backends"]; b.IsDefined() && b.IsMap()) {
    std::vector<std::string> empty;
    for (auto it = b.begin(); it != b.end(); ++it) {
      if (it->second.IsMap() && it->second.size() == 0) empty.push_back(it->first.Scalar());
    }
    for (const auto& e : empty) b.remove(e);
    if (b.size() == 0) root.remove("backends");
  }
  if (YAML::Node b = root["backend"]; b.IsDefined() && b.IsMap() && b.size() == 0) root.remove("backend");
  YAML::Emitter e;
  e << root;
  return load_config_text(e.c_str(), next.file, setup_.running.overrides);
}

ReloadOutcome Reloader::reload_locked(const std::string& trigger) {
  std::set<std::string> in_file;
  ReloadOutcome o = evaluate_locked(trigger, in_file);
  // The next reload names what vanished since this file (a rejected one leaves no trace).
  if (o.result != ReloadOutcome::Result::kRejected) file_keys_ = std::move(in_file);
  return o;
}

ReloadOutcome Reloader::evaluate_locked(const std::string& trigger, std::set<std::string>& in_file) {
  ReloadOutcome o;
  o.trigger = trigger;
  o.generation = generation_.load(std::memory_order_relaxed);
  try {
    const std::string text = read_config_file(running_.file);
    DaemonConfig next = load_config_text(text, running_.file, setup_.running.overrides);
    validate_against_models(next);
    in_file = keys_in_file(next.keys);
    std::set_difference(file_keys_.begin(), file_keys_.end(), in_file.begin(), in_file.end(),
                        std::back_inserter(o.vanished));
    const std::vector<std::string> changed = changed_keys(running_.keys, next.keys);
    if (changed.empty()) {
      o.result = ReloadOutcome::Result::kUnchanged;
      return o;
    }
    // Structural changes the running process cannot take, validated here all the same.
    if (value_of(running_.keys, "scenario") != value_of(next.keys, "scenario")) check_scenario(next);
    // Every backend instance (backends.<name>, or backend): a changed plugin must load, changed
    // options must pass the plugin's check; either still needs a restart (restart-class keys).
    for (const BackendConfig* b : backend_instances(next)) {
      const std::string plugin_key = b->key_path + ".plugin", path_key = b->key_path + ".search_path";
      if (value_of(running_.keys, plugin_key) != value_of(next.keys, plugin_key) ||
          value_of(running_.keys, path_key) != value_of(next.keys, path_key)) {
        std::vector<std::string> dirs = b->search_path;
        for (const auto& d : plugins::default_search_dirs()) dirs.push_back(d);
        try {
          (void)plugins::BackendLibrary::open(b->plugin, dirs);
        } catch (const plugins::PluginError& e) {
          throw ConfigError(next.where(plugin_key) + ": expected a loadable backend plugin, found: " + e.what());
        }
      }
      if (value_of(running_.keys, b->options_key_path()) != value_of(next.keys, b->options_key_path()))
        check_backend_instance_options(next, *b);
    }
    std::set<std::string> model_changed_arms;
    for (const auto& k : changed) {
      const auto c = split(k);
      if (c.size() == 3 && c[0] == "arms" &&
          std::find(std::begin(kModelKeys), std::end(kModelKeys), c[2]) != std::end(kModelKeys)) {
        model_changed_arms.insert(c[1]);
      }
    }
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      if (next.arms[i].present != running_.arms[i].present) model_changed_arms.insert(next.arms[i].name);
    }
    std::vector<std::string> restart;
    for (const auto& k : changed) {
      const auto c = split(k);
      const bool arm_waits = c.size() >= 3 && c[0] == "arms" && model_changed_arms.count(c[1]);
      if (arm_waits || classify_key(k) == KeyClass::kRestart) restart.push_back(k);
    }
    DaemonConfig merged = restart.empty() ? next : merge(next, restart, text);
    validate_against_models(merged);
    o.applied = changed_keys(running_.keys, merged.keys);
    for (const auto& k : changed) {
      if (value_of(merged.keys, k) != value_of(next.keys, k)) o.needs_restart.push_back(k);
    }
    if (o.applied.empty()) {
      o.result = ReloadOutcome::Result::kUnchanged;
      return o;
    }
    // The positions of the new file (for later errors) but the values of the merged set.
    o.generation = generation_.load(std::memory_order_relaxed) + 1;
    o.ramp_s = merged.reload.ramp_s;
    if (setup_.apply) setup_.apply(merged, o.generation);
    generation_.store(o.generation, std::memory_order_relaxed);
    running_ = std::move(merged);
    debounce_ms_.store(running_.reload.debounce_ms, std::memory_order_relaxed);
    o.result = ReloadOutcome::Result::kAccepted;
  } catch (const std::exception& e) {
    o.result = ReloadOutcome::Result::kRejected;
    o.applied.clear();
    o.needs_restart.clear();
    o.vanished.clear();
    o.error = e.what();
  }
  return o;
}

void Reloader::report(const ReloadOutcome& o) {
  const std::string& file = setup_.running.file;
  const std::string base = fs::path(file).filename().string();
  auto log = [&](const char* level, const std::string& m) {
    if (setup_.log) setup_.log(level, m);
  };
  auto event = [&](std::uint32_t code, shm::EventSeverity sev, const std::string& m) {
    if (setup_.event) setup_.event(code, sev, m);
  };
  const std::string gen = std::to_string(o.generation);
  // A key that vanished is a reason to look twice (a file saved half-way, a deleted line): it
  // is named, and makes the outcome a warning.
  const bool vanished = !o.vanished.empty();
  const auto sev = vanished ? shm::EventSeverity::kWarning : shm::EventSeverity::kInfo;
  if (vanished) {
    log("warning", "reload (" + o.trigger + "): " + std::to_string(o.vanished.size()) + " keys gone from " + base +
                       ", their defaults apply (restart-class ones at the next start): " + join(o.vanished));
  }
  switch (o.result) {
    case ReloadOutcome::Result::kRejected:
      log("error", "reload (" + o.trigger + ") rejected, still running on parameter set " + gen + ": " + o.error);
      event(shm::kEventReloadRejected, shm::EventSeverity::kError, "rejected: " + short_error(o.error, file));
      return;
    case ReloadOutcome::Result::kUnchanged:
      log("info", "reload (" + o.trigger + "): " + base + " has no change to apply; parameter set " + gen + " stays");
      event(shm::kEventReloadAccepted, sev,
            vanished ? fit_keys("set " + gen + " unchanged; gone from file: ", o.vanished)
                     : "set " + gen + " unchanged (" + o.trigger + ")");
      break;
    case ReloadOutcome::Result::kAccepted:
      log("info", "reload (" + o.trigger + ") accepted: parameter set " + gen + ", ramping over " +
                      format_seconds(o.ramp_s) + " s: " + join(o.applied));
      event(shm::kEventReloadAccepted, sev,
            vanished ? fit_keys("set " + gen + ": " + std::to_string(o.applied.size()) + " keys; gone from file: ",
                                o.vanished)
                     : "set " + gen + ": " + std::to_string(o.applied.size()) + " keys: " + join(o.applied));
      break;
  }
  if (!o.needs_restart.empty()) {
    log("warning", "reload (" + o.trigger + "): needs restart, not applied: " + join(o.needs_restart));
    event(shm::kEventReloadNeedsRestart, shm::EventSeverity::kWarning,
          "needs restart, not applied: " + join(o.needs_restart));
  }
}

void Reloader::request(const std::string& trigger) {
  if (!thread_.joinable()) {
    (void)reload(trigger);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    queue_.push_back(trigger);
  }
  const std::uint64_t one = 1;
  (void)!::write(wake_fd_, &one, sizeof(one));
}

void Reloader::start(std::atomic<bool>* signal_flag) {
  if (thread_.joinable()) return;
  stop_.store(false);
  // The watch exists when start() returns: a change right after it is seen.
  const DaemonConfig cfg = running();
  int in_fd = -1;
  if (cfg.reload.watch) {
    const std::string dir = fs::path(cfg.file).parent_path().string();
    in_fd = ::inotify_init1(IN_CLOEXEC | IN_NONBLOCK);
    if (in_fd < 0 ||
        ::inotify_add_watch(in_fd, dir.c_str(), IN_CLOSE_WRITE | IN_MOVED_TO | IN_CREATE | IN_MODIFY) < 0) {
      if (setup_.log) {
        setup_.log("warning", "reload: cannot watch " + dir + " (" + std::strerror(errno) +
                                  "); reload with SIGHUP or telemandctl reload");
      }
      if (in_fd >= 0) ::close(in_fd);
      in_fd = -1;
    }
  }
  thread_ = std::thread([this, signal_flag, in_fd] { watch_loop(signal_flag, in_fd); });
}

void Reloader::stop() {
  if (!thread_.joinable()) return;
  stop_.store(true);
  const std::uint64_t one = 1;
  (void)!::write(wake_fd_, &one, sizeof(one));
  thread_.join();
}

// The watcher: inotify on the DIRECTORY (an editor that renames a new file over the old one
// replaces the inode a watch on the file would follow), filtered by the file's name. A file is
// read only when its writer is done: it closed the file (IN_CLOSE_WRITE) or renamed it into place
// (IN_MOVED_TO), and nothing changed it for reload.debounce_ms since (a save in several steps,
// e.g. truncate + write + close, then append + close, is read once, whole). A write after the
// close (IN_MODIFY, IN_CREATE) means a writer is at work again: the file waits for its close.
void Reloader::watch_loop(std::atomic<bool>* signal_flag, int in_fd) {
  const std::string name = fs::path(setup_.running.file).filename().string();
  using Clock = std::chrono::steady_clock;
  bool pending = false;  // a closed or renamed file waits for its quiet time
  Clock::time_point last_change{};
  alignas(inotify_event) char buf[4096];
  while (!stop_.load()) {
    const double debounce_ms = debounce_ms_.load(std::memory_order_relaxed);
    int timeout_ms = 50;  // SIGHUP flag polling
    if (pending) {
      const auto due = last_change + std::chrono::microseconds(static_cast<long>(debounce_ms * 1e3));
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(due - Clock::now()).count();
      timeout_ms = static_cast<int>(std::clamp<long>(left, 0, 50));
    }
    pollfd fds[2] = {{wake_fd_, POLLIN, 0}, {in_fd, POLLIN, 0}};
    const int n = ::poll(fds, in_fd >= 0 ? 2 : 1, timeout_ms);
    if (n < 0 && errno != EINTR) break;
    if (stop_.load()) break;
    if (n > 0 && (fds[0].revents & POLLIN)) {
      std::uint64_t v;
      (void)!::read(wake_fd_, &v, sizeof(v));
    }
    if (in_fd >= 0 && n > 0 && (fds[1].revents & POLLIN)) {
      for (;;) {
        const ssize_t got = ::read(in_fd, buf, sizeof(buf));
        if (got <= 0) break;
        for (ssize_t off = 0; off < got;) {
          const auto* ev = reinterpret_cast<const inotify_event*>(buf + off);
          if (ev->len > 0 && name == ev->name) {
            // Events of one read come in order: the last one decides whether a writer is done.
            pending = (ev->mask & (IN_CLOSE_WRITE | IN_MOVED_TO)) != 0;
            last_change = Clock::now();
          }
          off += static_cast<ssize_t>(sizeof(inotify_event) + ev->len);
        }
      }
    }
    std::vector<std::string> queued;
    {
      std::lock_guard<std::mutex> lock(queue_mutex_);
      queued.swap(queue_);
    }
    // Requests that arrived together are one reload (the file is read once).
    if (!queued.empty()) (void)reload(join(queued, " + "));
    if (signal_flag && signal_flag->exchange(false)) (void)reload("SIGHUP");
    if (pending && Clock::now() - last_change >= std::chrono::microseconds(static_cast<long>(debounce_ms * 1e3))) {
      pending = false;
      (void)reload("file change");
    }
  }
  if (in_fd >= 0) ::close(in_fd);
}

}  // namespace telemand::daemon
