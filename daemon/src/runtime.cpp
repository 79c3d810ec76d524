#include "telemand/daemon/runtime.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iomanip>
#include <sstream>
#include <thread>

#include "backend_set.hpp"
#include "device_supervisor.hpp"
#include "device_table.hpp"
#include "telemand/config/scenario_file.hpp"
#include "telemand/daemon/arm_cycle.hpp"
#include "telemand/daemon/arm_setup.hpp"
#include "telemand/daemon/avatar_arm.hpp"
#include "telemand/daemon/flight_recorder.hpp"
#include "telemand/daemon/json.hpp"
#include "telemand/daemon/link_runtime.hpp"
#include "telemand/daemon/operator_arm.hpp"
#include "telemand/daemon/request_limiter.hpp"
#include "telemand/daemon/yaml_reader.hpp"
#include "telemand/plugins/loader.hpp"
#include "telemand/plugins/scenario_abi.hpp"
#include "telemand/rt/scenario.hpp"
#include "telemand/shm/events.hpp"
#include "telemand/shm/ring_names.hpp"
#include "telemand/shm/segment.hpp"

namespace telemand::daemon {

void log_stderr(const char* level, const std::string& message) {
  std::fprintf(stderr, "telemand: %s: %s\n", level, message.c_str());
  std::fflush(stderr);
}

namespace {

constexpr std::uint32_t kNoArm = 0xFFFFFFFFu;
// Requests taken from the request ring per supervision pass: a flood cannot hold the loop (what
// stays behind is overwritten and counted lost by the ring reader).
constexpr std::uint32_t kMaxRequestsPerPass = 4 * shm::kRequestsCapacity;
constexpr std::uint64_t kDropReportInterval_ns = 1'000'000'000;  // one drop summary per second at most

// A request's argument as logs and events show it: NUL-bounded, control characters and invalid
// UTF-8 escaped (one line, whatever the sender wrote).
std::string request_arg(const shm::Request& r) {
  return one_line(std::string(r.arg, ::strnlen(r.arg, sizeof r.arg)));
}

// Copies text into a record's char field, NUL-terminated; a cut never splits a UTF-8 sequence.
template <std::size_t N>
void copy_text(char (&out)[N], const std::string& text) {
  std::size_t n = std::min(text.size(), N - 1);
  if (n < text.size()) {
    while (n > 0 && (static_cast<unsigned char>(text[n]) & 0xc0u) == 0x80u) --n;
  }
  std::memcpy(out, text.data(), n);
  out[n] = '\0';
}

bool arm_runs(const DaemonConfig& cfg, std::uint32_t i) {
  const bool op = i == static_cast<std::uint32_t>(shm::ArmId::kOperatorLeft) ||
                  i == static_cast<std::uint32_t>(shm::ArmId::kOperatorRight);
  return cfg.arms[i].present && (cfg.role == Role::kBoth || (cfg.role == Role::kOperator) == op);
}

}  // namespace

struct Runtime::Impl {
  DaemonConfig cfg;
  LogFn log;
  std::array<std::unique_ptr<rt::ArmModel>, shm::kNumArms> models;
  // Operator arms: their side's avatar model, an instance of their own (predictive model).
  std::array<std::unique_ptr<rt::ArmModel>, shm::kNumArms> predict_models;
  std::unique_ptr<rt::Scenario> scenario;
  LinkFaults faults;
  FaultBoard fault_board;  // devices.fault_policy (docs/safety.md "Fault policy")
  std::unique_ptr<shm::Segment> segment;
  std::unique_ptr<shm::RequestChannel> requests;
  // Every backend instance (ABI 2.0) serving a slot, in declaration order (backend_set.hpp);
  // deactivated, then destroyed, in reverse order (after the arm tasks, which are destroyed first:
  // declared later).
  BackendSet backends;
  plugins::Backend* backend = nullptr;                         // the default instance (cfg.backend)
  std::vector<plugins::Backend*> sims;                         // the simulation instances, stepped in this order
  std::array<plugins::Backend*, shm::kNumArms> arm_backend{};  // the instance of each arm's arm slot
  plugins::Backend* instance_named(const std::string& name) const { return backends.named(name); }
  std::array<std::unique_ptr<ArmCycle>, shm::kNumArms> tasks;
  shm::RingWriter<shm::Event> events;
  shm::RingWriter<shm::Event> replies;  // answers to requests (docs/shm.md "replies")
  RequestLimiter limiter;
  std::uint64_t requests_handled = 0;
  std::uint64_t requests_limited = 0;  // dropped by the rate limit
  std::uint64_t limited_reported = 0, lost_reported = 0;
  std::uint64_t last_drop_report_ns = 0;
  bool drop_reported_once = false;
  bool answering_request = false;  // a calibration refusal now is a reply
  shm::RingWriter<shm::DaemonStatus> status;
  shm::RingWriter<shm::DeviceTable> devices;  // with each status record (device_table.hpp)
  DeviceTableBuilder device_table;
  std::unique_ptr<Link> link;  // roles operator/avatar (declared after the segment: destroyed first)
  // flight_recorder.enabled (docs/recording.md "Flight recorder"): reads the segment on threads
  // of its own (realtime) or between lockstep chunks; declared after the segment (destroyed first).
  std::unique_ptr<FlightRecorder> flight;
  std::unique_ptr<rt::LockstepClock> lockstep;
  std::array<std::unique_ptr<rt::PeriodicThread>, shm::kNumArms> threads;
  std::unique_ptr<rt::PeriodicThread> sim_thread;
  std::array<rt::RtSetupStatus, shm::kNumArms> rt_status;
  std::uint64_t start_mono_ns = 0;
  std::uint64_t end_mono_ns = 0;
  std::uint64_t sim_ns = 0;                    // lockstep time since start
  std::atomic<std::uint64_t> sim_clock_ns{0};  // sim_ns for other threads (event stamps)
  std::unique_ptr<Reloader> reloader;
  std::array<rt::FtCalibration, shm::kNumArms> start_ft{};  // as built (URDF load resolved)
  std::atomic<bool> sim_fault{false};
  bool ran = false;
  std::string stop_reason = "duration reached";
  SupervisionHook supervision_hook;
  // Stall supervision of the arm threads (realtime clock, docs/safety.md).
  std::array<std::uint64_t, shm::kNumArms> watch_cycles{}, watch_change_ns{}, watch_overruns{}, watch_overrun_ns{};
  std::array<bool, shm::kNumArms> stalled{};
  std::vector<std::string> abandoned;                // arm threads that did not end at shutdown
  std::uint64_t join_timeout_ns = 5'000'000'000ull;  // shutdown: the longest wait for the threads
  void watch_arms(std::uint64_t now);
  // The arm threads' events mirrored into the log (journal), read back from the events ring.
  shm::RingReader<shm::Event> event_log;
  void log_arm_events();

  void build();
  void publish_event(std::uint32_t code, shm::EventSeverity sev, const std::string& text);
  void publish_status();
  void handle_requests();
  void handle_request(const shm::Request& r);
  void publish_reply(std::uint32_t arm, std::uint32_t code, shm::EventSeverity sev, const std::string& text);
  void report_dropped(std::uint64_t now_ns, bool now_or_never);
  // F/T calibration (docs/calibration.md): one sequencer per arm of this process.
  std::array<std::unique_ptr<FtCalibrationSequencer>, shm::kNumArms> calibrations;
  void start_calibration(const shm::Request& r);
  void poll_calibrations();
  void make_calibrations();
  void publish_arm_event(std::uint32_t arm, std::uint32_t code, shm::EventSeverity sev, const std::string& text);
  /// An Event stamped with the run's clock, its text cut to fit (copy_text).
  shm::Event make_event(std::uint32_t arm, std::uint32_t code, shm::EventSeverity sev, const std::string& text) const;
  std::uint64_t run_clock_ns() const { return cfg.clock == ClockMode::kLockstep ? sim_ns : rt::monotonic_ns(); }
  void handle_mode(const shm::Request& r);
  void supervise();
  const rt::CycleStats* arm_stats(std::uint32_t i) const {
    if (lockstep) {
      // Lockstep order: arm tasks first (in arm order), then the simulation step.
      std::size_t k = 0;
      for (std::uint32_t j = 0; j < i; ++j) k += tasks[j] ? 1 : 0;
      return tasks[i] ? &lockstep->stats(k) : nullptr;
    }
    return threads[i] ? &threads[i]->stats() : nullptr;
  }
  double elapsed_s() const {
    if (cfg.clock == ClockMode::kLockstep) return static_cast<double>(sim_ns) * 1e-9;
    const std::uint64_t end = end_mono_ns ? end_mono_ns : rt::monotonic_ns();
    return start_mono_ns ? static_cast<double>(end - start_mono_ns) * 1e-9 : 0.0;
  }
  void setup_lockstep();
  /// Lockstep needs every arm slot served by a simulation (ConfigError naming the instance).
  void check_lockstep() const;
  void run_lockstep(const std::atomic<bool>& stop);
  void run_realtime(const std::atomic<bool>& stop);
  void hold_all();
  void handle_ack(const shm::Request& r);
  void apply_params(const DaemonConfig& next, std::uint64_t generation);
};

void Runtime::Impl::publish_event(std::uint32_t code, shm::EventSeverity sev, const std::string& text) {
  shm::Event e{};
  // Any thread (the reload thread too): the ring takes several writers.
  e.stamp_ns = cfg.clock == ClockMode::kLockstep ? sim_clock_ns.load(std::memory_order_relaxed) : rt::monotonic_ns();
  e.arm = kNoArm;
  e.severity = static_cast<std::uint32_t>(sev);
  e.code = code;
  copy_text(e.text, text);
  events.publish(e);
}

// Answers to requests go to their own ring, so a request flood cannot evict the events.
void Runtime::Impl::publish_reply(std::uint32_t arm, std::uint32_t code, shm::EventSeverity sev,
                                  const std::string& text) {
  replies.publish(make_event(arm, code, sev, text));
}

shm::Event Runtime::Impl::make_event(std::uint32_t arm, std::uint32_t code, shm::EventSeverity sev,
                                     const std::string& text) const {
  shm::Event e{};
  e.stamp_ns = run_clock_ns();
  e.arm = arm;
  e.severity = static_cast<std::uint32_t>(sev);
  e.code = code;
  copy_text(e.text, text);
  return e;
}

// The service notifier's view (service.hpp): each arm's completed cycles tell whether its thread
// still runs; the supervision loop calls this, never an arm thread.
void Runtime::Impl::supervise() {
  if (!supervision_hook) return;
  Supervision s;
  s.now_ns = rt::monotonic_ns();
  s.clock = cfg.clock;
  s.wall_time_s = static_cast<double>(s.now_ns - start_mono_ns) * 1e-9;
  s.sim_time_s = cfg.clock == ClockMode::kLockstep ? static_cast<double>(sim_ns) * 1e-9 : s.wall_time_s;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (!tasks[i]) continue;
    s.arm_mask |= 1u << i;
    s.state[i] = tasks[i]->state();
    const rt::CycleStats* st = arm_stats(i);
    s.cycles[i] = st ? st->cycles.load(std::memory_order_relaxed) : 0;
  }
  supervision_hook(s);
}

void Runtime::Impl::publish_status() {
  shm::DaemonStatus s{};
  const std::uint64_t now = rt::monotonic_ns();
  s.stamp_ns = now;
  s.clock_mode = cfg.clock == ClockMode::kLockstep ? 1 : 0;
  s.role = static_cast<std::uint32_t>(cfg.role);
  s.wall_time_ns = now - start_mono_ns;
  s.sim_time_ns = cfg.clock == ClockMode::kLockstep ? sim_ns : s.wall_time_ns;
  s.real_time_factor = s.wall_time_ns ? static_cast<double>(s.sim_time_ns) / static_cast<double>(s.wall_time_ns) : 0.0;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (!tasks[i]) continue;
    s.arm_mask |= 1u << i;
    shm::ArmThreadStatus& a = s.arms[i];
    a.state = static_cast<std::uint32_t>(stalled[i] ? shm::ArmState::kStalled : tasks[i]->state());
    a.sched_fifo = rt_status[i].fifo ? 1 : 0;
    a.priority = cfg.arms[i].rt.priority;
    a.cpu = cfg.arms[i].rt.cpu;
    if (const rt::CycleStats* st = arm_stats(i)) {
      a.cycles = st->cycles.load(std::memory_order_relaxed);
      a.overruns = st->overruns.load(std::memory_order_relaxed);
      a.wake_p50_ns = st->wake_latency.quantile_ns(0.5);
      a.wake_p99_ns = st->wake_latency.quantile_ns(0.99);
      a.wake_max_ns = st->wake_latency.max_ns();
      a.compute_p50_ns = st->compute.quantile_ns(0.5);
      a.compute_p99_ns = st->compute.quantile_ns(0.99);
      a.compute_max_ns = st->compute.max_ns();
    }
    const CycleStages& cs = tasks[i]->stages();
    a.deadline_misses = cs.deadline_misses();
    for (std::size_t k = 0; k < shm::kNumCycleStages; ++k) {
      const rt::LatencyHistogram& h = cs.histogram(static_cast<CycleStage>(k));
      a.stage_p50_ns[k] = h.quantile_ns(0.5);
      a.stage_p99_ns[k] = h.quantile_ns(0.99);
      a.stage_max_ns[k] = h.max_ns();
    }
  }
  std::snprintf(s.config_path, sizeof(s.config_path), "%s", cfg.file.c_str());
  std::snprintf(s.scenario, sizeof(s.scenario), "%s", scenario ? scenario->name.c_str() : "");
  status.publish(s);
  devices.publish(device_table.build(tasks, now));
  segment->heartbeat(now);
}

// Requests from telemandctl (request segment, group-writable), at most requests.rate_per_s with
// bursts of requests.burst: the rest are drained and counted, and the count is reported (reply
// event requests_dropped and a log line) once per second at most, together with the requests the
// request ring lost when it was full.
void Runtime::Impl::handle_requests() {
  const std::uint64_t now = run_clock_ns();
  shm::Request r{};
  for (std::uint32_t n = 0; n < kMaxRequestsPerPass && requests->try_pop(r); ++n) {
    if (!limiter.take(now)) {
      ++requests_limited;
      continue;
    }
    ++requests_handled;
    handle_request(r);
  }
  report_dropped(now, false);
}

// now_or_never: report what is pending even within a second of the last report (end of the run).
void Runtime::Impl::report_dropped(std::uint64_t now_ns, bool now_or_never) {
  const std::uint64_t lost = requests->lost();
  const std::uint64_t limited = requests_limited - limited_reported;
  const std::uint64_t ring = lost - lost_reported;
  if (limited + ring == 0) return;
  if (!now_or_never && drop_reported_once && now_ns - last_drop_report_ns < kDropReportInterval_ns) return;
  const std::uint64_t total = requests_limited + lost;
  std::ostringstream text;
  text << "dropped " << limited + ring << " requests: " << limited << " over the rate limit, " << ring << " ring full; "
       << total << " since start";
  std::ostringstream line;
  line << "requests: " << text.str() << " (limit requests.rate_per_s " << cfg.requests.rate_per_s << ", requests.burst "
       << cfg.requests.burst << "; handled " << requests_handled << ")";
  log("warning", line.str());
  publish_reply(kNoArm, shm::kEventRequestsDropped, shm::EventSeverity::kWarning, text.str());
  limited_reported = requests_limited;
  lost_reported = lost;
  last_drop_report_ns = now_ns;
  drop_reported_once = true;
}

void Runtime::Impl::handle_request(const shm::Request& r) {
  const auto type = static_cast<shm::RequestType>(r.type);
  if (type == shm::RequestType::kAck) {
    handle_ack(r);
    return;
  }
  const std::string arg = request_arg(r);
  if (type == shm::RequestType::kReload) {
    // Read and validated on the reload thread: the supervision loop goes on meanwhile.
    reloader->request(!arg.empty() ? arg + " (pid " + std::to_string(r.sender_pid) + ")"
                                   : "telemandctl reload (pid " + std::to_string(r.sender_pid) + ")");
    return;
  }
  if (type == shm::RequestType::kCalibrateFt) {
    answering_request = true;
    start_calibration(r);
    answering_request = false;
    return;
  }
  if (type == shm::RequestType::kMode) {
    handle_mode(r);
    return;
  }
  if (type == shm::RequestType::kRecover) {  // device_supervisor.hpp
    const RecoverOutcome o = recover_request(tasks, r, cfg.devices.recover_timeout_s);
    const bool ok = o.ok;
    const std::string& text = o.text;
    log(ok ? "info" : "warning", text);
    publish_reply(r.arm < shm::kNumArms ? r.arm : kNoArm, ok ? shm::kEventAckAccepted : shm::kEventRequestRejected,
                  ok ? shm::EventSeverity::kInfo : shm::EventSeverity::kWarning, text);
    return;
  }
  if (type == shm::RequestType::kDump) {  // telemandctl dump (docs/recording.md "Flight recorder")
    if (flight) {
      log("info", "dump from pid " + std::to_string(r.sender_pid) + ": flight record requested");
      flight->request_dump();
      return;
    }
    const std::string text = "dump from pid " + std::to_string(r.sender_pid) +
                             ": the flight recorder is off (flight_recorder.enabled: false)";
    log("warning", text);
    publish_reply(kNoArm, shm::kEventRequestRejected, shm::EventSeverity::kWarning, text);
    return;
  }
  const std::string what = type == shm::RequestType::kStop ? std::string("stop") : "type " + std::to_string(r.type);
  const std::string text = "request '" + what + (arg.empty() ? std::string() : " " + arg) + "' from pid " +
                           std::to_string(r.sender_pid) + ": not supported by this version";
  log("warning", text);
  publish_reply(kNoArm, shm::kEventRequestRejected, shm::EventSeverity::kWarning, text);
}

// telemandctl mode <exo-ff|exo-noff|tracker>: every arm task takes the mode at its next cycle (the
// operator's force feedback ramps, rt::FeedbackGate; tracker mode: docs/modes.md). tracker is refused
// when an operator arm of this process has no tracker device (TM_SLOT_TRACKER) or avatar model.
void Runtime::Impl::handle_mode(const shm::Request& r) {
  rt::ControlMode m = rt::ControlMode::kExoFf;
  std::string text = "mode '" + request_arg(r) + "' from pid " + std::to_string(r.sender_pid);
  const char* no_tracker = nullptr;
  for (auto& t : tasks) {
    if (t && t->is_operator() && !t->tracker_available() && no_tracker == nullptr) no_tracker = shm::arm_name(t->id());
  }
  if (!rt::parse_control_mode(r.arg, m)) {
    text += ": unknown mode, expected exo-ff | exo-noff | tracker";
  } else if (m == rt::ControlMode::kTracker && no_tracker != nullptr) {
    text += std::string(": ") + no_tracker + " has no tracker device (TM_SLOT_TRACKER) or no predictive avatar model";
  } else {
    for (auto& t : tasks) {
      if (t) t->request_mode(m);
    }
    text += ": applied";
    log("info", text);
    publish_reply(kNoArm, shm::kEventModeChanged, shm::EventSeverity::kInfo, text);
    return;
  }
  log("warning", text);
  publish_reply(kNoArm, shm::kEventRequestRejected, shm::EventSeverity::kWarning, text);
}

// telemandctl ack <arm|all>: taken by the arm at its next cycle: a latched fault of that arm is
// cleared (when its devices are valid again), an avatar arm's safety stop acknowledged; an
// operator arm also names its side's avatar arm.
void Runtime::Impl::handle_ack(const shm::Request& r) {
  std::string acked;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    const bool avatar = i >= 2;
    const bool wanted = r.arm == kNoArm || r.arm == i || (avatar && r.arm + 2 == i);
    if (!wanted || !tasks[i]) continue;
    const bool fault = tasks[i]->fault_latched() || tasks[i]->ft_hold();
    if (!avatar && !fault) continue;  // nothing of its own to acknowledge
    const bool stopped = tasks[i]->state() == shm::ArmState::kStopped;
    tasks[i]->acknowledge();
    acked += std::string(acked.empty() ? "" : ", ") + shm::arm_name(static_cast<shm::ArmId>(i)) +
             (fault     ? " (fault)"
              : stopped ? ""
                        : " (not stopped)");
  }
  if (acked.empty()) {
    const std::string text = "ack from pid " + std::to_string(r.sender_pid) +
                             ": no arm of that name with a fault or a safety stop to acknowledge runs here";
    log("warning", text);
    publish_reply(kNoArm, shm::kEventRequestRejected, shm::EventSeverity::kWarning, text);
    return;
  }
  const std::string text = "ack from pid " + std::to_string(r.sender_pid) + ": " + acked;
  log("info", text);
  publish_reply(kNoArm, shm::kEventAckAccepted, shm::EventSeverity::kInfo, text);
}

void Runtime::Impl::build() {
  // 1. Models (validates URDFs and the per-arm array sizes).
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (!arm_runs(cfg, i)) continue;
    ArmConfig& a = cfg.arms[i];
    models[i] = load_arm_model(cfg, a);
    check_arm_against_model(cfg, a, *models[i]);
    if (a.ft_from_urdf)
      rt::tool_load_from_urdf(a.model.urdf_path, a.model.ft_link.empty() ? a.model.tip_link : a.model.ft_link, a.ft);
    // The predictive avatar model needs this side's avatar arm (configured even in role operator).
    const std::uint32_t avatar = i + 2;
    if (i < 2 && cfg.operator_params.predictive.enabled && cfg.arms[avatar].present) {
      predict_models[i] = rt::ArmModel::load(cfg.arms[avatar].model);
    } else if (i < 2 && cfg.operator_params.predictive.enabled) {
      log("warning", a.name + ": operator.predictive_model is enabled, but arms." + cfg.arms[avatar].name +
                         " is not configured: this arm runs without the predictive model");
    }
  }
  // The frequency the oscillation observer watches (docs/control.md "observer").
  if (arm_runs(cfg, 0) || arm_runs(cfg, 1)) {
    const rt::ObserverParams& ob = cfg.operator_params.observer;
    const double period_s = static_cast<double>(cfg.period_ns) * 1e-9;
    std::ostringstream text;
    text << "oscillation observer: bin " << ob.bin << " of a " << ob.window_length << "-sample window at "
         << period_s * 1e3 << " ms = " << std::fixed << std::setprecision(2) << ob.bin / (ob.window_length * period_s)
         << " Hz" << (ob.enabled ? "" : " (observe only: enabled false)");
    log("info", text.str());
  }
  // 2. Scenario, read once here: the backend plays the virtual operator (handed over as
  // tm_scenario), the daemon the link events.
  if (!cfg.scenario_path.empty()) {
    scenario = std::make_unique<rt::Scenario>(config::load_scenario(cfg.scenario_path));
    for (const auto& e : scenario->events) {
      if (e.type == rt::ScenarioEventType::kDeviceFault) continue;  // the fault_inject backend's
      if (faults.count >= LinkFaults::kMaxWindows) break;
      LinkFaults::Window& w = faults.windows[static_cast<std::size_t>(faults.count++)];
      w.start_ns = static_cast<std::uint64_t>(e.start_s * 1e9);
      w.end_ns = static_cast<std::uint64_t>((e.start_s + e.duration_s) * 1e9);
      // link_drop: the link is down both ways; feedback_drop: only avatar -> operator.
      w.drop_commands = e.type == rt::ScenarioEventType::kLinkDrop;
      w.drop_feedback = true;
      w.side_mask = (e.left ? 1u : 0u) | (e.right ? 2u : 0u);
    }
    faults.period_ns = cfg.loop_scenario ? static_cast<std::uint64_t>(scenario->duration_s * 1e9) : 0;
  }
  // 3. Shared memory.
  std::vector<shm::RingSpec> rings = shm::daemon_ring_specs(true);
  rings.push_back(shm::RingSpec::of<shm::DaemonStatus>(shm::kStatusRing, 16));
  rings.push_back(shm::RingSpec::of<shm::DeviceTable>(shm::kDevicesRing, 4));
  // Only a split role has a link: without the ring the operator arms apply no link gain (1).
  if (cfg.role != Role::kBoth) rings.push_back(link_ring_spec());
  segment = std::make_unique<shm::Segment>(shm::Segment::create(cfg.instance, rings));
  if (!segment->notice().empty()) log("warning", segment->notice());
  requests = std::make_unique<shm::RequestChannel>(shm::RequestChannel::create(cfg.instance));
  events = shm::RingWriter<shm::Event>(segment->ring(shm::kEventsRing, shm::record_fingerprint<shm::Event>()));
  replies = shm::RingWriter<shm::Event>(segment->ring(shm::kRepliesRing, shm::record_fingerprint<shm::Event>()));
  limiter = RequestLimiter(cfg.requests.rate_per_s, cfg.requests.burst);
  status =
      shm::RingWriter<shm::DaemonStatus>(segment->ring(shm::kStatusRing, shm::record_fingerprint<shm::DaemonStatus>()));
  devices =
      shm::RingWriter<shm::DeviceTable>(segment->ring(shm::kDevicesRing, shm::record_fingerprint<shm::DeviceTable>()));
  event_log = shm::RingReader<shm::Event>(segment->ring(shm::kEventsRing, shm::record_fingerprint<shm::Event>()), true);
  // The flight recorder's windows are allocated (and touched) now, before memory is locked and
  // before the first record: its readers start at the rings' beginning.
  if (cfg.flight_recorder.enabled) {
    flight = std::make_unique<FlightRecorder>(
        cfg, *segment,
        [this](std::uint32_t code, shm::EventSeverity sev, const std::string& text) { publish_event(code, sev, text); },
        log);
  }
  // Memory is locked once for the process, before the backend and the threads exist (MCL_FUTURE
  // covers what they allocate): a refusal is fatal with require_rt, else a warning in the log and
  // the event ring, and the run goes on unlocked. Lockstep runs are not real-time.
  if (cfg.clock == ClockMode::kRealtime && cfg.lock_memory) {
    const rt::MemoryLockStatus lock = rt::lock_process_memory();
    if (!lock.locked) {
      if (cfg.require_rt) throw std::runtime_error("realtime.require_rt is set: " + lock.message);
      log("warning", lock.message);
      publish_event(shm::kEventMemoryLock, shm::EventSeverity::kWarning,
                    std::string("mlockall refused (") + std::strerror(lock.error) + "): memory not locked");
    }
  }
  link = make_daemon_link(cfg, *segment, log);
  if (const std::string insecure = insecure_link_warning(cfg); link && !insecure.empty()) {
    log("warning", insecure);
    publish_event(shm::kEventLinkInsecure, shm::EventSeverity::kWarning,
                  "link WITHOUT DDS Security (link.allow_insecure): domain " + std::to_string(cfg.link.domain_id) +
                      " is open to anyone");
  }

  // 4. Backends: every instance of the configuration that serves a slot (declaration order) sees
  // every arm at the same index, with the slots assigned to it (docs/config.md "Backends").
  BackendSetOptions bso;
  bso.log = [this](const char* level, const std::string& m) { log(level, m); };
  create_backends(cfg, models, scenario.get(), bso, backends);
  const std::array<std::uint32_t, shm::kNumArms>& backend_index = backends.index;
  for (const BackendConfig* b : backend_instances(cfg)) {
    plugins::Backend* created = backends.named(b->name);
    if (created == nullptr) continue;
    if (created->is_simulation()) sims.push_back(created);
    if (b == &cfg.backend) backend = created;
  }

  // 5. Arm tasks: each slot's device from its instance (a default slot exists when the instance
  // has the device; a named one must exist).
  fault_board.policy = cfg.devices.fault_policy;
  const double dt_s = static_cast<double>(cfg.period_ns) * 1e-9;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (!models[i]) continue;
    const rt::ArmModel& m = *models[i];
    ArmSetup s;
    s.id = static_cast<shm::ArmId>(i);
    for (std::size_t k = 0; k < TM_SLOT_COUNT; ++k) {
      const auto kind = static_cast<tm_slot_kind>(k);
      const SlotAssignment& sa = cfg.arms[i].slots[k];
      if (sa.named && sa.instance.empty()) continue;  // `none`
      plugins::Backend* b = sa.named ? instance_named(sa.instance) : backend;
      const bool has = b->has_device(backend_index[i], kind);
      if (sa.named && !has) {
        throw ConfigError(cfg.where("arms." + cfg.arms[i].name + ".slots." + slot_key(kind)) + ": expected a " +
                          slot_key(kind) + " device of instance '" + sa.instance + "' (plugin " + b->name() +
                          ") for arm " + cfg.arms[i].name + ", found none (the backend has no such device)");
      }
      if (has || (kind == TM_SLOT_ARM && !sa.named)) s.devices[k] = SlotDevice{b, backend_index[i]};
    }
    arm_backend[i] = s.devices[TM_SLOT_ARM].backend;
    s.model = &m;
    s.faults = &faults;
    s.fault_board = &fault_board;
    s.dt_s = dt_s;
    s.avatar_model = predict_models[i].get();
    // Link emulation (config `emulation`): the burst chain steps once per record, one per period.
    s.command_link = cfg.emulation.command;
    s.feedback_link = cfg.emulation.feedback;
    s.command_link.record_interval_ms = s.feedback_link.record_interval_ms = dt_s * 1e3;
    s.link_seed = cfg.emulation.seed;
    tasks[i] = std::make_unique<ArmCycle>(s, *segment);
    configure_arm_cycle(*tasks[i], cfg, cfg.arms[i], m);
    tasks[i]->set_device_load(cfg.arms[i].ft.load_mass_kg, cfg.arms[i].ft.load_com_sensor_m);
    // Deadline misses (docs/ARCHITECTURE.md "The cycle's stages"): only the realtime clock has deadlines.
    tasks[i]->set_deadline_check(cfg.clock != ClockMode::kLockstep);
    start_ft[i] = cfg.arms[i].ft;
  }
  // Every instance goes live (activate) before any arm thread starts; a refusal ends the start.
  for (const auto& b : backends.list) b->activate();
  device_table.init(tasks);  // device_info once, of live devices
  // 6. Hot reload (docs/config.md "Hot reload").
  Reloader::Setup rs;
  rs.running = cfg;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) rs.models[i] = models[i].get();
  rs.log = [this](const char* level, const std::string& m) { log(level, m); };
  rs.event = [this](std::uint32_t code, shm::EventSeverity sev, const std::string& text) {
    publish_event(code, sev, text);
  };
  rs.apply = [this](const DaemonConfig& next, std::uint64_t generation) { apply_params(next, generation); };
  reloader = std::make_unique<Reloader>(std::move(rs));
}

// The accepted set of a reload to every arm (reload thread): built as at start, then posted to
// each arm's mailbox; each arm takes it whole at its next cycle and ramps to it.
void Runtime::Impl::apply_params(const DaemonConfig& next, std::uint64_t generation) {
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (!tasks[i]) continue;
    ArmConfig a = next.arms[i];
    if (a.ft_from_urdf) a.ft = start_ft[i];  // the load beyond the sensor, from the URDF in use
    ArmParams p;
    p.generation = generation;
    p.ramp_s = next.reload.ramp_s;
    if (tasks[i]->is_operator()) {
      p.op = operator_params_for(next, a, *models[i]);
    } else {
      p.av = avatar_params_for(next, a, *models[i]);
    }
    p.checksum = arm_params_checksum(p);
    tasks[i]->post_params(p);
  }
}

void Runtime::Impl::publish_arm_event(std::uint32_t arm, std::uint32_t code, shm::EventSeverity sev,
                                      const std::string& text) {
  events.publish(make_event(arm, code, sev, text));
}

void Runtime::Impl::start_calibration(const shm::Request& r) {
  if (r.arm < shm::kNumArms && calibrations[r.arm]) {
    calibrations[r.arm]->start(run_clock_ns());
    return;
  }
  const std::string arm = r.arm < shm::kNumArms ? shm::arm_name(static_cast<shm::ArmId>(r.arm)) : std::to_string(r.arm);
  const std::string text =
      "refused: arm " + arm + " does not run in this process (request from pid " + std::to_string(r.sender_pid) + ")";
  log("warning", "calibrate ft: " + text);
  publish_reply(r.arm, shm::kEventCalibrationFailed, shm::EventSeverity::kWarning, text);
}

// One F/T calibration sequencer per arm task, with its own model instance (the arm threads keep
// theirs); the sequencer refuses what may not be calibrated (operator arms by default).
void Runtime::Impl::make_calibrations() {
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (!tasks[i]) continue;
    FtCalibrationSequencer::Setup s;
    s.arm_name = cfg.arms[i].name;
    s.model_spec = cfg.arms[i].model;
    s.operator_arm = tasks[i]->is_operator();
    s.config = cfg.calibration;
    s.config_file = cfg.file;
    s.driver = &tasks[i]->calibration();
    s.event = [this, i](std::uint32_t code, std::uint32_t sev, const std::string& text) {
      // Refusing a request is its answer; progress and results are the arm's events.
      if (answering_request && code == shm::kEventCalibrationFailed) {
        publish_reply(i, code, static_cast<shm::EventSeverity>(sev), text);
      } else {
        publish_arm_event(i, code, static_cast<shm::EventSeverity>(sev), text);
      }
    };
    s.log = [this](const char* level, const std::string& text) { log(level, text); };
    calibrations[i] = std::make_unique<FtCalibrationSequencer>(std::move(s));
  }
}

void Runtime::Impl::poll_calibrations() {
  for (auto& c : calibrations) {
    if (c) c->poll(run_clock_ns());
  }
}

// Every 10 ms of the supervision loop (realtime clock): an arm thread whose cycle counter has not
// moved for realtime.stall_timeout_s is stalled — logged, an event, `stalled` in the status record,
// and its partner arm told (it reports and takes its partner-fault behaviour); the stalled arm
// itself latches a fault when it cycles again. Missed deadlines are reported at most once a second.
void Runtime::Impl::watch_arms(std::uint64_t now) {
  const auto stall_ns = static_cast<std::uint64_t>(cfg.stall_timeout_s * 1e9);
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (!tasks[i] || !threads[i]) continue;
    const std::string name = shm::arm_name(static_cast<shm::ArmId>(i));
    ArmCycle* partner = tasks[i < 2 ? i + 2 : i - 2].get();
    const rt::CycleStats& st = threads[i]->stats();
    const std::uint64_t cycles = st.cycles.load(std::memory_order_relaxed);
    if (cycles != watch_cycles[i] || watch_change_ns[i] == 0) {
      watch_cycles[i] = cycles;
      watch_change_ns[i] = now;
      if (stalled[i]) {
        stalled[i] = false;
        const std::string text =
            name + " cycles again after a stall (its fault is latched: telemandctl ack " + name + ")";
        log("warning", text);
        publish_arm_event(i, shm::kEventArmResumed, shm::EventSeverity::kWarning, text);
        if (partner) partner->set_partner_stalled(false);
      }
    } else if (!stalled[i] && now - watch_change_ns[i] > stall_ns) {
      stalled[i] = true;
      char ms[32];
      std::snprintf(ms, sizeof ms, "%.0f", static_cast<double>(now - watch_change_ns[i]) * 1e-6);
      const std::string text = "arm thread " + name + " made no cycle for " + ms +
                               " ms (realtime.stall_timeout_s): stalled, partner arm told";
      log("error", text);
      publish_arm_event(i, shm::kEventArmStalled, shm::EventSeverity::kError, text);
      if (partner) partner->set_partner_stalled(true);
    }
    const std::uint64_t overruns = st.overruns.load(std::memory_order_relaxed);
    if (overruns > watch_overruns[i] && now - watch_overrun_ns[i] >= 1'000'000'000ull) {
      const std::string text = std::to_string(overruns - watch_overruns[i]) + " missed deadlines (" +
                               std::to_string(overruns) + " in total)";
      log("warning", name + ": " + text);
      publish_arm_event(i, shm::kEventOverruns, shm::EventSeverity::kWarning, text);
      watch_overruns[i] = overruns;
      watch_overrun_ns[i] = now;
    }
  }
}

// Events the arm threads publish (faults, partner faults, safety stops, state changes) reach the
// log as "<arm>: <code name>: <text>" at the level of their severity; the daemon's own events are
// logged where they are published.
void Runtime::Impl::log_arm_events() {
  shm::Event e{};
  const std::uint64_t lost_before = event_log.lost();
  while (event_log.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) {
    if (e.arm >= shm::kNumArms) continue;
    e.text[sizeof(e.text) - 1] = '\0';
    const char* level = e.severity == static_cast<std::uint32_t>(shm::EventSeverity::kError)     ? "error"
                        : e.severity == static_cast<std::uint32_t>(shm::EventSeverity::kWarning) ? "warning"
                                                                                                 : "info";
    log(level, std::string(shm::arm_name(static_cast<shm::ArmId>(e.arm))) + ": " + shm::event_code_name(e.code) + ": " +
                   e.text);
  }
  if (event_log.lost() > lost_before) {
    log("warning",
        "event log: " + std::to_string(event_log.lost() - lost_before) + " events overwritten before they were logged");
  }
}

void Runtime::Impl::hold_all() {
  for (auto& t : tasks) {
    if (t) t->request_hold();
  }
}

void Runtime::Impl::check_lockstep() const {
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    const plugins::Backend* b = arm_backend[i];
    if (!tasks[i] || b == nullptr || b->is_simulation()) continue;
    throw ConfigError((cfg.overrides.clock ? std::string("--clock") : cfg.where("clock")) +
                      ": expected a simulation backend for lockstep (or clock: realtime), found backend instance '" +
                      b->instance() + "' (plugin '" + b->name() + "') serving the arm slot of " +
                      shm::arm_name(static_cast<shm::ArmId>(i)) + ", which is not one");
  }
}

void Runtime::Impl::setup_lockstep() {
  // Order per period: every arm reads the state at t and commands (operator arms first, so the
  // avatar sees this period's command), then the simulation advances to t + period.
  lockstep = std::make_unique<rt::LockstepClock>(cfg.period_ns, 0);
  std::size_t k = 0;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (!tasks[i]) continue;
    ArmCycle* t = tasks[i].get();
    lockstep->add(shm::arm_name(t->id()), [t](const rt::CycleInfo& ci) { t->cycle(ci); });
    t->set_overrun_source(&lockstep->stats(k++));
  }
  if (!sims.empty()) {
    const std::vector<plugins::Backend*>* list = &sims;
    const std::uint64_t period = cfg.period_ns;
    std::atomic<bool>* fault = &sim_fault;
    lockstep->add("sim", [list, period, fault](const rt::CycleInfo& ci) {
      for (plugins::Backend* b : *list) {
        if (b->step(ci.now_ns + period, period) == TM_FAULT) fault->store(true, std::memory_order_relaxed);
      }
    });
  }
}

void Runtime::Impl::run_lockstep(const std::atomic<bool>& stop) {
  if (!lockstep) setup_lockstep();
  const std::uint64_t total =
      cfg.duration_s > 0.0
          ? static_cast<std::uint64_t>(std::llround(cfg.duration_s * 1e9 / static_cast<double>(cfg.period_ns)))
          : (scenario && !cfg.loop_scenario ? static_cast<std::uint64_t>(std::llround(
                                                  scenario->duration_s * 1e9 / static_cast<double>(cfg.period_ns)))
                                            : ~std::uint64_t{0});
  constexpr std::uint64_t kChunk = 100;  // status + heartbeat every 100 simulated ms
  std::uint64_t done = 0;
  while (done < total && !stop.load(std::memory_order_relaxed) && !sim_fault.load(std::memory_order_relaxed)) {
    const std::uint64_t n = std::min(kChunk, total - done);
    lockstep->run(n, cfg.speed_factor, &stop);
    done += n;
    sim_ns = lockstep->now_ns();
    sim_clock_ns.store(sim_ns, std::memory_order_relaxed);
    publish_status();
    handle_requests();
    if (flight) flight->poll();
    poll_calibrations();
    log_arm_events();
    supervise();
  }
  if (stop.load()) stop_reason = "signal";
  if (sim_fault.load()) stop_reason = "simulation fault";
  // Safe hold: every arm holds for 300 simulated ms before the run ends.
  hold_all();
  lockstep->run(300'000'000ull / cfg.period_ns, cfg.speed_factor, nullptr);
  sim_ns = lockstep->now_ns();
  sim_clock_ns.store(sim_ns, std::memory_order_relaxed);
  publish_status();
}

void Runtime::Impl::run_realtime(const std::atomic<bool>& stop) {
  // A common epoch, 20 ms ahead so every thread is set up before its first deadline.
  const std::uint64_t epoch = rt::monotonic_ns() + 20'000'000ull;
  if (!sims.empty()) {
    sim_thread = std::make_unique<rt::PeriodicThread>();
    const std::vector<plugins::Backend*>* list = &sims;
    const std::uint64_t period = cfg.period_ns;
    std::atomic<bool>* fault = &sim_fault;
    const rt::RtSetupStatus st =
        sim_thread->start("tm-sim", cfg.sim_rt, epoch, [list, period, fault](const rt::CycleInfo& ci) {
          for (plugins::Backend* b : *list) {
            if (b->step(ci.deadline_ns, period) == TM_FAULT) fault->store(true, std::memory_order_relaxed);
          }
        });
    if (!st.fifo && cfg.require_rt) throw std::runtime_error("realtime.require_rt: " + st.message);
  }
  bool warned = false;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (!tasks[i]) continue;
    threads[i] = std::make_unique<rt::PeriodicThread>();
    ArmCycle* t = tasks[i].get();
    t->set_overrun_source(&threads[i]->stats());
    const std::string name = std::string("tm-") + shm::arm_name(t->id());
    // An arm whose device clocks the cycle (backend ABI 2.1) runs on its states; the timer is the
    // watchdog (docs/safety.md "Device-clocked cycles").
    const auto cycle = [t](const rt::CycleInfo& ci) { t->cycle(ci); };
    if (t->device_clocked()) {
      const auto watchdog_ns = static_cast<std::uint64_t>(cfg.devices.clock_watchdog_ms * 1e6);
      rt_status[i] = threads[i]->start_device_clocked(
          name.substr(0, 15), cfg.arms[i].rt, epoch, watchdog_ns,
          [t](std::uint64_t deadline_ns, std::uint64_t& ready_ns) { return t->wait_device(deadline_ns, ready_ns); },
          cycle);
      char text[96];
      std::snprintf(text, sizeof text, "%s: clocked by its arm device (devices.clock_watchdog_ms %g)",
                    shm::arm_name(t->id()), cfg.devices.clock_watchdog_ms);
      log("info", text);
    } else {
      rt_status[i] = threads[i]->start(name.substr(0, 15), cfg.arms[i].rt, epoch, cycle);
    }
    if (!rt_status[i].fifo) {
      if (cfg.require_rt) throw std::runtime_error("realtime.require_rt is set: " + rt_status[i].message);
      if (!warned)
        publish_event(shm::kEventRtFallback, shm::EventSeverity::kWarning,
                      "SCHED_FIFO refused: arm threads run SCHED_OTHER");
      warned = true;
    }
  }
  if (link) link->start();
  const std::uint64_t end =
      cfg.duration_s > 0.0 ? epoch + static_cast<std::uint64_t>(cfg.duration_s * 1e9) : ~std::uint64_t{0};
  std::uint64_t next_status = 0;
  while (!stop.load(std::memory_order_relaxed) && !sim_fault.load(std::memory_order_relaxed) &&
         rt::monotonic_ns() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    const std::uint64_t now = rt::monotonic_ns();
    segment->heartbeat(now);
    handle_requests();
    poll_calibrations();
    watch_arms(now);
    log_arm_events();
    supervise();
    if (now >= next_status) {
      publish_status();
      next_status = now + 100'000'000ull;
    }
  }
  if (stop.load()) stop_reason = "signal";
  if (sim_fault.load()) stop_reason = "simulation fault";
  hold_all();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  for (auto& th : threads) {
    if (th) th->request_stop();
  }
  // Bounded even with a thread stuck in a device call: it is left behind (named in the log and
  // the exit code), and the process ends without unloading the backend it is inside.
  const std::uint64_t join_deadline = rt::monotonic_ns() + join_timeout_ns;
  const auto join_left = [join_deadline] {
    const std::uint64_t now = rt::monotonic_ns();
    return now < join_deadline ? join_deadline - now : 0;
  };
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (!threads[i] || threads[i]->join_for(join_left())) continue;
    const std::string name = shm::arm_name(static_cast<shm::ArmId>(i));
    abandoned.push_back(name);
    char s[32];
    std::snprintf(s, sizeof s, "%g", static_cast<double>(join_timeout_ns) * 1e-9);
    log("error", "arm thread " + name + " did not end its cycle within " + s +
                     " s (stalled in a device call): exiting with code 1");
    stop_reason = "arm thread " + name + " stalled";
  }
  if (link) link->stop();
  if (sim_thread) {
    sim_thread->request_stop();
    if (!sim_thread->join_for(join_left())) abandoned.push_back("sim");
  }
  publish_status();
}

Runtime::Runtime(DaemonConfig config, LogFn log) : impl_(std::make_unique<Impl>()) {
  impl_->cfg = std::move(config);
  impl_->log = log;
  impl_->build();
  impl_->make_calibrations();
}

Runtime::~Runtime() {
  if (impl_) {
    for (auto& th : impl_->threads) {
      if (th) th->request_stop();
    }
    if (impl_->sim_thread) impl_->sim_thread->request_stop();
  }
}

int Runtime::run(const std::atomic<bool>& stop) {
  Impl& m = *impl_;
  m.ran = true;
  m.start_mono_ns = rt::monotonic_ns();
  std::ostringstream start;
  start << "running: clock " << clock_name(m.cfg.clock) << ", role " << role_name(m.cfg.role) << ", backend "
        << m.backend->name();
  if (m.backends.list.size() > 1) {
    start << " (instances";
    for (const auto& b : m.backends.list) start << " " << b->instance() << "=" << b->name();
    start << ")";
  }
  m.publish_event(shm::kEventDaemonStart, shm::EventSeverity::kInfo, start.str());
  m.segment->header().state.store(1, std::memory_order_release);
  m.reloader->start(nullptr);  // file watch + queued reload requests
  // Realtime: a reader thread of its own; lockstep: polled by the lockstep loop.
  if (m.flight) m.flight->start(m.cfg.clock == ClockMode::kRealtime);
  if (m.cfg.clock == ClockMode::kLockstep) {
    m.check_lockstep();
    m.run_lockstep(stop);
  } else {
    m.run_realtime(stop);
  }
  m.reloader->stop();
  // After the last realtime call (every arm thread ended; a thread left in a device call keeps
  // its backend as it is): the devices to their passive state, in reverse order.
  if (m.abandoned.empty()) m.backends.deactivate();
  // The last records, and every trigger still pending, written before the stop is announced.
  if (m.flight) m.flight->finish();
  m.log_arm_events();
  m.report_dropped(m.run_clock_ns(), true);
  m.end_mono_ns = rt::monotonic_ns();
  m.publish_event(shm::kEventDaemonStop, shm::EventSeverity::kInfo, "stopped: " + m.stop_reason);
  m.segment->header().state.store(3, std::memory_order_release);
  bool fault = m.sim_fault.load() || !m.abandoned.empty();
  for (const auto& t : m.tasks) fault = fault || (t && t->faulted());
  return fault ? 1 : 0;
}

bool Runtime::threads_abandoned() const noexcept {
  return !impl_->abandoned.empty();
}

void Runtime::set_stop_timeout(double seconds) noexcept {
  impl_->join_timeout_ns = static_cast<std::uint64_t>(std::clamp(seconds, 0.0, 1e6) * 1e9);
}

void Runtime::set_supervision_hook(SupervisionHook hook) {
  impl_->supervision_hook = std::move(hook);
}

void Runtime::service() {
  impl_->handle_requests();
  impl_->poll_calibrations();
}

const FtCalibrationReport* Runtime::calibration_report(shm::ArmId arm) const {
  const auto i = static_cast<std::size_t>(arm);
  return i < shm::kNumArms && impl_->calibrations[i] ? &impl_->calibrations[i]->report() : nullptr;
}

void Runtime::step_lockstep(std::uint64_t n) {
  Impl& m = *impl_;
  if (!m.lockstep) {
    if (m.cfg.clock != ClockMode::kLockstep) throw std::logic_error("step_lockstep needs clock: lockstep");
    m.start_mono_ns = rt::monotonic_ns();
    m.check_lockstep();
    m.setup_lockstep();
  }
  m.lockstep->run(n, 0.0, nullptr);
  m.sim_ns = m.lockstep->now_ns();
  m.sim_clock_ns.store(m.sim_ns, std::memory_order_relaxed);
}

ReloadOutcome Runtime::reload(const std::string& trigger) {
  return impl_->reloader->reload(trigger);
}

Runtime::ParamStats Runtime::param_stats(std::uint32_t arm) const noexcept {
  ParamStats s;
  if (arm < shm::kNumArms && impl_->tasks[arm]) {
    s.generation = impl_->tasks[arm]->params_generation();
    s.taken = impl_->tasks[arm]->params_taken();
    s.refused = impl_->tasks[arm]->params_refused();
  }
  return s;
}

double Runtime::elapsed_s() const noexcept {
  return impl_->elapsed_s();
}
const DaemonConfig& Runtime::config() const noexcept {
  return impl_->cfg;
}
const FlightRecorder* Runtime::flight_recorder() const noexcept {
  return impl_->flight.get();
}

const shm::Segment& Runtime::segment() const noexcept {
  return *impl_->segment;
}

namespace {

// Which link emulation ran (docs/report.md `emulation`): its parameters and, per direction, the
// counts of the arms that receive it (avatar arms: commands; operator arms: feedback), summed.
void write_emulation_report(Json& j, const EmulationConfig& e,
                            const std::array<std::unique_ptr<ArmCycle>, shm::kNumArms>& tasks) {
  j.key("emulation").begin_object();
  j.key("active").value(e.command.active() || e.feedback.active());
  j.key("seed").value(e.seed);
  for (const bool command : {true, false}) {
    const rt::LinkParams& p = command ? e.command : e.feedback;
    rt::LinkCounts n;
    for (const auto& t : tasks) {
      if (!t || t->is_operator() == command) continue;
      const rt::LinkCounts& c =
          command ? t->avatar_arm()->command_link().counts() : t->operator_arm()->feedback_link().counts();
      n.arrived += c.arrived;
      n.delivered += c.delivered;
      n.lost += c.lost;
      n.burst_lost += c.burst_lost;
      n.reordered += c.reordered;
      n.outliers += c.outliers;
      n.duplicated += c.duplicated;
      n.queue_full += c.queue_full;
      n.stale += c.stale;
      n.superseded += c.superseded;
    }
    j.key(command ? "command" : "feedback").begin_object();
    j.key("active").value(p.active());
    j.key("delay_ms").value(p.delay_ms);
    j.key("jitter_ms").value(p.jitter_ms);
    j.key("loss").value(p.loss);
    j.key("reorder").value(p.reorder);
    j.key("reorder_ms").value(p.reorder_ms);
    j.key("duplicate").value(p.duplicate);
    j.key("burst").begin_object();
    j.key("mean_ms").value(p.burst_mean_ms);
    j.key("fraction").value(p.burst_fraction);
    j.key("loss").value(p.burst_loss);
    j.end_object();
    j.key("outliers").begin_object();
    j.key("probability").value(p.outlier_probability);
    j.key("min_ms").value(p.outlier_min_ms);
    j.key("max_ms").value(p.outlier_max_ms);
    j.end_object();
    j.key("counts").begin_object();
    j.key("arrived").value(n.arrived);
    j.key("delivered").value(n.delivered);
    j.key("lost").value(n.lost);
    j.key("burst_lost").value(n.burst_lost);
    j.key("reordered").value(n.reordered);
    j.key("outliers").value(n.outliers);
    j.key("duplicated").value(n.duplicated);
    j.key("queue_full").value(n.queue_full);
    j.key("stale").value(n.stale);
    j.key("superseded").value(n.superseded);
    j.end_object();
    j.end_object();
  }
  j.end_object();
}

}  // namespace

std::string Runtime::report_json() const {
  const Impl& m = *impl_;
  Json j;
  j.begin_object();
  j.key("instance").value(m.cfg.instance);
  j.key("config").value(m.cfg.file);
  j.key("scenario").value(m.scenario ? m.scenario->name : std::string());
  j.key("clock").value(clock_name(m.cfg.clock));
  j.key("role").value(role_name(m.cfg.role));
  // The plugin serving the arm slots (the first arm's; the default instance's when no arm runs).
  const plugins::Backend* arm_plugin = m.backend;
  for (std::uint32_t i = shm::kNumArms; i-- > 0;) {
    if (m.arm_backend[i] != nullptr) arm_plugin = m.arm_backend[i];
  }
  j.key("backend").value(arm_plugin ? arm_plugin->name() : std::string());
  // Every instance (ABI 2.0): name -> plugin, declaration order.
  j.key("backends").begin_object();
  for (const auto& b : m.backends.list) j.key(b->instance()).value(b->name());
  j.end_object();
  const double wall =
      m.start_mono_ns
          ? static_cast<double>((m.end_mono_ns ? m.end_mono_ns : rt::monotonic_ns()) - m.start_mono_ns) * 1e-9
          : 0.0;
  const double sim = m.cfg.clock == ClockMode::kLockstep ? static_cast<double>(m.sim_ns) * 1e-9 : wall;
  j.key("sim_time_s").value(sim);
  j.key("wall_time_s").value(wall);
  j.key("real_time_factor").value(wall > 0 ? sim / wall : 0.0);
  j.key("stop_reason").value(m.stop_reason);
  j.key("arms").begin_object();
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (!m.tasks[i]) continue;
    const ArmCycle& t = *m.tasks[i];
    j.key(shm::arm_name(t.id())).begin_object();
    j.key("state").value(shm::arm_state_name(t.state()));
    j.key("cycles").value(t.cycles());
    j.key("fault_latched").value(t.fault_latched());
    j.key("degraded_cycles").value(t.degraded_cycles());
    const rt::CycleStats* st = m.arm_stats(i);
    j.key("overruns").value(st ? st->overruns.load() : 0);
    j.key("sched_fifo").value(m.rt_status[i].fifo);
    auto hist = [&](const char* name, const rt::LatencyHistogram* h) {
      j.key(name).begin_object();
      j.key("median").value(h ? h->quantile_ns(0.5) : 0);
      j.key("p99").value(h ? h->quantile_ns(0.99) : 0);
      j.key("p999").value(h ? h->quantile_ns(0.999) : 0);
      j.key("max").value(h ? h->max_ns() : 0);
      j.key("mean").value(h ? h->mean_ns() : 0.0);
      j.end_object();
    };
    hist("compute_ns", st ? &st->compute : nullptr);
    hist("wake_latency_ns", st ? &st->wake_latency : nullptr);
    // Where the time went (docs/ARCHITECTURE.md "The cycle's stages").
    j.key("deadline_misses").value(t.stages().deadline_misses());
    j.key("stages").begin_object();
    for (std::size_t k = 0; k < shm::kNumCycleStages; ++k) {
      const rt::LatencyHistogram& h = t.stages().histogram(static_cast<CycleStage>(k));
      j.key(shm::kCycleStageNames[k]).begin_object();
      j.key("p50_ns").value(h.quantile_ns(0.5));
      j.key("p99_ns").value(h.quantile_ns(0.99));
      j.key("p999_ns").value(h.quantile_ns(0.999));
      j.key("max_ns").value(h.max_ns());
      j.key("mean_ns").value(h.mean_ns());
      j.end_object();
    }
    j.end_object();
    // Who clocks the cycle (docs/safety.md "Device-clocked cycles"), and a device-clocked arm's
    // exchange as both sides counted it (backend ABI 2.1 clock_stats).
    const bool device_clock = m.cfg.clock == ClockMode::kRealtime && t.device_clocked();
    j.key("clock").value(m.cfg.clock == ClockMode::kLockstep ? "lockstep" : device_clock ? "device" : "timer");
    tm_clock_stats cs{};
    if (device_clock && t.clock_stats(cs)) {
      j.key("device_exchange").begin_object();
      j.key("states").value(cs.states);
      j.key("states_lost").value(cs.states_lost);
      j.key("commands").value(cs.commands);
      j.key("device_ticks").value(cs.device_ticks);
      j.key("device_taken").value(cs.device_taken);
      j.key("device_missed").value(cs.device_missed);
      j.key("device_longest_miss_run").value(cs.device_longest_miss_run);
      j.key("device_stops").value(cs.device_stops);
      j.key("success_rate").value(cs.success_rate);
      j.key("recent_success_rate").value(cs.recent_success_rate);
      j.key("stopped").value(cs.stopped != 0);
      j.end_object();
    }
    if (t.is_operator()) {
      // The observed bin and its frequency (docs/control.md "observer").
      const rt::ObserverParams& ob = m.cfg.operator_params.observer;
      j.key("observer").begin_object();
      j.key("bin").value(ob.bin);
      j.key("window_length").value(ob.window_length);
      j.key("frequency_hz").value(ob.bin / (ob.window_length * static_cast<double>(m.cfg.period_ns) * 1e-9));
      j.end_object();
    }
    if (!t.is_operator()) {
      // Whole run first, then free motion and contact (docs/report.md "Free motion and contact").
      const TrackingErrorSplit::Totals e = t.avatar_arm()->tracking_error().totals();
      auto stats = [&j](const ErrorStats& s) {
        j.key("mean").value(s.mean());
        j.key("p95").value(s.quantile(0.95));
        j.key("max").value(s.max);
        j.key("samples").value(s.n);
      };
      auto split = [&](const char* name, ErrorStats PoseErrorStats::* member) {
        j.key(name).begin_object();
        stats(e.all.*member);
        j.key("free").begin_object();
        stats(e.free.*member);
        j.end_object();
        j.key("contact").begin_object();
        stats(e.contact.*member);
        j.end_object();
        j.end_object();
      };
      split("translation_error_mm", &PoseErrorStats::translation_mm);
      split("rotation_error_deg", &PoseErrorStats::rotation_deg);
      j.key("contact_force_N").value(TrackingErrorSplit::kContactForceN);
      j.key("contact_hold_off_s").value(TrackingErrorSplit::kHoldOffS);
    }
    j.end_object();
  }
  j.end_object();
  // Requests (docs/config.md `requests`): handled, and dropped by the rate limit or a full ring.
  j.key("requests").begin_object();
  j.key("handled").value(m.requests_handled);
  j.key("dropped_rate_limit").value(m.requests_limited);
  j.key("dropped_ring_full").value(m.requests ? m.requests->lost() : std::uint64_t{0});
  j.end_object();
  write_emulation_report(j, m.cfg.emulation, m.tasks);
  write_link_report(j, m.link.get());
  j.end_object();
  return j.str();
}

void check_config(const DaemonConfig& cfg) {
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (!arm_runs(cfg, i)) continue;
    const auto model = load_arm_model(cfg, cfg.arms[i]);
    check_arm_against_model(cfg, cfg.arms[i], *model);
  }
  check_scenario(cfg);
  check_link_config(cfg);
  check_backend_options(cfg);
}

}  // namespace telemand::daemon
